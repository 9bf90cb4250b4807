#!/usr/bin/env bash
# mpirun with what this project's tests and benchmarks need on one machine: a container's
# root user allowed, more ranks than cores allowed, no binding (OpenMP threads inside a rank
# share the cores), shared-memory transport, ranks that yield while they wait (on 2 cores a
# busy-waiting rank starves the one it waits for), Open MPI's banners off.
# Usage: scripts/mpirun.sh NP COMMAND [ARGS...]   (OMP_NUM_THREADS is passed on)
set -uo pipefail
np=$1; shift
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
exec mpirun -q -np "$np" --oversubscribe --bind-to none --mca btl self,vader \
  --mca mpi_yield_when_idle 1 -x OMP_NUM_THREADS "$@"
