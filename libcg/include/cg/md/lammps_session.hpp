#pragma once
// One RAII owner of an embedded LAMMPS instance, driven only through LAMMPS' C library
// interface (library.h). The OS LAMMPS is built without exceptions: a LAMMPS error prints
// "ERROR: ..." to its screen/log and ends the process with exit(1). This class therefore
// records the command in flight and installs an exit note that points the user at LAMMPS' log
// and repeats its ERROR lines; outputs written through AtomicOutput are removed at that exit.
#include <mpi.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "cg/io/trajectory.hpp"

namespace cg::md {

class LammpsSession {
 public:
  // log_path: LAMMPS' log file ("none" for no log); screen: echo LAMMPS' screen output.
  LammpsSession(MPI_Comm comm, const std::string& log_path, bool screen);
  ~LammpsSession();
  LammpsSession(const LammpsSession&) = delete;
  LammpsSession& operator=(const LammpsSession&) = delete;

  void command(const std::string& cmd);
  void commands(const std::vector<std::string>& cmds);
  void file(const std::string& path);

  std::int64_t natoms() const;
  std::int64_t step() const;
  double timestep() const;
  std::string units() const;
  int dimension() const;
  double thermo(const std::string& keyword) const;
  Box box() const;
  // Per-atom data gathered on every rank, ordered by atom id (ids must be 1..N).
  std::vector<double> gather_double(const std::string& name, int count) const;
  std::vector<int> gather_int(const std::string& name, int count) const;
  // The same into a caller's buffer, resized to N x count (a frame loop reusing its buffers
  // faults its pages in once, not once per frame).
  void gather_double_into(const std::string& name, int count, std::vector<double>& out) const;
  // A fix's or compute's per-atom array (e.g. "f_ID"), by atom id (lammps_gather).
  void gather_fix_into(const std::string& name, int count, std::vector<double>& out) const;
  void gather_images_into(std::vector<std::int32_t>& out) const;  // 3 per atom
  // Positions, velocities (3 per atom) and image flags (3 per atom) by atom id on rank 0 of the
  // session's communicator only; the other ranks' vectors are left empty. Each rank sends its
  // own atoms once (MPI_Gatherv), where lammps_gather_atoms all-reduces a zero-filled N-atom
  // array into every rank. Collective; ids must be 1..N (an error on every rank otherwise).
  void gather_state_to_root(std::vector<double>& x, std::vector<double>& v, std::vector<std::int32_t>& image) const;
  // Per-type masses (index 1..ntypes), empty when the atom style has per-atom masses.
  std::vector<double> type_masses() const;
  bool has_per_atom_mass() const;
  int ntypes() const;
  std::string version() const;
  const std::vector<std::string>& transcript() const { return transcript_; }
  void* handle() const { return lmp_; }

 private:
  void* lmp_ = nullptr;
  MPI_Comm comm_;
  std::string log_;
  std::vector<std::string> transcript_;
  mutable std::vector<int> packed_;          // gather_images_into's packed flags
  mutable std::vector<double> send_, recv_;  // gather_state_to_root's records (reused)
};

// The LAMMPS potentials folder ($LAMMPS_POTENTIALS, else the OS package's).
std::string lammps_potentials_dir();

}  // namespace cg::md
