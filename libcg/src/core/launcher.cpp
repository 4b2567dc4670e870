#include "cg/core/launcher.hpp"

#include <cstdlib>

namespace cg {
namespace {

constexpr const char* kRankVars[] = {"OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK", "MV2_COMM_WORLD_RANK"};
constexpr const char* kOtherVars[] = {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"};

}  // namespace

bool launched_by_mpi() {
  for (const char* v : kRankVars)
    if (std::getenv(v) != nullptr) return true;
  for (const char* v : kOtherVars)
    if (std::getenv(v) != nullptr) return true;
  return false;
}

int launcher_rank() {
  for (const char* v : kRankVars)
    if (const char* s = std::getenv(v)) return std::atoi(s);
  return 0;
}

}  // namespace cg
