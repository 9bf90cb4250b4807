// simulate at the edges of its parameters (docs/DESIGN.md §5, §10): time-step fraction
// up to and beyond the blow-up point, restitution 0.05..1, friction 0..1, polydispersity
// 0..0.5, Young's modulus 1e5..1e10, one particle, no particle, heavy initial overlap.
// Everything goes through the scene -> engine path of the driver (make_engine, time_step,
// check_stability) or bin/simulate, so the numbers are the tool's. Each case ends in a sound
// answer with a stated accuracy or a one-line vc::Error; never a NaN. Measured limits: see
// docs/LIMITS.md. (Pair/wall contact physics at the default parameters, energy-drift order
// and rejected inputs are in tests/simulate; not repeated here. tests/simulate/test_extremes.cpp
// holds the vane-speed cases V = 0.0005 and 0.4 of bin/simulate and the time step at and beyond
// the stability edge for a bed, including the refusal of dt_fraction > 1; each is checked once.)
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <functional>

#include "error.hpp"
#include "h5.hpp"
#include "helpers.hpp"
#include "layout.hpp"
#include "scene.hpp"
#include "simulate/cell/rng.hpp"
#include "simulate/cell/scene_engine.hpp"
#include "simulate/contact/contact.hpp"
#include "simulate/contact/scene_law.hpp"
#include "simulate/engine/engine.hpp"
#include "simulate/run/guards.hpp"
#include "simulate/run/io.hpp"
#include "simulate/run/settle.hpp"
#include "tests/simulate/helpers.hpp"

using namespace vc::sim;
using vc::extremes::tmp;
using vc::sim::test::reference_restitution;
using vc::sim::test::sphere_mass;

namespace {

constexpr double kD = 1e-3, kR = 0.5e-3, kRho = 2400;

vc::Scene pair_scene(double e_rest, double mu, double f, double young = 2e7, double poly = 0.0) {
  vc::Scene s;
  s.geometry.kind = "none";
  s.particles.d_mean = kD;
  s.particles.polydispersity = poly;
  s.particles.density = kRho;
  s.material.young = young;
  s.material.restitution = e_rest;
  s.material.friction = mu;
  s.material.wall_friction = mu;
  s.run.gravity = 0;
  s.run.dt_fraction = f;
  s.run.threads = 1;
  return s;
}

void add(InitState& in, double x, double y, double z, double vx, double vy, double vz, double r) {
  in.x.push_back(x);
  in.y.push_back(y);
  in.z.push_back(z);
  in.vx.push_back(vx);
  in.vy.push_back(vy);
  in.vz.push_back(vz);
  in.wx.push_back(0);
  in.wy.push_back(0);
  in.wz.push_back(0);
  in.radius.push_back(r);
}

struct Impact {
  bool done = false;
  double vratio = 0;    // separation speed / impact speed
  double duration = 0;  // s
  double peak = 0;      // peak overlap / R
  long steps = 0;       // time steps in contact
};

// Head-on pair of radius R at relative speed v, through make_engine; the stability guard of
// the driver is checked every step (it throws vc::Error).
// gap: initial surface gap (sets the phase of the first contact step within dt).
Impact head_on(const vc::Scene& s, double v, double R = kR, double gap = 2e-7) {
  InitState in;
  add(in, -R - 0.5 * gap, 0, 0, 0.5 * v, 0, 0, R);
  add(in, R + 0.5 * gap, 0, 0, -0.5 * v, 0, 0, R);
  auto e = make_engine(s, in);
  e->setup();
  const Particles& p = e->particles();
  auto ov = [&] { return 2 * R - std::fabs(p.x[1] - p.x[0]); };
  Impact im;
  double prev = ov(), t_on = -1;
  for (long k = 0; k < 10000000; ++k) {
    e->step(1);
    check_stability(*e, s, nullptr);
    const double d = ov();
    if (t_on < 0 && d > 0 && prev <= 0) t_on = e->time() - e->dt() * d / (d - prev);
    if (t_on >= 0) {
      im.peak = std::max(im.peak, d / R);
      ++im.steps;
    }
    if (t_on >= 0 && d <= 0 && prev > 0) {
      im.duration = e->time() - e->dt() * d / (d - prev) - t_on;
      im.vratio = (p.vx[1] - p.vx[0]) * (p.x[1] > p.x[0] ? 1 : -1) / v;
      im.done = true;
      break;
    }
    prev = d;
  }
  return im;
}

}  // namespace

