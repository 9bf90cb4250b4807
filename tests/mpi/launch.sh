#!/usr/bin/env bash
# The MPI tests at 2 ranks of 1 thread (make test): mpirun with the options a container's
# root user and a 2-core machine need.
set -uo pipefail
bin=${1:-${VANECELL_TEST_MPI:-bin/test_mpi}}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
exec mpirun -np 2 --oversubscribe --bind-to none --mca btl self,vader --mca mpi_yield_when_idle 1 "$bin" "${@:2}"
