// The run schedule (schedule.hpp): steady-state detection on series with known behaviour,
// the tip shear-rate estimate on a known profile, the sampling plan's strain, checkpoint
// round trips of the schedule state, and the .xdmf sidecar (well-formed, right datasets).
#include <unistd.h>
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "h5.hpp"
#include "layout.hpp"
#include "simulate/cell/rng.hpp"
#include "simulate/run/io.hpp"
#include "simulate/run/schedule.hpp"
#include "simulate/run/xdmf.hpp"
#include "tests/support/xdmf_check.hpp"

using namespace vc::sim;

namespace {
std::string tmp(const std::string& name) {
  return "/tmp/vanecell_run_" + std::to_string(getpid()) + "_" + name;
}

// Gaussian noise from the project's portable generator (Box-Muller).
struct Noise {
  Rng r;
  explicit Noise(uint64_t s) : r(s) {}
  double operator()() {
    const double u = std::max(1e-300, r.uniform()), v = r.uniform();
    return std::sqrt(-2 * std::log(u)) * std::cos(2 * 3.14159265358979 * v);
  }
};

// A detector of three monitor series in blocks of `block` s, from t = 0.
SteadyDetector detector(double block, std::vector<std::string> names = {"a", "b", "c"}) {
  SteadyParams p;
  p.block = block;
  return SteadyDetector(p, std::move(names), 0.0);
}

// Feeds x(t) sampled every dt until steady or t_max; returns the steady time (or -1).
template <class F>
double feed(SteadyDetector& d, F x, double dt, double t_max) {
  for (double t = 0; t < t_max; t += dt)
    if (d.add(t, {x(t), 1.0, 2.0})) return d.steady_time();
  return -1;
}

size_t count(const std::string& s, const std::string& sub) {
  size_t n = 0;
  for (size_t k = s.find(sub); k != std::string::npos; k = s.find(sub, k + 1)) ++n;
  return n;
}
}  // namespace

TEST_CASE("steady detector: a relaxing series becomes steady once its change is below the noise",
          "[unit][schedule]") {
  // x(t) = 1 - exp(-t/tau) + 0.01 noise; blocks of 1 s, tau = 2 s. The step between block
  // means is about exp(-t/tau) (1 - exp(-1/2)) ~ 0.4 exp(-t/tau); it falls below the larger of
  // 2 % and 2 SE (SE ~ 0.005) at t ~ tau ln(0.4/0.02) = 6 s; K = 3 more pairs plus the b vs
  // b-3 drift test (3 steps ~ 1.2 exp(-t/tau) < 0.02 at t ~ 8.2 s) put steady near 9-11 s.
  SteadyDetector d = detector(1.0, {"torque", "ke", "bed"});
  Noise nz(1);
  const double ts = feed(
      d, [&](double t) { return 1 - std::exp(-t / 2.0) + 0.01 * nz(); }, 0.01, 60);
  CHECK(ts >= 8.0);
  CHECK(ts <= 12.0);
  CHECK(d.steady());
  CHECK(d.describe().find("met") != std::string::npos);
  for (double v : d.deviation()) CHECK(v <= 1.0);
}

TEST_CASE("steady detector: stationary noise is steady after K + 1 blocks; a slow drift never is",
          "[unit][schedule]") {
  {
    SteadyDetector d = detector(0.5);
    Noise nz(2);
    const double ts = feed(
        d, [&](double) { return 5.0 + nz(); }, 0.005, 20);  // 20 % noise
    CHECK(ts == Approx(2.0));  // blocks 0..3 closed: 3 agreeing pairs + drift test
  }
  {
    // a drift of 1.2 % per block passes every neighbour test (< 2 %) but not block b vs b-3
    SteadyDetector d = detector(0.5);
    const double ts = feed(
        d, [&](double t) { return 1.0 + 0.024 * t; }, 0.005, 30);
    CHECK(ts < 0);
    CHECK(!d.steady());
    CHECK(d.blocks() > 50);
  }
}

