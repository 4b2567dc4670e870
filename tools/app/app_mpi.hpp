#pragma once
// MPI for App::run: tools that run under mpirun pass mpi_hooks() to App::run.
#include "app/app.hpp"

namespace cg::app {
const MpiHooks* mpi_hooks();
}  // namespace cg::app
