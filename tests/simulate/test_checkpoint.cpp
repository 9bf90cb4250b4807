// Checkpoint and resume (docs/DESIGN.md §5, §10): the engine state round trip is exact, and a
// run killed with SIGKILL at an arbitrary moment and resumed writes datasets identical, bit
// for bit, to an uninterrupted run with the same thread count.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "h5.hpp"
#include "helpers.hpp"
#include "layout.hpp"
#include "simulate/cell/rng.hpp"
#include "simulate/cell/scene_engine.hpp"
#include "simulate/engine/engine.hpp"
#include "simulate/run/checkpoint.hpp"
#include "simulate/run/io.hpp"
#include "simulate/run/schedule.hpp"
#include "tests/support/beds.hpp"
#include "tests/support/tool_run.hpp"

namespace L = vc::layout::samples;
using namespace vc::sim;

namespace {
std::string tmp(const std::string& name) {
  return "/tmp/vanecell_ck_" + std::to_string(getpid()) + "_" + name;
}
bool exists(const std::string& p) { return std::ifstream(p).good(); }
// A polydisperse frictional bed falling into a box: many contacts, rebuilds, wall springs.
std::string write_bed(const std::string& name, int n, uint64_t seed) {
  const std::string p = tmp(name);
  std::ofstream(p) << vc::testing::lattice_bed(n, 9, seed);
  return p;
}
const char* kBoxScene =
    "[geometry]\nkind = \"box\"\nbox = [11.0, 11.0, 30.0]\n[run]\nthreads = 2\nskin = "
    "0.3\ndt_fraction = 0.15\n";

std::string write(const std::string& name, const std::string& text) {
  const std::string p = tmp(name);
  std::ofstream(p) << text;
  return p;
}

// Every dataset of a particle file, compared element by element (exact equality).
void require_same_datasets(const std::string& a, const std::string& b) {
  auto fa = vc::h5::File::open(a), fb = vc::h5::File::open(b);
  const char* f64[] = {L::radius,
                       L::time,
                       L::position,
                       L::velocity,
                       L::angular_velocity,
                       L::contact_force,
                       L::contact_branch,
                       L::contact_point,
                       L::monitor_time,
                       L::monitor_kinetic_energy,
                       L::monitor_vane_torque,
                       L::monitor_bed_height,
                       L::monitor_max_overlap,
                       L::monitor_coordination,
                       L::monitor_wall_torque,
                       L::monitor_wall_force};
  for (const char* d : f64) {
    INFO(d);
    REQUIRE(fa.shape(d) == fb.shape(d));
    const auto x = fa.read<double>(d), y = fb.read<double>(d);
    REQUIRE(x.size() == y.size());
    CHECK(std::memcmp(x.data(), y.data(), x.size() * sizeof(double)) == 0);
  }
  for (const char* d : {L::contact_i, L::contact_j}) {
    INFO(d);
    CHECK(fa.read<int64_t>(d) == fb.read<int64_t>(d));
  }
  CHECK(fa.read<uint64_t>(L::contact_offset) == fb.read<uint64_t>(L::contact_offset));
  CHECK(fa.read<uint64_t>(L::id) == fb.read<uint64_t>(L::id));
  CHECK(fa.read_strings(L::wall_name) == fb.read_strings(L::wall_name));
}

int shell(const std::string& cmd) {
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}
}  // namespace