TEST_CASE("steady detector state survives a checkpoint mid-block", "[unit][schedule]") {
  SteadyDetector a = detector(1.0);
  Noise na(3);
  auto x = [](double t, double n) { return 1 - std::exp(-t / 2.0) + 0.01 * n; };
  std::vector<double> noise;
  for (int k = 0; k < 6000; ++k) noise.push_back(na());
  for (int k = 0; k < 337; ++k) a.add(0.01 * k, {x(0.01 * k, noise[k]), 1, 2});
  SteadyDetector b = detector(1.0);
  b.restore(a.save());
  for (int k = 337; k < 6000; ++k) {
    a.add(0.01 * k, {x(0.01 * k, noise[k]), 1, 2});
    b.add(0.01 * k, {x(0.01 * k, noise[k]), 1, 2});
  }
  CHECK(a.steady() == b.steady());
  CHECK(a.steady_time() == b.steady_time());
  CHECK(a.save() == b.save());
}

TEST_CASE("tip shear rate: -r d(omega)/dr of a known profile, restricted to the tip layer",
          "[unit][schedule]") {
  const double d = 1e-3, Ri = 8e-3;
  // omega(r) = W (1 - (r - Ri)/L): -r d omega/dr = r W / L; at r_c = Ri + d: (Ri + d) W / L
  const double W = 2.0, Lw = 5e-3;
  Particles p;
  Rng rng(5);
  for (int k = 0; k < 20000; ++k) {
    const double r = Ri - 3e-3 + 10e-3 * rng.uniform(), th = 2.0 * rng.uniform(),
                 z = 5e-3 * rng.uniform();
    const double om = W * (1 - (r - Ri) / Lw);
    const size_t i = p.add(r * std::cos(th), r * std::sin(th), z, 0.5e-3, 2400);
    p.vx[i] = -om * r * std::sin(th);
    p.vy[i] = om * r * std::cos(th);
  }
  ShearEstimator s(Ri, d, 2e-3);
  s.add(0, p);
  s.add(1, p);
  double n = 0;
  CHECK(s.gamma_dot(0, 1, &n) == Approx((Ri + d) * W / Lw).epsilon(1e-9));
  CHECK(n > 0);
  CHECK(s.gamma_dot(5, 9) == 0);  // no data: undetermined, not a guess
  ShearEstimator t(Ri, d, 2e-3);
  t.restore(s.save());
  CHECK(t.gamma_dot(0, 1) == s.gamma_dot(0, 1));
}

TEST_CASE("sampling plan: the snapshots span the requested strain, and not much more",
          "[unit][schedule]") {
  const double dt = 4.7e-6;
  for (double g : {0.05, 2.3, 24.0, 400.0}) {
    const SamplePlan p = plan_sampling(g, 10, 100, dt);
    INFO("gamma_dot " << g);
    CHECK(p.snapshots == 100);
    CHECK(p.window == Approx(99 * p.sample_every * dt));
    CHECK(p.strain >= 10.0);
    CHECK(g * 99 * (p.sample_every - 1) * dt < 10.0);  // one step less per interval falls short
  }
  CHECK_THROWS_WITH(plan_sampling(0, 10, 100, dt), Catch::Contains("shear rate"));
  CHECK_THROWS_WITH(plan_sampling(1, 10, 1, dt), Catch::Contains("snapshots"));
  // Eq. 2: V = Omega d / sqrt(g Hm)
  vc::Scene s;
  s.geometry.Hm = 5;
  s.particles.d_mean = 1e-3;
  s.run.gravity = 9.81;
  CHECK(vc::omega_from_speed(s, 0.04) * 1e-3 / std::sqrt(9.81 * 5e-3) == Approx(0.04));
}