TEST_CASE("dt_fraction up to the refusal limit: elastic pair energy error, worst phase",
          "[extremes][simulate][dt]") {
  const double v = 0.1;  // m/s, a typical shear-band collision speed
  for (double f : {0.05, 0.1, 0.2, 0.35, 0.5, 0.8, 1.0}) {
    // The error depends on where the first contact step falls within dt: worst of 8 phases.
    double err = 0;
    long steps = 0;
    for (int k = 0; k < 8; ++k) {
      const vc::Scene s = pair_scene(1.0, 0.0, f);
      const double dt = time_step(s, kR);
      const Impact im = head_on(s, v, kR, 2e-7 + v * dt * k / 8.0);
      REQUIRE(im.done);
      REQUIRE(std::isfinite(im.vratio));
      err = std::max(err, std::fabs(im.vratio * im.vratio - 1));  // relative KE error
      steps = im.steps;
    }
    INFO("f = " << f << ": " << steps
                << " steps per contact, worst |KE_after/KE_before - 1| = " << err);
    VERBOSE("dt f=%g steps/contact=%ld worst_KE_err=%.3g\n", f, steps, err);
    if (f <= 0.1) CHECK(err < 5e-4);
    if (f <= 0.2) CHECK(err < 3e-3);
    if (f <= 0.5) CHECK(err < 3e-2);
    CHECK(err < 0.2);  // still a bounce, even at the limit
  }
  // (f > 1 is refused before anything runs: tests/simulate/test_extremes.cpp, "time step at
  // the stability edge")
}

// Beyond the refusal limit, through the engine directly (what f > 1 would do if the driver
// let it through): the overlap guard alone does not catch a single over-stepped collision,
// which gains energy silently. This is why check_scene refuses f > 1 (kMaxDtFraction).
TEST_CASE(
    "dt beyond the limit (engine API): over-stepped contacts gain energy, the f > 1 refusal is "
    "what protects",
    "[extremes][simulate][dt]") {
  const double v = 0.1;
  double worst_gain_f3 = 0;
  for (double f : {1.5, 3.0, 6.0}) {
    double worst = 0;
    bool guard = false;
    for (int k = 0; k < 8; ++k) {
      EngineParams prm;
      prm.law = ContactLaw::from_material(2e7, 0.22, 1.0, 0.0);
      prm.dt = f * rayleigh_time(kR, kRho, 2e7, 0.22);
      prm.skin = 2e-4;
      prm.threads = 1;
      Engine e(prm);
      auto& p = e.particles();
      const double gap = 2e-7 + v * prm.dt * k / 8.0;
      p.add(-kR - 0.5 * gap, 0, 0, kR, kRho);
      p.add(kR + 0.5 * gap, 0, 0, kR, kRho);
      p.vx[0] = 0.5 * v;
      p.vx[1] = -0.5 * v;
      e.setup();
      const vc::Scene s = pair_scene(1.0, 0.0, 1.0);
      try {
        for (int st = 0; st < 400; ++st) {
          e.step(1);
          check_stability(e, s, nullptr);
        }
      } catch (const vc::Error&) {
        guard = true;  // overlap runaway caught: fine
      }
      REQUIRE(e.state_finite());  // never a NaN, guard or not
      worst = std::max(worst, std::fabs(p.vx[1] - p.vx[0]) / v);
    }
    VERBOSE("beyond f=%g worst v_after/v=%.4g guard=%d\n", f, worst, int(guard));
    INFO("f = " << f << ": worst separation speed / impact speed " << worst);
    if (f == 3.0) worst_gain_f3 = worst;
  }
  // at 3 Rayleigh times per step the elastic pair leaves faster than it came: a silent energy
  // gain that only the refusal of f > 1 prevents
  CHECK(worst_gain_f3 > 1.05);
}