TEST_CASE("engine state round trip: a restored engine continues bit for bit",
          "[unit][checkpoint]") {
  for (int threads : {1, 2}) {
    auto build = [&] {
      EngineParams prm = test::params(0.8, 0.3, 0.2, 0.4e-3, 9.81, 0.2e-3, threads);
      auto e = std::make_unique<Engine>(prm);
      Rng rng(7);
      for (int k = 0; k < 300; ++k) {
        const int ix = k % 6, iy = (k / 6) % 6, iz = k / 36;
        e->particles().add((ix + 0.7) * 1.1e-3, (iy + 0.7) * 1.1e-3, (iz + 0.6) * 1.1e-3,
                           0.5e-3 * (0.8 + 0.4 * rng.uniform()), test::kRho);
        e->particles().vx.back() = 0.2 * (rng.uniform() - 0.5);
      }
      Wall w[5] = {Wall::plane("x0", 0, 0, 0, 1, 0, 0), Wall::plane("x1", 7e-3, 0, 0, -1, 0, 0),
                   Wall::plane("y0", 0, 0, 0, 0, 1, 0), Wall::plane("y1", 0, 7e-3, 0, 0, -1, 0),
                   Wall::plane("bottom", 0, 0, 0, 0, 0, 1)};
      for (auto& x : w) e->add_wall(x);
      return e;
    };
    auto a = build();
    a->setup();
    a->step(1500);  // a bed with contacts, springs and several rebuilds
    const EngineState st = a->save_state();
    auto b = build();
    b->restore_state(st);
    a->step(1500);
    b->step(1500);
    INFO("threads " << threads);
    const Particles &pa = a->particles(), &pb = b->particles();
    REQUIRE(pa.n_real == pb.n_real);
    CHECK(a->stats().rebuilds > st.stats.rebuilds);  // the continuation rebuilt its lists
    CHECK(pa.id == pb.id);
    CHECK(pa.x == pb.x);
    CHECK(pa.vz == pb.vz);
    CHECK(pa.wx == pb.wx);
    CHECK(pa.fz == pb.fz);
    // the springs of every touching pair, per list entry as a checkpoint holds them
    const EngineState sa = a->save_state(), sb = b->save_state();
    CHECK(sa.pairs.touch == sb.pairs.touch);
    CHECK(sa.pairs.hist == sb.pairs.hist);
    CHECK(std::count(sa.pairs.touch.begin(), sa.pairs.touch.end(), 1) > 0);
    CHECK(a->time() == b->time());
    CHECK(a->steps_done() == b->steps_done());
    // a state whose list offsets are out of order (the same count of entries) is refused,
    // before any pass walks them
    EngineState bad = st;
    REQUIRE(bad.walls.start.size() > 2);
    bad.walls.start[1] = bad.walls.start.back() + 1;
    auto c = build();
    CHECK_THROWS_WITH(c->restore_state(bad), Catch::Contains("inconsistent engine state (lists)"));
  }
}

TEST_CASE("checkpoint file round trip keeps every field", "[unit][checkpoint]") {
  EngineParams prm = test::params(0.8, 0.3, 0.2, 0.5e-3, 9.81, 0.2e-3, 1);
  Engine e(prm);
  for (int k = 0; k < 20; ++k) e.particles().add(0, 0, 1.05e-3 * k + 0.5e-3, 0.5e-3, test::kRho);
  e.add_wall(Wall::plane("bottom", 0, 0, 0, 0, 0, 1));
  e.setup();
  e.step(400);
  Checkpoint c;
  c.scene = "[run]\n";
  c.fingerprint = "steps=1";
  c.dt = e.dt();
  c.engine = e.save_state();
  c.schedule["run"] = {1, 2, 3};
  c.loop = {{"phase", 1.0}, {"sample_every", 600.0}};
  MonitorRow r = monitor_row(e);
  c.monitor = {r, r};
  c.segments = 3;
  const std::string p = tmp("rt.ck");
  write_checkpoint(p, c);
  CHECK(!exists(p + ".tmp"));
  const Checkpoint d = read_checkpoint(p);
  CHECK(d.fingerprint == c.fingerprint);
  CHECK(d.segments == 3);
  CHECK(d.engine.particles.z == c.engine.particles.z);
  CHECK(d.engine.particles.fz == c.engine.particles.fz);
  CHECK(d.engine.particles.id == c.engine.particles.id);
  CHECK(d.engine.walls.hist == c.engine.walls.hist);
  CHECK(d.engine.walls.touch == c.engine.walls.touch);
  CHECK(d.engine.pairs.j == c.engine.pairs.j);
  CHECK(d.engine.x0 == c.engine.x0);
  CHECK(d.engine.stats.rebuilds == c.engine.stats.rebuilds);
  CHECK(d.schedule.at("run") == c.schedule.at("run"));
  CHECK(d.loop == c.loop);
  REQUIRE(d.monitor.size() == 2);
  CHECK(d.monitor[1].wall_force == r.wall_force);
  // the watcher's peek: the step count alone, -1 for no (readable) checkpoint
  CHECK(checkpoint_steps(p) == 400);
  CHECK(checkpoint_steps(p + ".absent") == -1);
  std::ofstream(p + ".text") << "not hdf5\n";
  CHECK(checkpoint_steps(p + ".text") == -1);
  std::remove((p + ".text").c_str());
  std::remove(p.c_str());
  // a particle file is not a checkpoint: one-line error naming the schema
  CHECK_THROWS_WITH(read_checkpoint("/nonexistent/ck.h5"), Catch::Contains("cannot open"));
}

