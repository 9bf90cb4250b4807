// The MPI tests' main: MPI around Catch2's test runner. Every rank runs every test (the engine's
// collectives need all of them); a test's assertions are made on every rank, and the exit
// status is non-zero if any rank failed. Rank 0 reports; the others print only failures.
// Run under the launcher: tests/mpi/launch.sh (make test).
#define CATCH_CONFIG_RUNNER
#include <mpi.h>

#include <catch2/catch.hpp>
#include <cstdio>

#include "simulate/parallel/domain_mpi.hpp"

int main(int argc, char** argv) {
  vc::sim::mpi_init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  Catch::Session runner;  // (Catch2's name for its runner)
  if (int rc = runner.applyCommandLine(argc, argv)) return rc;
  if (rank != 0) runner.configData().reporterName = "compact";
  const int failed = runner.run();
  int any = 0;
  MPI_Allreduce(&failed, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  if (rank == 0 && any && !failed) std::printf("another rank failed (see its output above)\n");
  vc::sim::mpi_finalize();
  return any ? 1 : 0;
}
