// bin/simulate under mpirun (builds with MPI only): a decomposed run of a tiny periodic
// wedge at 2 ranks against the same run on one process, file for file, and the inputs a
// decomposed run refuses. The statistical comparison of a long decomposed run is in
// test_wedge_stats.cpp.
#ifdef VC_MPI
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "h5.hpp"
#include "layout.hpp"
#include "simulate/run/checkpoint.hpp"
#include "simulate/run/xdmf.hpp"
#include "tests/support/monitor_stats.hpp"
#include "tests/support/tool_run.hpp"

namespace L = vc::layout::samples;
using vc::sim::domain_path;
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
  // rank 0 alone reports: one closing line ("N steps of M particles ... particle-steps/s";
  // on a loaded machine the run also prints progress lines, which end in "ETA")
  CHECK(vc::testing::lines_with(r.err, " steps of ") == 1);
  auto a = vc::h5::File::open(tmp("one.h5")), b = vc::h5::File::open(tmp("two.h5"));
  // The two runs add the same forces in another order (the halo's pairs), so they differ by
  // rounding, and a DEM amplifies rounding: measured on this cell with three builds, the
  // largest position difference grows from 3e-15..2e-14 m after 1,000 steps to 1e-13..8e-12
  // m after 2,000 and 3e-11..8e-10 m after 3,000 (x30-100 per 1,000 steps). A decomposition
  // fault (a pair missed or counted twice, a halo a step late) differs by a fraction of an
  // overlap (~1e-6 m) within a few steps. So: the first snapshot to 1e-12 m, every one to
  // 1e-8 m (1e-5 d, 12x above the largest growth measured).
  const auto pa = a.read<double>(L::position), pb = b.read<double>(L::position);
  REQUIRE(pa.size() == pb.size());
  const size_t per = pa.size() / 3;  // 3 snapshots
  double err_first = 0, err = 0;
  for (size_t k = 0; k < pa.size(); ++k) {
    const double d = std::fabs(pa[k] - pb[k]);
    err = std::max(err, d);
    if (k < per) err_first = std::max(err_first, d);
  }
  INFO("largest position difference: " << err_first << " m in the first snapshot (step 1000), "
                                       << err << " m over 3 snapshots");
  CHECK(err_first < 1e-12);
  CHECK(err < 1e-8);
  // the same contacts (each once), the same monitor: the vane torque to 1e-6 up to step 1,000
  // (measured: within 1e-12 N m there), after that to the 1e-3 that position differences of
  // 1e-8 m allow in contact forces whose overlaps are ~1e-5 m
  CHECK(a.shape(L::contact_i)[0] == b.shape(L::contact_i)[0]);
  const auto ta = a.read<double>(L::monitor_vane_torque),
             tb = b.read<double>(L::monitor_vane_torque);
  const auto tt = a.read<double>(L::monitor_time);
  REQUIRE(ta.size() == tb.size());
  REQUIRE(tt.size() == ta.size());
  for (size_t k = 0; k < ta.size(); ++k) {
    const bool early = tt[k] < 10.5 * tt[0];  // (a row every 100 steps: up to step 1,000)
    CHECK(tb[k] == Approx(ta[k]).epsilon(early ? 1e-6 : 1e-3).margin(1e-12));
  }
  for (const char* n : {"pack.h5", "one.h5", "two.h5", "one.xdmf", "two.xdmf"})
    std::remove(tmp(n).c_str());
}