TEST_CASE("SIGKILL at arbitrary moments, then --resume: datasets identical to an uninterrupted run",
          "[blackbox][checkpoint]") {
  const std::string sim = std::string(VANECELL_BIN_DIR) + "/simulate";
  const std::string scene = write("box.toml", kBoxScene), bed = write_bed("bed.tsv", 1200, 3);
  // passive OpenMP waits: the two threads share the machine's cores with other jobs
  const std::string env = "OMP_WAIT_POLICY=passive ";
  const std::string args =
      " run --scene " + scene + " --init " + bed + " --steps 12000 --sample-every 600 --quiet";
  const std::string ref = tmp("ref.h5");
  REQUIRE(shell(env + sim + args + " --out " + ref) == 0);
  REQUIRE(exists(ref));

  // kill points: right after the first checkpoint appears, and just after a later one (the
  // checkpoint of step 4,500 or later: a fixed delay instead let a fast machine finish the
  // run before the kill)
  for (long later : {-1L, 4500L}) {
    const std::string out = tmp("killed.h5"), ck = tmp("run.ck");
    std::remove(out.c_str());
    std::remove(ck.c_str());
    const pid_t pid = vc::testing::spawn(env + "exec " + sim + args + " --out " + out +
                                         " --checkpoint " + ck + " --checkpoint-every 1500");
    REQUIRE(pid >= 0);
    const auto t0 = std::chrono::steady_clock::now();
    while (!exists(ck) && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120))
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    REQUIRE(exists(ck));
    while (checkpoint_steps(ck) < later &&
           std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120))
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    if (later > 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const int status = vc::testing::end_child(pid, SIGKILL);
    INFO("kill after the checkpoint of step >= " << later);
    REQUIRE(WIFSIGNALED(status));  // it really died mid-run
    CHECK(!exists(out));           // no output that looks finished
    REQUIRE(shell(env + sim + args + " --out " + out + " --checkpoint " + ck +
                  " --checkpoint-every 1500 --resume") == 0);
    require_same_datasets(ref, out);
    CHECK(!exists(ck));  // removed once the output is committed
    CHECK(!exists(segment_path(ck, 0)));
    CHECK(exists(tmp("killed.xdmf")));
    std::remove(out.c_str());
    std::remove(tmp("killed.xdmf").c_str());
  }

  // a checkpointed run that is never killed, checkpointing by wall time, equals it as well
  const std::string out2 = tmp("walltime.h5"), ck2 = tmp("wall.ck");
  REQUIRE(shell(env + sim + args + " --out " + out2 + " --checkpoint " + ck2 +
                " --checkpoint-wall 0.05") == 0);
  require_same_datasets(ref, out2);

  // resuming with other options is refused with one line, nothing written
  {
    const std::string out3 = tmp("other.h5"), ck3 = tmp("other.ck");
    const pid_t pid = vc::testing::spawn(env + "exec " + sim + args + " --out " + out3 +
                                         " --checkpoint " + ck3 + " --checkpoint-every 1000");
    for (int w = 0; w < 24000 && !exists(ck3); ++w)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    vc::testing::end_child(pid, SIGKILL);
    const std::string errf = tmp("err.txt");
    const std::string bad = env + sim + " run --scene " + scene + " --init " + bed +
                            " --steps 12000 --sample-every 400 --quiet --out " + out3 +
                            " --checkpoint " + ck3 + " --resume 2>" + errf;
    CHECK(shell(bad) == 1);
    std::ifstream in(errf);
    std::string line, all;
    int nl = 0;
    while (std::getline(in, line)) {
      all += line;
      ++nl;
    }
    CHECK(nl == 1);
    CHECK(all.find("other run options") != std::string::npos);
    CHECK(!exists(out3));
    for (long k = 0; k < 20; ++k) std::remove(segment_path(ck3, k).c_str());
    std::remove(ck3.c_str());
    std::remove(errf.c_str());
  }
  for (const auto& p : {ref, out2, scene, bed, tmp("ref.xdmf"), tmp("walltime.xdmf")})
    std::remove(p.c_str());
}

