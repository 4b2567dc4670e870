#pragma once
// Whether this process was started by an MPI launcher (mpirun/mpiexec/srun with PMI), read from
// the environment the launchers set, before and without MPI: serial runs never start MPI.
// Open MPI sets OMPI_COMM_WORLD_SIZE/RANK, PMIx launchers PMIX_RANK, Hydra (MPICH, Intel MPI)
// and Slurm's PMI-1/2 PMI_RANK/PMI_SIZE, MVAPICH MV2_COMM_WORLD_RANK. No MPI library is touched.
namespace cg {

bool launched_by_mpi();
// This process's rank as the launcher gives it (0 when not launched by one).
int launcher_rank();

}  // namespace cg
