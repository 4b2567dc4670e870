#pragma once
// Outputs of cg-export (namespace cg::exporter: `export` is a C++ keyword).
//   OutputSet      several files in one folder committed together: each is written to a
//                  temporary in the folder (io::AtomicOutput) and all are renamed onto their names
//                  only after every one is complete; a folder the set created is removed again
//                  when the set dies uncommitted (no partial output).
//   text_header    the provenance of a text output (tool, version, command line, input SHA-256s,
//                  parameters, UTC time) as comment lines, what /provenance is in HDF5 files.
//   num            a double with 17 significant digits (round-trips exactly).
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "cg/io/atomic_file.hpp"
#include "cg/io/provenance.hpp"

namespace cg::exporter {

class OutputSet {
 public:
  explicit OutputSet(std::filesystem::path dir);
  ~OutputSet();
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;
  // The temporary path to write the file `name` (a plain file name inside the folder) to.
  const std::filesystem::path& add(const std::string& name);
  // Renames every temporary onto its final name (throws cg::Error when one was not written).
  void commit();
  const std::filesystem::path& dir() const { return dir_; }
  std::vector<std::filesystem::path> final_paths() const;

 private:
  std::filesystem::path dir_;
  bool created_ = false;
  bool committed_ = false;
  std::vector<std::unique_ptr<io::AtomicOutput>> outs_;
};

// Every line of the provenance prefixed with `comment` ("# " for LAMMPS and CSV files).
std::string text_header(const io::Provenance& p, const std::string& comment = "# ");

std::string num(double v);

// Throws cg::Error "<path>: write failed" when the stream is bad.
void check_written(const std::ostream& o, const std::filesystem::path& path);

}  // namespace cg::exporter
