#pragma once
// MPI helpers. Work done by rank 0 alone (file output) must not leave the other ranks waiting
// in a collective when it fails: rank0_do runs `fn` on rank 0, broadcasts whether it threw,
// and makes every rank throw the same error (UsageError or Error, same message).
#include <mpi.h>

#include <functional>
#include <string>

namespace cg {

void rank0_do(MPI_Comm comm, const std::function<void()>& fn);
// Broadcast a string from rank 0.
void bcast_string(MPI_Comm comm, std::string& s);
// Starts MPI if it is not running (embedded LAMMPS needs it even on one process) and finalises
// it at exit. Outside an MPI launcher (cg/core/launcher.hpp) the singleton starts isolated (no
// orted/PMIx server), with the self transport only and without hwloc's PCI scan — each unless the
// environment already sets it; those settings are removed again so child processes (mpirun) do
// not inherit them.
void ensure_mpi();

}  // namespace cg