TEST_CASE("xdmf sidecar: well-formed XDMF 3, one temporal grid per snapshot, whole-dataset items",
          "[unit][xdmf]") {
  const std::string x = xdmf_text("samples.h5", 3, 17, {0.1, 0.2, 0.3});
  std::string why;
  INFO(why);
  REQUIRE(vc::testing::well_formed(x, &why));
  CHECK(x.find("<Xdmf Version=\"3.0\"") != std::string::npos);
  CHECK(count(x, "CollectionType=\"Temporal\"") == 1);
  CHECK(count(x, "<Time Value=") == 3);
  CHECK(count(x, "<Topology TopologyType=\"Polyvertex\" NumberOfElements=\"17\"") == 3);
  // snapshot s reads the views of row s (no slabs: the Xdmf3 readers skip them)
  for (const char* set : {"position", "velocity", "angular_velocity"})
    for (int s = 0; s < 3; ++s)
      CHECK(count(x, "samples.h5:/snapshot_views/" + std::to_string(s) + "/" + set +
                         "</DataItem>") == 1);
  CHECK(count(x, "HyperSlab") == 0);
  CHECK(count(x, "Dimensions=\"17 3\" NumberType=\"Float\" Precision=\"8\"") == 9);
  CHECK(count(x, "samples.h5:/particles/radius</DataItem>") == 3);
  // the id as the vertex of each row and as an array, signed (Xdmf3 has no unsigned 64-bit)
  CHECK(count(x, "NumberType=\"Int\" Precision=\"8\" Format=\"HDF\">samples.h5:/particles/id<") ==
        6);
  for (const char* a :
       {"Name=\"radius\"", "Name=\"velocity\"", "Name=\"angular_velocity\"", "Name=\"id\""})
    CHECK(count(x, a) == 3);
  // a file written before the views existed: slabs (the XDMF reader opens those)
  const std::string old = xdmf_text("samples.h5", 3, 17, {0.1, 0.2, 0.3}, false);
  REQUIRE(vc::testing::well_formed(old, &why));
  CHECK(count(old, "ItemType=\"HyperSlab\" Dimensions=\"1 17 3\"") == 9);
  CHECK(old.find(">2 0 0 1 1 1 1 17 3<") != std::string::npos);
  CHECK(xdmf_path("out/V0.01/samples.h5") == "out/V0.01/samples.xdmf");
}

TEST_CASE("simulate run writes a matching sidecar; automatic schedule needs a vane",
          "[blackbox][xdmf]") {
  const std::string scene = tmp("none.toml"), table = tmp("pair.tsv"), out = tmp("pair.h5");
  std::ofstream(scene) << "[geometry]\nkind = \"none\"\n[run]\ngravity = 0.0\nthreads = 1\n";
  std::ofstream(table)
      << "-0.0006 0 0  0.02 0 0  0 0 5  0.0005\n0.0006 0.0001 0 -0.02 0 0  0 0 0  0.0005\n";
  const std::string sim = std::string(VANECELL_BIN_DIR) + "/simulate";
  REQUIRE(std::system((sim + " run --scene " + scene + " --init " + table +
                       " --steps 1000 --sample-every 100 --out " + out + " --quiet")
                          .c_str()) == 0);
  const std::string xp = tmp("pair.xdmf");
  std::ifstream in(xp);
  REQUIRE(in.good());
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string x = ss.str();
  std::string why;
  CHECK(vc::testing::well_formed(x, &why));
  const std::string base = out.substr(out.rfind('/') + 1);
  // every item names a dataset of the file with as many values as it says
  size_t items = 0;
  const auto bad = vc::testing::hdf_item_problems(x, base, out, &items);
  for (const auto& b : bad) INFO(b);
  CHECK(bad.empty());
  CHECK(items == 10 * 6);  // per snapshot: vertices, position, 2 vectors, radius, id
  CHECK(count(x, "Dimensions=\"2 3\"") == 30);
  auto f = vc::h5::File::open(out);
  // a view is row s of its set, with no data of its own
  CHECK(f.read<double>(vc::sim::snapshot_view(7, vc::layout::samples::velocity)) ==
        f.read_rows<double>(vc::layout::samples::velocity, 7, 1));
  CHECK(f.shape(vc::layout::samples::position) == vc::h5::Shape{10, 2, 3});
  CHECK(f.attr_string("/", "schedule") == "fixed");
  // without --steps, kind none has no shear rate to size a window: a clear one-line error
  const std::string err = tmp("err.txt");
  const int st = std::system((sim + " run --scene " + scene + " --init " + table + " --out " +
                              tmp("auto.h5") + " 2>" + err)
                                 .c_str());
  CHECK(WEXITSTATUS(st) == 1);
  std::ifstream e(err);
  std::string line;
  std::getline(e, line);
  CHECK(line.find("--steps is required") != std::string::npos);
  for (const auto& p : {scene, table, out, xp, err}) std::remove(p.c_str());
}