namespace {
// Starts `command` (1 thread per rank) in its own process group, waits until `file` exists and
// `extra` seconds more, then kills the group (mpirun and its ranks) with SIGKILL.
void kill_when(const std::string& command, const std::string& file, double extra,
               const std::string& pattern) {
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    setsid();
    execl("/bin/sh", "sh", "-c", ("OMP_NUM_THREADS=1 exec " + command + " >/dev/null 2>&1").c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto t0 = std::chrono::steady_clock::now();
  while (!vc::testing::exists(file) &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  REQUIRE(vc::testing::exists(file));
  std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(1000 * extra)));
  kill(-pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  // ranks that outlived their launcher
  vc::testing::run_command("pkill -9 -f " + pattern);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
}

}  // namespace

TEST_CASE("killed at 2 ranks: resumed at 2 bit for bit, at 1 the same run continues",
          "[blackbox][mpi][checkpoint]") {
  const std::string sc = scene(2), pack = tmp("ckpack.h5");
  REQUIRE(sim("pack --scene " + sc + " --out " + pack + " --quiet").code == 0);
  const std::string args = "run --scene " + sc + " --init " + pack +
                           " --speed 0.1 --steps 40000 --sample-every 2000 --quiet";
  const std::string ref = tmp("ckref.h5"), out = tmp("ckout.h5"), ck = tmp("run.ck");
  REQUIRE(sim2(args + " --out " + ref).code == 0);
  const std::string launch =
      std::string(VANECELL_ROOT) + "/scripts/mpirun.sh 2 " + VANECELL_BIN_DIR + "/simulate ";
  const std::string ckargs = " --out " + out + " --checkpoint " + ck + " --checkpoint-every 2000";
  for (int ranks : {2, 1}) {
    INFO("resumed at " << ranks << " ranks");
    std::remove(ck.c_str());
    // killed soon after its second checkpoint (the run takes ~2 s on 2 idle cores; 20
    // checkpoints in all)
    kill_when(launch + args + ckargs, domain_path(ck, 2, 1), 0.2, ck);
    REQUIRE_FALSE(vc::testing::exists(out));
    // a kill between F naming a generation and the removal of the one before leaves that
    // one's files behind (a window the timing above hits now and then on a loaded machine):
    // made here for certain, the resumed run must remove it as well
    const long gen = vc::sim::read_checkpoint(ck).generation;
    REQUIRE(gen >= 2);
    const std::string orphan = domain_path(ck, gen - 1, 1);
    if (!vc::testing::exists(orphan)) vc::testing::write_file(orphan, "left by a kill\n");
    const Result r = ranks == 2 ? sim2(args + ckargs + " --resume")
                                : sim(args + ckargs + " --resume --run.threads 1");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK_FALSE(vc::testing::exists(ck));  // the checkpoint and every rank's file removed
    for (long g = 1; g <= 25; ++g) CHECK_FALSE(vc::testing::exists(domain_path(ck, g, 1)));
    auto a = vc::h5::File::open(ref), b = vc::h5::File::open(out);
    const auto pa = a.read<double>(L::position), pb = b.read<double>(L::position);
    REQUIRE(pa.size() == pb.size());
    if (ranks == 2) {
      CHECK(pa == pb);
      CHECK(a.read<double>(L::velocity) == b.read<double>(L::velocity));
      CHECK(a.read<double>(L::monitor_vane_torque) == b.read<double>(L::monitor_vane_torque));
      CHECK(a.read<int64_t>(L::contact_i) == b.read<int64_t>(L::contact_i));
    } else {
      CHECK(vc::testing::lines_with(r.err, "domains are joined and split afresh") == 1);
      // the joined run sums forces in another order: it parts from the reference by
      // rounding, and chaos grows that into another realisation of the same flow over the
      // remaining steps: the late means agree as two realisations of this flow do. Their
      // 5-block errors understate that spread (the blocks of 4,000 steps are correlated):
      // measured with 95d49a6, the late kinetic energy of four realisations (2 ranks; one
      // process at 1 and at 2 threads; this resumed run) spans 4.01..4.73e-7 J and the torque
      // -7.36..-8.66e-6 N m, +-8 % about their means, 2-4x the block errors, and 4 or 5.04 SE
      // of the block errors failed twice. So: within 5.04 SE (t, ~8 degrees of freedom,
      // two-sided 0.1 %) or within 20 % (2.5x the spread measured), whichever is wider.
      for (const char* ds : {L::monitor_kinetic_energy, L::monitor_vane_torque}) {
        const auto ma = vc::testing::mean_late(ref, ds), mb = vc::testing::mean_late(out, ds);
        const double se = std::hypot(ma[1], mb[1]);
        INFO(ds << ": " << ma[0] << " +- " << ma[1] << " against " << mb[0] << " +- " << mb[1]);
        CHECK(ma[2] == mb[2]);
        CHECK(std::fabs(mb[0] - ma[0]) < std::max(5.04 * se, 0.2 * std::fabs(ma[0])));
        CHECK(se < 0.2 * std::fabs(ma[0]));  // a test that can fail: the errors are small
      }
    }
    std::remove(out.c_str());
    std::remove(vc::sim::xdmf_path(out).c_str());
  }
  for (const std::string& p : {pack, ref, vc::sim::xdmf_path(ref)}) std::remove(p.c_str());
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
  refused(
      sim2("run --scene " + scene(2) + " --init " + table + " --speed 0.1 --steps -3 --out " + out),
      "--steps");
  std::remove(tmp("one.tsv").c_str());
}
#endif
