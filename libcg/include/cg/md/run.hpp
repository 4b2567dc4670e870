#pragma once
// cg-md's stage function: run LAMMPS (embedded, MPI-capable: LAMMPS decomposes the domain,
// rank 0 writes) from a validated MdSpec and stream the production frames to an H5MD file.
// Frame 0 is the state after equilibration; then one frame every sample_every steps.
// Observables per frame: temperature, potential and kinetic energy (totals, not per atom),
// scalar pressure and the pressure tensor (LAMMPS' thermo pxx..pyz, virial + kinetic).
#include <mpi.h>

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "cg/io/provenance.hpp"
#include "cg/md/spec.hpp"

namespace cg::md {

struct RunOptions {
  std::filesystem::path output;  // final H5MD path (written atomically)
  std::filesystem::path log;     // LAMMPS log ("" -> next to output, <stem>.lammps.log)
  bool screen = false;           // echo LAMMPS' screen output
  MPI_Comm comm = MPI_COMM_WORLD;
};

struct RunSummary {
  std::int64_t natoms = 0;
  std::int64_t frames = 0;
  double mean_temperature = 0;
  std::filesystem::path log;
};

// The LAMMPS commands that set up the system (everything before the runs), reading the
// atoms from `data_file` as written by write_system_data.
std::vector<std::string> setup_commands(const MdSpec& spec, const std::string& data_file);
// Writes the LAMMPS data file of the spec's lattice (or periodic chain with nearest-neighbour
// bonds), atoms numbered cell by cell (x fastest) and basis atom within the cell.
void write_system_data(const MdSpec& spec, const std::filesystem::path& path);
// Basis of a lattice style in units of the lattice constant (LAMMPS' conventions).
std::vector<Eigen::Vector3d> lattice_basis(const std::string& style);

// A plain LAMMPS input doing the same run without trajectory output (for `lmp` side by side).
std::string plain_lammps_input(const MdSpec& spec, const std::string& data_file);

RunSummary run_md(const MdSpec& spec, const RunOptions& opt, io::Provenance prov);

}  // namespace cg::md
