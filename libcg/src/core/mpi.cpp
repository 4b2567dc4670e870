#include "cg/core/mpi.hpp"

#include "cg/core/error.hpp"

namespace cg {

void bcast_string(MPI_Comm comm, std::string& s) {
  int len = static_cast<int>(s.size());
  MPI_Bcast(&len, 1, MPI_INT, 0, comm);
  s.resize(static_cast<std::size_t>(len));
  if (len > 0) MPI_Bcast(s.data(), len, MPI_CHAR, 0, comm);
}

void rank0_do(MPI_Comm comm, const std::function<void()>& fn) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  int status = 0;  // 0 ok, 1 Error, 2 UsageError
  std::string message;
  if (rank == 0) {
    try {
      fn();
    } catch (const UsageError& e) {
      status = 2;
      message = e.what();
    } catch (const std::exception& e) {
      status = 1;
      message = e.what();
    }
  }
  MPI_Bcast(&status, 1, MPI_INT, 0, comm);
  if (status == 0) return;
  bcast_string(comm, message);
  if (status == 2) throw UsageError(message);
  throw Error(message);
}

}  // namespace cg
