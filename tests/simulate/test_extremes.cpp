// simulate run at the edges (docs/DESIGN.md §4 on V = 0.4, §10): the slowest and fastest vane
// speeds on a tiny vane cell run stably or stop with a one-line diagnosis naming the limit; a time
// step at the stability edge is caught before any non-finite number reaches a file.
//
// Measured (falling polydisperse bed, glass Y = 2e7, monitor every 50 steps): stable up to
// dt_fraction 1.45, the overlap guard fires at 1.5 and the non-finite guard at >= 2 (the
// neighbour-list rebuild sees the non-finite position first). The CLI refuses dt_fraction > 1,
// a margin of ~1.45 to the blow-up. V = 0.4 in the tiny cell (Hm = 3 d, tip 0.27 m/s) runs;
// at the paper cell's V = 0.4 tip speed (5.45 m/s) the overlap guard stops it at t ~ 0.5 ms.
#include <sys/wait.h>
#include <unistd.h>
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "h5.hpp"
#include "helpers.hpp"
#include "layout.hpp"
#include "simulate/cell/rng.hpp"
#include "simulate/cell/scene_engine.hpp"
#include "simulate/engine/engine.hpp"
#include "simulate/run/guards.hpp"
#include "simulate/run/io.hpp"
#include "tests/support/tool_run.hpp"

namespace L = vc::layout::samples;
using namespace vc::sim;

namespace {
using vc::testing::exists;
std::string tmp(const std::string& name) { return vc::testing::tmp_path("sx", name); }
vc::testing::Result sim(const std::string& args) { return vc::testing::run_tool("simulate", args); }
long lines(const std::string& s) { return vc::testing::count_lines(s); }

// tiny vane cell: a 2-blade wedge of a 6-blade vane, Ri = 4 d, Ro = 9 d, bed 5 d (~170 beads)
const char* kTiny =
    "[geometry]\nkind = \"vane\"\nRi = 4.0\nRo = 9.0\nheight = 5.0\nHm = 3.0\nblades = "
    "6\nblade_thickness = 1.0\n"
    "shaft_radius = 2.0\nwedge_blades = 2\n[run]\nthreads = 1\n[analysis]\nzmin = 1.0\n";

void check_finite_file(const std::string& path) {
  auto f = vc::h5::File::open(path);
  for (const char* d :
       {L::position, L::velocity, L::angular_velocity, L::contact_force, L::monitor_vane_torque})
    for (double v : f.read<double>(d)) REQUIRE(std::isfinite(v));
  for (double v : f.read<double>(L::monitor_max_overlap)) CHECK(v < 0.10);
}
}  // namespace

TEST_CASE("vane speeds V = 0.0005 and V = 0.4 on a tiny cell: stable, or a one-line diagnosis",
          "[blackbox][extremes]") {
  const std::string scene = tmp("tiny.toml"), pack = tmp("pack.h5");
  std::ofstream(scene) << kTiny;
  const vc::testing::Result p = sim("pack --scene " + scene + " --out " + pack + " --quiet");
  INFO(p.err);
  REQUIRE(p.code == 0);
  for (double V : {0.0005, 0.4}) {
    const std::string out = tmp("V.h5");
    const vc::testing::Result r =
        sim("run --scene " + scene + " --init " + pack + " --speed " + std::to_string(V) +
            " --steps 4000 --sample-every 1000 --out " + out + " --quiet");
    INFO("V = " << V << ": " << r.err);
    REQUIRE(r.code == 0);
    check_finite_file(out);
    auto f = vc::h5::File::open(out);
    CHECK(f.attr_double("/", L::attr_omega) == Approx(V * std::sqrt(9.81 * 3e-3) / 1e-3));
    std::remove(out.c_str());
    std::remove(tmp("V.xdmf").c_str());
  }
  // V = 0.4 at the paper cell's tip speed Omega Ri = 0.4 sqrt(g 25 d) / d * 27.5 d = 5.45 m/s:
  // Hm = 25 (27.5/4)^2 d gives the tiny cell the same tip speed. The blades hit the beads far
  // faster than the contact law resolves: the overlap guard must stop it, naming the limit.
  const std::string out = tmp("fast.h5");
  const vc::testing::Result r =
      sim("run --scene " + scene + " --geometry.Hm 1181.64 --init " + pack +
          " --speed 0.4 --steps 8000 --sample-every 1000 --out " + out);
  INFO(r.err);
  CHECK(r.code == 1);
  CHECK(r.err.find("error: unstable run") != std::string::npos);
  CHECK(r.err.find("overlap") != std::string::npos);
  CHECK(r.err.find("10% limit") != std::string::npos);
  CHECK(!exists(out));
  CHECK(!exists(out + ".tmp"));
  CHECK(!exists(tmp("fast.xdmf")));
  for (const auto& f : {scene, pack, tmp("pack.xdmf")}) std::remove(f.c_str());
}