namespace {
// Root attributes of two particle files: equal (exactly) but for the wall-clock figures. The
// schedule's decisions (spin-up end, steady test, shear estimate, window) are attributes.
void require_same_schedule(const std::string& a, const std::string& b) {
  auto fa = vc::h5::File::open(a), fb = vc::h5::File::open(b);
  const auto names = fa.attr_names("/");
  REQUIRE(names == fb.attr_names("/"));
  for (const auto& k : names) {
    if (k == "wall_seconds" || k == "particle_steps_per_second") continue;
    INFO("attribute " << k);
    if (k == "steady_means" || k == "steady_deviation") {
      CHECK(fa.attr_doubles("/", k) == fb.attr_doubles("/", k));
      continue;
    }
    // the attribute's type decides the reader (a string read of a number throws)
    std::string sa, sb;
    bool is_string = true;
    try {
      sa = fa.attr_string("/", k);
      sb = fb.attr_string("/", k);
    } catch (const std::exception&) { is_string = false; }
    if (is_string)
      CHECK(sa == sb);
    else
      CHECK(fa.attr_doubles("/", k) == fb.attr_doubles("/", k));
  }
}

}  // namespace

// A vane run killed after the vane has turned by many blade widths must resume: the
// fresh-start check of the initial state against the blades at t = 0 does not apply to a
// checkpoint (it refused every resume once the blades had moved). Kill points: before the
// first checkpoint, during spin-up after the vane has turned by ~5 blade widths at the tip,
// and during sampling (sealed segments and a half-written one). The automatic schedule runs
// with a fixed spin-up and window, so the steady-state detector, the shear estimate, the
// sampling plan and the segment numbering all cross a resume.
TEST_CASE(
    "vane cell killed after the vane has turned, wedge and full cell: resume is byte-identical",
    "[blackbox][checkpoint][vane]") {
  const std::string sim = std::string(VANECELL_BIN_DIR) + "/simulate";
  const std::string env = "OMP_WAIT_POLICY=passive ";
  // the tiny cell of test_vane.cpp with a gap of 5 d: blades 2 d long (shaft 2 d, Ri 4 d), 1 d
  // thick
  const std::string cell =
      "[geometry]\nkind = \"vane\"\nRi = 4.0\nRo = 9.0\nheight = 6.0\nHm = 5.0\nblades = 6\n"
      "blade_thickness = 1.0\nshaft_radius = 2.0\n[analysis]\nzmin = 1\n";
  for (int wedge : {2, 6}) {
    const std::string tag = wedge == 6 ? "full" : "wedge";
    DYNAMIC_SECTION(tag) {
      const int threads = wedge == 6 ? 2 : 1;
      const std::string scene = tmp(tag + ".toml");
      std::ofstream(scene) << cell.substr(0, cell.find("[analysis]")) << "wedge_blades = " << wedge
                           << "\n"
                           << cell.substr(cell.find("[analysis]")) << "[run]\nthreads = " << threads
                           << "\n";
      const std::string pack = tmp(tag + "_pack.h5");
      REQUIRE(shell(env + sim + " pack --scene " + scene + " --out " + pack + " --quiet") == 0);
      // V = 0.1: Omega = 22.1 rad/s, dt = 4.71e-6 s: 0.104 mrad per step; a blade is 0.25 rad
      // wide at the tip. Spin-up 2 blocks of 9,580 steps (2 rad), window ~9,600 steps.
      const std::string args =
          " run --scene " + scene + " --init " + pack +
          " --speed 0.1 --snapshots 5 --steady-block 4 --spinup-blocks 2 --window 4 --quiet";
      const std::string ref = tmp(tag + "_ref.h5");
      REQUIRE(shell(env + sim + args + " --out " + ref + " 2>/dev/null") == 0);
      const double omega = 0.1 * std::sqrt(9.81 * 5e-3) / 1e-3;  // Eq. 2, Hm = 5 d
      const double dt = vc::h5::File::open(ref).attr_double("/", "dt");
      // kill when the newest checkpoint has reached this step (-1: before any checkpoint)
      for (long at : {-1L, 12000L, 24000L}) {
        INFO(tag << ": kill at checkpoint step " << at << " (vane turned "
                 << (at > 0 ? at * dt * omega : 0) << " rad)");
        const std::string out = tmp(tag + "_killed.h5"), ck = tmp(tag + "_run.ck");
        std::remove(out.c_str());
        std::remove((out + ".lock").c_str());
        std::remove(ck.c_str());
        const std::string opts = " --out " + out + " --checkpoint " + ck + " --checkpoint-every " +
                                 (at < 0 ? "40000" : "3000");
        const pid_t pid = vc::testing::spawn(env + "exec " + sim + args + opts + " 2>/dev/null");
        REQUIRE(pid >= 0);
        if (at < 0) {
          // as soon as the run has claimed its output (the lock: it steps from there on): a
          // fixed 600 ms had become the whole run of this tiny cell, up to its last
          // checkpoint, once the engine got faster
          vc::testing::wait_until([&] { return exists(out + ".lock"); }, std::chrono::seconds(60),
                                  std::chrono::milliseconds(2));
        } else {
          vc::testing::wait_until([&] { return checkpoint_steps(ck) >= at; },
                                  std::chrono::seconds(300), std::chrono::milliseconds(40));
        }
        const int status = vc::testing::end_child(pid, SIGKILL);
        REQUIRE(WIFSIGNALED(status));  // it really died mid-run
        CHECK(!exists(out));
        const long step = checkpoint_steps(ck);
        if (at < 0)
          CHECK(step == -1);
        else {
          CHECK(step >= at);
          CHECK(step * dt * omega > 1.0);  // the blades stand > 4 blade widths from their start
        }
        const std::string err = tmp(tag + "_err.txt");
        REQUIRE(shell(env + sim + args + opts + " --resume 2>" + err) == 0);
        require_same_datasets(ref, out);
        require_same_schedule(ref, out);
        CHECK(!exists(ck));
        CHECK(!exists(segment_path(ck, 0)));
        std::remove(out.c_str());
        std::remove(err.c_str());
        std::remove(tmp(tag + "_killed.xdmf").c_str());
      }
      for (const auto& p : {scene, pack, ref, tmp(tag + "_ref.xdmf")}) std::remove(p.c_str());
    }
  }
}

