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

}  // namespace cg
