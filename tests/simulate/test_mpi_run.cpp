// bin/simulate under mpirun (builds with MPI only): a decomposed run of a tiny periodic
// wedge at 2 ranks against the same run on one process, file for file, and the inputs a
// decomposed run refuses. The statistical comparison of a long decomposed run is in
// test_wedge_stats.cpp.
#ifdef VC_MPI
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <string>

#include "h5.hpp"
#include "layout.hpp"
#include "tests/support/tool_run.hpp"

namespace L = vc::layout::samples;
using vc::testing::Result;

namespace {
std::string tmp(const std::string& n) { return vc::testing::tmp_path("mpirun", n); }
Result sim(const std::string& args) { return vc::testing::run_tool("simulate", args); }
// 2 ranks of 1 thread
Result sim2(const std::string& args) {
  return vc::testing::run_command("OMP_NUM_THREADS=1 " + std::string(VANECELL_ROOT) +
                                  "/scripts/mpirun.sh 2 " + VANECELL_BIN_DIR + "/simulate " + args);
}
std::string scene(int wedge_blades) {
  return vc::testing::write_file(
      tmp("wedge" + std::to_string(wedge_blades) + ".toml"),
      "[geometry]\nkind = \"vane\"\nRi = 4.0\nRo = 12.0\nheight = 6.0\nHm = 5.0\nblades = 6\n"
      "blade_thickness = 1.0\nshaft_radius = 2.0\nwedge_blades = " +
          std::to_string(wedge_blades) + "\n[run]\nthreads = 1\n");
}
}  // namespace

TEST_CASE("simulate run at 2 ranks writes the file of one process", "[blackbox][mpi]") {
  const std::string sc = scene(2), pack = tmp("pack.h5");
  Result r = sim("pack --scene " + sc + " --out " + pack + " --quiet");
  REQUIRE(r.code == 0);
  const std::string run =
      " --init " + pack + " --speed 0.1 --steps 3000 --sample-every 1000 --monitor-every 100";
  r = sim("run --scene " + sc + run + " --out " + tmp("one.h5") + " --quiet");
  REQUIRE(r.code == 0);
  r = sim2("run --scene " + sc + run + " --out " + tmp("two.h5"));
  INFO(r.err);
  REQUIRE(r.code == 0);
  // rank 0 alone reports (its closing line)
  CHECK(vc::testing::lines_with(r.err, "particle-steps/s") == 1);
  auto a = vc::h5::File::open(tmp("one.h5")), b = vc::h5::File::open(tmp("two.h5"));
  const auto pa = a.read<double>(L::position), pb = b.read<double>(L::position);
  REQUIRE(pa.size() == pb.size());
  double err = 0;
  for (size_t k = 0; k < pa.size(); ++k) err = std::max(err, std::fabs(pa[k] - pb[k]));
  INFO("largest position difference over 3 snapshots: " << err << " m");
  CHECK(err < 1e-10);
  // the same contacts (each once), the same monitor
  CHECK(a.shape(L::contact_i)[0] == b.shape(L::contact_i)[0]);
  const auto ta = a.read<double>(L::monitor_vane_torque),
             tb = b.read<double>(L::monitor_vane_torque);
  REQUIRE(ta.size() == tb.size());
  for (size_t k = 0; k < ta.size(); ++k) CHECK(tb[k] == Approx(ta[k]).epsilon(1e-6).margin(1e-12));
  for (const char* n : {"pack.h5", "one.h5", "two.h5", "one.xdmf", "two.xdmf"})
    std::remove(tmp(n).c_str());
}

TEST_CASE("a decomposed run refuses what it cannot do, in one line from rank 0",
          "[blackbox][mpi][reject]") {
  const std::string out = tmp("refused.h5");
  auto refused = [&](const Result& r, const std::string& what) {
    INFO(r.err);
    CHECK(r.code != 0);
    CHECK(vc::testing::lines_with(r.err, "simulate: error:") == 1);
    CHECK(r.err.find(what) != std::string::npos);
    CHECK_FALSE(vc::testing::exists(out));
  };
  // a 60-degree wedge of the tiny cell is 4.2 mm wide at the vane tip: one rank only
  const std::string table =
      vc::testing::write_file(tmp("one.tsv"), "0.007 0.001 0.002 0 0 0 0 0 0 0.0005\n");
  refused(sim2("run --scene " + scene(1) + " --geometry.height 5 --init " + table +
               " --speed 0.1 --steps 10 --out " + out),
          "cannot split the cell between 2 MPI ranks");
  refused(sim2("pack --scene " + scene(2) + " --out " + out), "simulate pack runs on one rank");
  refused(sim2("run --scene " + scene(2) + " --init " + table +
               " --speed 0.1 --steps 10 --checkpoint " + tmp("ck.h5") + " --out " + out),
          "--checkpoint is not supported under MPI");
  refused(
      sim2("run --scene " + scene(2) + " --init " + table + " --speed 0.1 --steps -3 --out " + out),
      "--steps");
  std::remove(tmp("one.tsv").c_str());
}
#endif
