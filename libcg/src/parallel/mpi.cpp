#include "cg/parallel/mpi.hpp"

#include <cstdlib>
#include <vector>

#include "cg/core/error.hpp"
#include "cg/core/launcher.hpp"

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

namespace cg {
namespace {

// Open MPI / hwloc settings for a one-process MPI that never talks to another process.
constexpr const char* kSingleton[][2] = {{"OMPI_MCA_ess_singleton_isolated", "1"},
                                         {"OMPI_MCA_pml", "ob1"},
                                         {"OMPI_MCA_btl", "self"},
                                         {"HWLOC_COMPONENTS", "-pci"}};

}  // namespace

void ensure_mpi() {
  int on = 0;
  MPI_Initialized(&on);
  if (on) return;
  std::vector<const char*> set;
  if (!launched_by_mpi())
    for (const auto& kv : kSingleton)
      if (std::getenv(kv[0]) == nullptr && setenv(kv[0], kv[1], 0) == 0) set.push_back(kv[0]);
  int provided = 0;
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  for (const char* k : set) unsetenv(k);
  std::atexit([] {
    int done = 0;
    MPI_Finalized(&done);
    if (!done) MPI_Finalize();
  });
}

}  // namespace cg