TEST_CASE(
    "fixed schedule in physical time: --spinup-blocks and --window set spin-up and window whatever "
    "the criterion says",
    "[blackbox][schedule]") {
  // the tiny vane cell of test_vane.cpp; V = 0.1: Omega = 22.1 rad/s, a block of 10 d/(Omega Ri) =
  // 0.113 s
  const std::string scene = tmp("tiny.toml"), pack = tmp("tiny_pack.h5"), out = tmp("tiny_run.h5"),
                    err = tmp("tiny_err.txt");
  std::ofstream(scene)
      << "[geometry]\nkind = \"vane\"\nRi = 4.0\nRo = 12.0\nheight = 6.0\nHm = 5.0\nblades = 6\n"
         "blade_thickness = 1.0\nshaft_radius = 2.0\nwedge_blades = 2\n[run]\nthreads = "
         "1\n[analysis]\nzmin = 1\n";
  const std::string sim = std::string(VANECELL_BIN_DIR) + "/simulate";
  REQUIRE(std::system((sim + " pack --scene " + scene + " --out " + pack + " --quiet").c_str()) ==
          0);
  const std::string run =
      sim + " run --scene " + scene + " --init " + pack + " --speed 0.1 --snapshots 5 --out " + out;
  REQUIRE(std::system((run + " --spinup-blocks 2 --window 4 --monitor-every 50 --quiet 2>" + err)
                          .c_str()) == 0);
  auto f = vc::h5::File::open(out);
  const double d = 1e-3, Ri = 4e-3, omega = 0.1 * std::sqrt(9.81 * 5e-3) / d;  // Eq. 2, Hm = 5 d
  const double dt = f.attr_double("/", "dt"), block = 10 * d / (omega * Ri);
  CHECK(f.attr_double("/", "steady_block") == Approx(block));
  // spin-up: exactly two blocks, to within the one monitor interval that detects the block end
  CHECK(f.attr_double("/", "spinup_time") >= 2 * block - 1e-12);
  CHECK(f.attr_double("/", "spinup_time") <= 2 * block + 50 * dt + 1e-12);
  CHECK(f.attr_int("/", "steady_reached") ==
        0);  // two blocks are too few for the test of K = 3 pairs
  // window: 4 tip times d/(Omega Ri), rounded up to whole steps per snapshot interval
  const double W = 4 * d / (omega * Ri);
  CHECK(f.attr_double("/", "sample_window") >= W - 1e-12);
  CHECK(f.attr_double("/", "sample_window") <= W + 4 * dt + 1e-12);
  CHECK(f.shape(vc::layout::samples::position)[0] == 5);
  // the fixed spin-up is shorter than the steady test: said once on stderr
  std::ifstream e(err);
  std::stringstream ss;
  ss << e.rdbuf();
  CHECK(ss.str().find("shorter than the steady-state test") != std::string::npos);
  // refused: negative values, and the combination with --steps (a fixed step count has no spin-up)
  for (const std::string bad : {"--spinup-blocks -1", "--window -2", "--steps 100 --window 3",
                                "--steps 100 --spinup-blocks 4"}) {
    const int st = std::system((run + " " + bad + " --quiet 2>" + err).c_str());
    INFO(bad);
    CHECK(WEXITSTATUS(st) == 1);
    std::ifstream e2(err);
    std::string line, rest;
    std::getline(e2, line);
    CHECK(line.find("error") != std::string::npos);
    CHECK(!std::getline(e2, rest));
  }
  for (const auto& p : {scene, pack, out, err, tmp("tiny_run.xdmf")}) std::remove(p.c_str());
}

TEST_CASE(
    "window plan: the snapshots span at least the window, by less than one step per interval more",
    "[unit][schedule]") {
  const double dt = 4.7e-6;
  for (double W : {1e-5, 0.05, 3.0}) {
    const SamplePlan p = plan_window(W, 20.0, 40, dt);
    INFO("window " << W);
    CHECK(p.window >= W);
    CHECK(p.window < W + 39 * dt + 1e-15);
    CHECK(p.strain == Approx(20.0 * p.window));
  }
  CHECK_THROWS_WITH(plan_window(0, 1, 10, dt), Catch::Contains("--window"));
}