TEST_CASE("a packed bed stays settled at dt_fraction 1.0 (the largest accepted)",
          "[extremes][simulate][dt][blackbox]") {
  // pour 120 spheres into a 6 x 6 x 14 d box at f = 0.2 and f = 1.0, six seeds each: all
  // settle, without the guard firing, to the same mean packing fraction. One pour of 120
  // spheres scatters by ~0.016 from seed to seed (measured), so the means of six differ by
  // 0.009 (1 sd) when nothing is wrong: 0.03 is 3.3 sd.
  double phi[2] = {0, 0};
  const int seeds = 6;
  int k = 0;
  for (double f : {0.2, 1.0}) {
    for (int seed = 1; seed <= seeds; ++seed) {
      const std::string out = tmp("pack_f" + std::to_string(k) + ".h5");
      const auto scene =
          vc::extremes::write_file("pack.toml",
                                   "[geometry]\nkind = \"box\"\nbox = [6.0, 6.0, "
                                   "14.0]\n[particles]\ncount = 120\n[run]\nthreads = 1\n");
      auto r = vc::extremes::run_tool("simulate", "pack --scene " + scene + " --run.dt_fraction " +
                                                      std::to_string(f) + " --run.seed " +
                                                      std::to_string(seed) + " --out " + out);
      INFO("f = " << f << " seed " << seed << " stderr: " << r.err);
      REQUIRE(r.code == 0);
      auto h = vc::h5::File::open(out);
      phi[k] += h.attr_double("/", "packing_fraction") / seeds;
      auto x = h.read<double>(vc::layout::samples::position);
      CHECK(vc::extremes::all_finite(x));
      std::remove(out.c_str());
    }
    VERBOSE("pack f=%g mean phi=%.4f\n", f, phi[k]);
    ++k;
  }
  INFO("mean packing fraction f = 0.2: " << phi[0] << ", f = 1.0: " << phi[1]);
  CHECK(std::fabs(phi[0] - phi[1]) < 0.03);
}

TEST_CASE(
    "restitution 0.05..1: pair restitution equals the non-attractive contact ODE; contacts end",
    "[extremes][simulate][restitution]") {
  const double v = 0.1;
  for (double e_rest : {0.05, 0.1, 0.3, 0.6, 0.9, 0.99, 1.0}) {
    const vc::Scene s = pair_scene(e_rest, 0.0, 0.05);
    const Impact im = head_on(s, v);
    REQUIRE(im.done);  // even at e = 0.05 the pair separates (the Fn >= 0 clamp)
    const ContactLaw L = ContactLaw::from_material(2e7, 0.22, e_rest, 0.0);
    double t_ref = 0;
    const double ref = reference_restitution(L, 0.5 * kR, 0.5 * sphere_mass(kR), v, &t_ref);
    VERBOSE("e=%g DEM=%.5f ODE=%.5f duration/ODE=%.4f\n", e_rest, im.vratio, ref,
            im.duration / t_ref);
    INFO("e = " << e_rest << ": DEM " << im.vratio << ", ODE " << ref << ", duration "
                << im.duration << " ODE " << t_ref);
    CHECK(std::fabs(im.vratio - ref) < 0.004);
    CHECK(std::fabs(im.duration / t_ref - 1) < 0.01);
    CHECK(im.vratio > 0);  // never sticks, never reverses
    CHECK(im.vratio <= 1.0 + 1e-3);
  }
  // e outside (0, 1] is refused by the scene
  CHECK_THROWS_WITH(head_on(pair_scene(0.0, 0.0, 0.2), v), Catch::Contains("restitution"));
  CHECK_THROWS_WITH(head_on(pair_scene(1.0001, 0.0, 0.2), v), Catch::Contains("restitution"));
}

