#pragma once
// Atomic outputs: a tool writes to a temporary file in the destination's folder and renames it
// onto the final name only when complete (after fsync), so a killed or failed run never leaves
// a truncated file under the final name. Uncommitted temporaries are removed on destruction, at
// exit() (LAMMPS ends the process with exit(1) on its errors) and on SIGINT/SIGTERM/SIGHUP.
#include <filesystem>
#include <string>

namespace cg::io {

class AtomicOutput {
 public:
  explicit AtomicOutput(std::filesystem::path final_path);
  ~AtomicOutput();
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  const std::filesystem::path& temp_path() const { return temp_; }
  const std::filesystem::path& final_path() const { return final_; }
  // fsync the temporary, rename it onto the final path, fsync the folder.
  void commit();
  bool committed() const { return committed_; }

 private:
  std::filesystem::path final_;
  std::filesystem::path temp_;
  bool committed_ = false;
  int slot_ = -1;
};

// A message printed to stderr if the process exits while an AtomicOutput is uncommitted
// (for example where to find LAMMPS' log). Empty clears it.
void set_abnormal_exit_note(const std::string& note);
// A function called (before the note is printed) in the same situation; nullptr clears it.
void set_abnormal_exit_hook(void (*hook)());

}  // namespace cg::io