TEST_CASE("time step at the stability edge: the guards fire before a non-finite state is written",
          "[physics][extremes]") {
  // a falling polydisperse frictional bed in a box (impacts ~0.1 m/s) at dt = f t_Rayleigh
  vc::Scene s;
  s.geometry.kind = "box";
  s.geometry.box = {11.0, 11.0, 30.0};
  s.run.threads = 1;
  s.run.skin = 0.3;
  InitState in;
  Rng rng(11);
  for (int k = 0; k < 800; ++k) {
    const int ix = k % 9, iy = (k / 9) % 9, iz = k / 81;
    in.x.push_back((ix + 0.8) * 1.15e-3);
    in.y.push_back((iy + 0.8) * 1.15e-3);
    in.z.push_back((iz + 0.6) * 1.15e-3);
    in.radius.push_back(0.5e-3 * (0.8 + 0.4 * rng.uniform()));
    in.vx.push_back(0.1 * (rng.uniform() - 0.5));
    for (auto* v : {&in.vy, &in.vz, &in.wx, &in.wy, &in.wz}) v->push_back(0.0);
  }
  auto run = [&](double f, std::string* err) {
    s.run.dt_fraction = 0.2;
    auto ref = make_engine(s, in);
    EngineParams prm = ref->params();
    prm.dt = ref->dt() * f / 0.2;  // beyond the CLI's limit through the engine API
    Engine e(prm);
    for (size_t i = 0; i < in.size(); ++i) {
      e.particles().add(in.x[i], in.y[i], in.z[i], in.radius[i], s.particles.density);
      e.particles().vx[i] = in.vx[i];
    }
    add_scene_walls(e, s);
    e.setup();
    long written = 0;
    try {
      for (double t = 0; t < 0.05; t = e.time()) {
        e.step(50);
        check_stability(e, s, nullptr);  // what simulate run does at every monitor row
        e.reset_stats();
        // what the writers do: refuses a non-finite state (internal error)
        vc::sim::for_each_state_array(e, [](int, const double*) {});
        ++written;
      }
    } catch (const vc::Error& x) { *err = x.what(); }
    return written;
  };
  for (double f : {1.0, 1.2, 1.4}) {
    std::string err;
    run(f, &err);
    INFO("dt_fraction " << f << ": " << err);
    CHECK(err.empty());
  }
  for (double f : {1.6, 2.0, 4.0}) {
    std::string err;
    const long written = run(f, &err);
    INFO("dt_fraction " << f << ": " << err << " after " << written << " rows");
    CHECK(err.find("unstable run") !=
          std::string::npos);  // the stability guard, never the writer's refusal
    CHECK(err.find("internal") == std::string::npos);
  }
  // the CLI refuses what lies beyond the limit, one line, before doing anything
  const std::string scene = tmp("box.toml"), table = tmp("bed.tsv");
  std::ofstream(scene)
      << "[geometry]\nkind = \"box\"\nbox = [11.0, 11.0, 30.0]\n[run]\nthreads = 1\n";
  std::ofstream(table) << "0.005 0.005 0.005 0 0 0 0 0 0 0.0005\n";
  const vc::testing::Result r = sim("run --scene " + scene + " --init " + table +
                                    " --run.dt_fraction 1.01 --steps 10 --out " + tmp("x.h5"));
  CHECK(r.code == 1);
  CHECK(lines(r.err) == 1);
  CHECK(r.err.find("stability limit") != std::string::npos);
  CHECK(!exists(tmp("x.h5")));
  std::remove(scene.c_str());
  std::remove(table.c_str());
}