namespace {
struct Oblique {
  double Jt_over_Jn, spin_ratio;  // tangential/normal impulse; R w / vt_after
  double vx, vz, wy;
};
// A sphere hits the floor of a box (kind box, wall friction mu) at angle.
Oblique oblique(double mu, double vt0, double vn0, double e_rest = 0.8) {
  vc::Scene s = pair_scene(e_rest, mu, 0.05);
  s.geometry.kind = "box";
  s.geometry.box = {40.0, 40.0, 40.0};
  InitState in;
  add(in, 20 * kD, 20 * kD, kR + 1e-7, vt0, 0, -vn0, kR);
  auto e = make_engine(s, in);
  e->setup();
  const Particles& p = e->particles();
  bool touched = false;
  for (long k = 0; k < 2000000; ++k) {
    e->step(1);
    check_stability(*e, s, nullptr);
    if (p.z[0] < kR) touched = true;
    if (touched && p.z[0] > kR) break;
  }
  const double m = sphere_mass(kR);
  Oblique o;
  o.vx = p.vx[0];
  o.vz = p.vz[0];
  o.wy = p.wy[0];
  o.Jt_over_Jn = m * (vt0 - p.vx[0]) / (m * (p.vz[0] + vn0));
  o.spin_ratio = kR * p.wy[0] / p.vx[0];
  return o;
}
}  // namespace

TEST_CASE("friction 0..1: gross sliding gives Jt/Jn = mu, large mu sticks",
          "[extremes][simulate][friction]") {
  // mu = 0: no tangential impulse and no spin at all (the frictionless variant)
  const Oblique o0 = oblique(0.0, 1.0, 0.1);
  CHECK(o0.vx == 1.0);
  CHECK(o0.wy == 0.0);
  // gross sliding needs vt0 > (7/2) mu (1 + e) vn0: vt0/vn0 = 10 slides for every mu <= 1
  for (double mu : {0.05, 0.2, 0.5, 1.0}) {
    const Oblique o = oblique(mu, 1.0, 0.1);
    VERBOSE("mu=%g sliding Jt/Jn=%.5f\n", mu, o.Jt_over_Jn);
    INFO("mu = " << mu << ": Jt/Jn = " << o.Jt_over_Jn);
    CHECK(std::fabs(o.Jt_over_Jn / mu - 1) < 0.01);
  }
  // sticking: vt0/vn0 = 0.05, far below the sliding threshold; with mu = 1 the tangential
  // impulse stays below mu Jn and the sphere leaves spinning forward (towards rolling, R w/vx
  // of order 1; a rigid sphere that rolls has exactly 1)
  for (double mu : {0.5, 1.0}) {
    const Oblique o = oblique(mu, 0.01, 0.2);
    VERBOSE("mu=%g sticking Jt/Jn=%.4f Rw/vx=%.3f\n", mu, o.Jt_over_Jn, o.spin_ratio);
    INFO("mu = " << mu << ": Jt/Jn = " << o.Jt_over_Jn << ", R w / vx = " << o.spin_ratio);
    CHECK(o.Jt_over_Jn < 0.5 * mu);
    CHECK(o.wy > 0);
    CHECK(std::isfinite(o.spin_ratio));
  }
}

