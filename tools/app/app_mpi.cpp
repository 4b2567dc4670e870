#include "app/app_mpi.hpp"

#include <mpi.h>

namespace cg::app {
namespace {

void init(int* argc, char*** argv, int* rank) {
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
  MPI_Comm_rank(MPI_COMM_WORLD, rank);
}

int finish(int code) {
  // A failure on one rank only (e.g. I/O on rank 0) must not leave the others waiting.
  int worst = code;
  MPI_Allreduce(&code, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return worst;
}

}  // namespace

const MpiHooks* mpi_hooks() {
  static const MpiHooks h{&init, &finish};
  return &h;
}

}  // namespace cg::app