TEST_CASE(
    "a checkpoint whose particles lie inside a blade where it stands is refused with one line",
    "[unit][checkpoint][vane]") {
  // an engine state of the tiny wedge, then one particle moved into blade 0 as it stands at
  // the state's time (turned by omega t): resume_engine refuses it naming the wall
  const char* scene_text =
      "[geometry]\nkind = \"vane\"\nRi = 4.0\nRo = 12.0\nheight = 6.0\nHm = 5.0\nblades = 6\n"
      "blade_thickness = 1.0\nshaft_radius = 2.0\nwedge_blades = 2\n[run]\nthreads = 1\n";
  const vc::Scene s = vc::parse_scene(scene_text);
  InitState in;
  // a few particles in the outer region, clear of the blades at any angle
  for (int k = 0; k < 6; ++k) {
    const double th = 0.3 + 0.3 * k, rho = 8e-3;
    in.x.push_back(rho * std::cos(th));
    in.y.push_back(rho * std::sin(th));
    in.z.push_back(1e-3);
    in.radius.push_back(5e-4);
    for (auto* v : {&in.vx, &in.vy, &in.vz, &in.wx, &in.wy, &in.wz}) v->push_back(0.0);
  }
  auto e = make_engine(s, in, 0.1);
  e->setup();
  e->step(6000);  // the vane turns by 0.62 rad, 2.5 blade widths at the tip
  EngineState st = e->save_state();
  // untouched: accepted (the particles are checked against the blades at t, not at 0)
  REQUIRE_NOTHROW(resume_engine(s, st, 0.1, "ck.h5"));
  // particle 0 moved onto the mid-line of blade 0 where it stands now
  const Wall& b0 = e->walls()[3];
  REQUIRE(b0.kind == WallKind::Plate);
  const double th = b0.theta0 + b0.omega * e->time(), rho = 3e-3;
  st.particles.x[0] = rho * std::cos(th);
  st.particles.y[0] = rho * std::sin(th);
  st.particles.z[0] = 1e-3;
  CHECK_THROWS_WITH(resume_engine(s, st, 0.1, "ck.h5"),
                    Catch::Contains("ck.h5") && Catch::Contains("inside the wall 'blade0'"));
  // where the blade stood at t = 0 the same particle is fine now, if clear of every wall
  const double th0 = b0.theta0;
  st.particles.x[0] = rho * std::cos(th0);
  st.particles.y[0] = rho * std::sin(th0);
  REQUIRE(std::fabs(th - th0) > 0.5);
  CHECK_NOTHROW(resume_engine(s, st, 0.1, "ck.h5"));
}