TEST_CASE(
    "polydispersity 0..0.5: dt from the smallest particle; equal radii take either path alike",
    "[extremes][simulate][poly]") {
  const vc::Scene s0 = pair_scene(0.8, 0.2, 0.2, 2e7, 0.0);
  const double dt0 = time_step(s0, kR);
  for (double poly : {0.0, 0.1, 0.2, 0.35, 0.5}) {
    const vc::Scene s = pair_scene(0.8, 0.2, 0.2, 2e7, poly);
    // the nominal smallest radius d (1 - poly)/2 sets dt: dt ~ R_min
    CHECK(time_step(s, kR) == Approx(dt0 * (1 - poly)).epsilon(1e-12));
    // a particle smaller than the nominal range lowers it further
    CHECK(time_step(s, 0.1 * kR) == Approx(dt0 * 0.1).epsilon(1e-12));
  }
  CHECK_THROWS_WITH(vc::validate(pair_scene(0.8, 0.2, 0.2, 2e7, 1.0)),
                    Catch::Contains("polydispersity"));
  // A 3x3x3 gas in a box, monodisperse, against the same gas with one radius 1 ulp larger:
  // trajectories agree to rounding (no special case for equal radii hides a discontinuity).
  auto gas = [&](bool perturb) {
    vc::Scene s = pair_scene(0.8, 0.3, 0.2);
    s.geometry.kind = "box";
    s.geometry.box = {6.0, 6.0, 6.0};
    InitState in;
    Rng rng(3);
    for (int k = 0; k < 27; ++k)
      add(in, (1 + 2 * (k % 3)) * kD, (1 + 2 * ((k / 3) % 3)) * kD, (1 + 2 * (k / 9)) * kD,
          0.4 * (rng.uniform() - 0.5), 0.4 * (rng.uniform() - 0.5), 0.4 * (rng.uniform() - 0.5),
          kR);
    if (perturb) in.radius[13] = std::nextafter(kR, 1.0);
    auto e = make_engine(s, in);
    e->setup();
    const std::string variant = e->variant();
    e->step(3000);
    check_stability(*e, s, nullptr);
    return std::make_pair(variant, e->particles().x);  // rows may be sorted: compare sets below
  };
  auto [va, xa] = gas(false);
  auto [vb, xb] = gas(true);
  CHECK(va == vb);
  std::sort(xa.begin(), xa.end());
  std::sort(xb.begin(), xb.end());
  double worst = 0;
  for (size_t i = 0; i < xa.size(); ++i) worst = std::max(worst, std::fabs(xa[i] - xb[i]));
  VERBOSE("mono vs poly path max |dx| = %.3g m\n", worst);
  INFO("max position difference mono vs general path after 3000 steps: " << worst << " m");
  CHECK(worst < 1e-12);
}

TEST_CASE("Young's modulus 1e5..1e10: dt ~ Y^-1/2, collisions resolved, soft limit by overlap",
          "[extremes][simulate][young]") {
  const double dt_ref = time_step(pair_scene(1, 0, 0.2, 2e7), kR);
  for (double Y : {1e5, 1e6, 2e7, 1e8, 1e9, 1e10}) {
    const vc::Scene s = pair_scene(0.8, 0.0, 0.2, Y);
    CHECK(time_step(s, kR) == Approx(dt_ref * std::sqrt(2e7 / Y)).epsilon(1e-12));
    const double v = 0.1;
    const Impact im = head_on(s, v);
    REQUIRE(im.done);
    const ContactLaw L = ContactLaw::from_material(Y, 0.22, 0.8, 0.0);
    const double ref = reference_restitution(L, 0.5 * kR, 0.5 * sphere_mass(kR), v);
    VERBOSE("Y=%g steps/contact=%ld peak=%.4g R e_DEM=%.4f e_ODE=%.4f\n", Y, im.steps, im.peak,
            im.vratio, ref);
    INFO("Y = " << Y << ": " << im.steps << " steps per contact, peak " << im.peak << " R, e "
                << im.vratio << " ODE " << ref);
    // t_c/dt ~ Y^(1/10): from ~13 steps (Y = 1e5) to ~40 (1e10), all resolved
    CHECK(im.steps >= 10);
    CHECK(std::fabs(im.vratio - ref) < 0.01);
  }
  // Soft particles hit hard: at Y = 1e5 a 0.5 m/s impact overlaps by > 10 % of a radius and
  // the run stops with the overlap message (peak overlap ~ (v^2/Y)^(2/5)).
  CHECK_THROWS_WITH(head_on(pair_scene(1.0, 0.0, 0.2, 1e5), 0.5),
                    Catch::Contains("overlap") && Catch::Contains("limit"));
}

