#!/usr/bin/env bash
# The MPI tests at 2 ranks of 1 thread (make test). Usage: launch.sh [TEST-BINARY [CATCH-ARGS]]
set -uo pipefail
bin=${1:-${VANECELL_TEST_MPI:-bin/test_mpi}}
# (no colour: scripts/run-tests.sh reads the summary line; under mpirun Catch2 sees no terminal
# but writes colour codes all the same)
OMP_NUM_THREADS=1 exec "$(dirname "$0")/../../scripts/mpirun.sh" 2 "$bin" --use-colour no "${@:2}"