TEST_CASE(
    "the paper's fastest vane speed (V = 0.4) with a stiffer material: the tip-speed wall impact "
    "stays under the overlap guard",
    "[extremes][simulate][speed]") {
  // V = 0.4 in the paper cell: Omega = V sqrt(g Hm)/d = 198 rad/s, tip speed Omega Ri = 5.45 m/s.
  // A sphere meeting the blade head-on at that speed (a plane wall; R* = R, m* = m): Y = 2e8
  // peaks at 8.5 % of R and runs. (With the default Y = 2e7 the overlap passes 10 % and the
  // guard stops the run: tests/simulate/test_extremes.cpp drives that through bin/simulate.)
  vc::Scene sc;
  sc.geometry.Hm = 25;
  const double vtip = vc::omega_from_speed(sc, 0.4) * 27.5 * kD;
  CHECK(vtip == Approx(5.45).epsilon(0.01));
  auto wall_hit = [&](double Y) {
    vc::Scene s = pair_scene(0.8, 0.2, 0.2, Y);
    s.geometry.kind = "box";
    s.geometry.box = {40.0, 40.0, 40.0};
    InitState in;
    add(in, 20 * kD, 20 * kD, kR + 1e-6, 0, 0, -vtip, kR);
    auto e = make_engine(s, in);
    e->setup();
    double peak = 0;
    for (int k = 0; k < 2000; ++k) {
      e->step(1);
      check_stability(*e, s, nullptr);
      peak = std::max(peak, e->stats().max_overlap);
    }
    return peak;
  };
  const double peak = wall_hit(2e8);
  VERBOSE("V=0.4 tip impact Y=2e8 peak overlap %.4f R\n", peak);
  CHECK(peak < 0.10);
  CHECK(peak > 0.05);
}

TEST_CASE("one particle, no particle, gravity 0 (black box)", "[extremes][simulate][blackbox]") {
  using vc::extremes::run_tool;
  const auto scene = vc::extremes::write_file(
      "none1.toml", "[geometry]\nkind = \"none\"\n[run]\ngravity = 0.0\nthreads = 1\n");
  const auto one = vc::extremes::write_file("one.tsv", "0 0 0  0.01 0.02 -0.03  1 2 3  0.0005\n");
  const auto out = tmp("one.h5");
  auto r = run_tool("simulate", "run --scene " + scene + " --init " + one +
                                    " --steps 1000 --sample-every 500 --out " + out + " --quiet");
  INFO(r.err);
  REQUIRE(r.code == 0);
  {
    auto h = vc::h5::File::open(out);
    auto x = h.read<double>(vc::layout::samples::position);
    auto v = h.read<double>(vc::layout::samples::velocity);
    auto w = h.read<double>(vc::layout::samples::angular_velocity);
    auto t = h.read<double>(vc::layout::samples::time);
    REQUIRE(x.size() == 6);
    // no force at all: uniform straight motion, spin kept, to rounding
    CHECK(v[3] == 0.01);
    CHECK(w[5] == 3.0);
    CHECK(x[3] == Approx(0.01 * t[1]).epsilon(1e-12));
    CHECK(x[5] == Approx(-0.03 * t[1]).epsilon(1e-12));
    CHECK(h.read<uint64_t>(vc::layout::samples::contact_offset) == std::vector<uint64_t>{0, 0, 0});
  }
  std::remove(out.c_str());
  // one particle in a box under gravity: falls, bounces, stays finite and inside
  const auto box = vc::extremes::write_file(
      "box1.toml", "[geometry]\nkind = \"box\"\nbox = [4.0, 4.0, 4.0]\n[run]\nthreads = 1\n");
  const auto mid = vc::extremes::write_file("mid.tsv", "0.002 0.002 0.002 0 0 0 0 0 0 0.0005\n");
  r = run_tool("simulate", "run --scene " + box + " --init " + mid +
                               " --steps 20000 --sample-every 5000 --out " + out + " --quiet");
  INFO(r.err);
  REQUIRE(r.code == 0);
  {
    auto h = vc::h5::File::open(out);
    auto x = h.read<double>(vc::layout::samples::position);
    CHECK(vc::extremes::all_finite(x));
    for (size_t k = 2; k < x.size(); k += 3) CHECK(x[k] > 0.4e-3);
  }
  std::remove(out.c_str());
  // no particle: a clean error, no file (the empty table is tested in tests/simulate; a table
  // with only comments and blank lines here)
  const auto none = vc::extremes::write_file("blank.tsv", "\n\n# x y z\n   \n");
  r = run_tool("simulate", "run --scene " + scene + " --init " + none +
                               " --steps 10 --sample-every 5 --out " + out);
  CHECK(r.code != 0);
  CHECK(vc::extremes::count_lines(r.err) == 1);
  CHECK(r.err.find("no particles") != std::string::npos);
  CHECK_FALSE(vc::extremes::exists(out));
  CHECK_FALSE(vc::extremes::exists(out + ".tmp"));
}

TEST_CASE(
    "heavy initial overlap: refused at t = 0; a mild one is pushed apart with the stored energy",
    "[extremes][simulate][overlap]") {
  using vc::extremes::run_tool;
  const auto scene =
      vc::extremes::write_file("none3.toml",
                               "[geometry]\nkind = \"none\"\n[run]\ngravity = 0.0\nthreads = "
                               "1\n[material]\nrestitution = 1.0\nfriction = 0.0\n");
  const auto out = tmp("ov.h5");
  for (double ov : {0.5, 0.15, 0.11}) {  // overlap / R
    const double x = kR - 0.5 * ov * kR;
    const auto tab =
        vc::extremes::write_file("ov.tsv", "-" + std::to_string(x) + " 0 0 0 0 0 0 0 0 0.0005\n" +
                                               std::to_string(x) + " 0 0 0 0 0 0 0 0 0.0005\n");
    auto r = run_tool("simulate", "run --scene " + scene + " --init " + tab +
                                      " --steps 100 --sample-every 50 --out " + out);
    INFO("overlap " << ov << " R: " << r.err);
    CHECK(r.code != 0);
    CHECK(vc::extremes::count_lines(r.err) == 1);
    CHECK(r.err.find("at t = 0 s") != std::string::npos);
    CHECK(r.err.find("overlap") != std::string::npos);
    CHECK_FALSE(vc::extremes::exists(out));
    CHECK_FALSE(vc::extremes::exists(out + ".tmp"));
  }
  // 5 % of R: below the guard. The elastic energy (8/15) E* sqrt(R*) delta^(5/2) becomes
  // kinetic energy (e = 1): the pair separates at the speed energy conservation predicts.
  const double ov = 0.05 * kR, x = kR - 0.5 * ov;
  InitState in;
  add(in, -x, 0, 0, 0, 0, 0, kR);
  add(in, x, 0, 0, 0, 0, 0, kR);
  const vc::Scene s = pair_scene(1.0, 0.0, 0.05);
  auto e = make_engine(s, in);
  e->setup();
  check_stability(*e, s, nullptr);
  const Particles& p = e->particles();
  for (int k = 0; k < 100000 && std::fabs(p.x[1] - p.x[0]) < 2 * kR; ++k) e->step(1);
  const double Es = ContactLaw::from_material(2e7, 0.22, 1.0, 0).E_star;
  const double U = 8.0 / 15.0 * Es * std::sqrt(0.5 * kR) * std::pow(ov, 2.5);
  const double vrel = std::sqrt(2 * U / (0.5 * sphere_mass(kR)));
  VERBOSE("5%% overlap: separation speed %.4g m/s, energy balance %.4g m/s\n",
          std::fabs(p.vx[1] - p.vx[0]), vrel);
  CHECK(std::fabs(p.vx[1] - p.vx[0]) == Approx(vrel).epsilon(0.01));
}
