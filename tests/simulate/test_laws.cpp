// Every contact law through one table of analytic checks (as LAMMPS' force-style tests run
// every pair style through one driver): head-on contact time and restitution against an
// independent RK4 integration of the law's own normal ODE (and, for hooke, the closed form),
// the energy error order of the integrator, an oblique impact (sliding: Jt / Jn = mu; no
// tangential part: no tangential impulse), the sticking spin against an independent RK4 of
// the normal law plus the Mindlin spring, and, for the rolling part, a sphere rolling on a
// plane decelerating at (5/7) mu_r g and coming to rest. Bad law input is refused.
#include <sys/wait.h>
#include <unistd.h>
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <string>

#include "helpers.hpp"
#include "simulate/engine/engine.hpp"

using namespace vc::sim;
using namespace vc::sim::test;

namespace {

constexpr double R = 0.5e-3;  // sphere radius / m (d = 1 mm)

struct LawCase {
  const char* name;
  const char *normal, *tangential, *rolling;
  double mu_r;
};
const LawCase kLaws[] = {
    {"hertz+mindlin", "hertz", "mindlin", "none", 0.0},
    {"hooke+mindlin", "hooke", "mindlin", "none", 0.0},
    {"hooke+frictionless", "hooke", "none", "none", 0.0},
    {"hertz+frictionless", "hertz", "none", "none", 0.0},
    {"hertz+mindlin+epsd", "hertz", "mindlin", "epsd", 0.05},
    {"hooke+mindlin+epsd", "hooke", "mindlin", "epsd", 0.05},
};

// The law's parameters of the test material (glass) with these parts.
LawParams params(const char* normal, const char* tangential, const char* rolling, double e_rest,
                 double mu, double mu_r, double hooke_kn = 0.0, double hooke_v = 0.1) {
  LawParams p;
  p.normal = normal;
  p.tangential = tangential;
  p.rolling = rolling;
  p.young = kYoung;
  p.poisson = kNu;
  p.restitution = e_rest;
  p.friction = mu;
  p.rolling_friction = mu_r;
  p.hooke_kn = hooke_kn;
  p.hooke_velocity = hooke_v;
  p.r_ref = R;
  p.m_ref = sphere_mass(R);
  return p;
}

ContactLaw law_of(const LawCase& c, double e_rest, double mu) {
  return ContactLaw::from_parts(params(c.normal, c.tangential, c.rolling, e_rest, mu, c.mu_r));
}

// The normal force of each normal part, written out again from the formulas (not the
// engine's code): overlap d, its rate u (> 0 approaching), m*, R*.
double normal_force(const ContactLaw& L, double d, double u, double ms, double Rs) {
  if (d <= 0) return 0;
  double fn;
  if (L.uses<HookeNormal>()) {
    const double gamma = 2 * std::fabs(L.beta) * std::sqrt(L.kn * ms);
    fn = L.kn * d + gamma * u;
  } else {
    const double E = L.E_star, a = std::sqrt(Rs * d), Sn = 2 * E * a;
    fn = 4.0 / 3.0 * E * a * d +
         2 * std::sqrt(5.0 / 6.0) * std::fabs(L.beta) * std::sqrt(Sn * ms) * u;
  }
  return std::max(0.0, fn);
}

// RK4 of m* d'' = -Fn(d, d') from first touch at speed v0: restitution and contact time.
double ode_restitution(const ContactLaw& L, double Rs, double ms, double v0, double* duration) {
  auto acc = [&](double dd, double uu) { return -normal_force(L, dd, uu, ms, Rs) / ms; };
  return rk4_impact(acc, L.collision_time(ms, Rs, v0) / 200000, v0, duration);
}

EngineParams params_of(const ContactLaw& L, double dt, double gravity = 0) {
  EngineParams p;
  p.law = L;
  p.dt = dt;
  p.skin = 1e-4;
  p.gravity = gravity;
  p.threads = 1;
  return p;
}

struct Impact {
  double duration = 0, v_after = 0;
  bool done = false;
};

// Head-on pair at closing speed v: crossing times interpolated between steps.
Impact head_on(const ContactLaw& L, double v, double dt) {
  Engine e = head_on_pair(params_of(L, dt), R, 1e-7, v);
  auto& p = e.particles();
  Impact im;
  auto overlap = [&] { return 2 * R - (p.x[1] - p.x[0]); };
  double prev = overlap(), t_on = -1;
  for (long s = 0; s < 5000000; ++s) {
    e.step(1);
    const double d = overlap();
    if (t_on < 0 && d > 0 && prev <= 0) t_on = e.time() - e.dt() * d / (d - prev);
    if (t_on >= 0 && d <= 0 && prev > 0) {
      im.duration = e.time() - e.dt() * d / (d - prev) - t_on;
      im.v_after = p.vx[1] - p.vx[0];
      im.done = true;
      break;
    }
    prev = d;
  }
  return im;
}

struct Oblique {
  double vx, vz, wy;
};
// Sphere hitting a frictional floor at (vt0, -vn0).
Oblique oblique(const ContactLaw& L, double vt0, double vn0, double mu, double dt) {
  Engine e = sphere_over_floor(params_of(L, dt), R, vt0, vn0, mu);
  auto& p = e.particles();
  bool touched = false;
  for (long s = 0; s < 5000000; ++s) {
    e.step(1);
    if (p.z[0] < R) touched = true;
    if (touched && p.z[0] > R + 1e-7) break;
  }
  return {p.vx[0], p.vz[0], p.wy[0]};
}

// Independent reference of the oblique impact: normal_force() plus the Mindlin spring with
// the Coulomb cap as the law states (no rolling part), RK4 at 100,000 steps per contact.
Oblique oblique_reference(const ContactLaw& L, double vt0, double vn0, double mu) {
  const double m = sphere_mass(R), I = 0.4 * m * R * R;
  using S = ObliqueState;
  auto ft_of = [&](const S& s, double fn, double uc) {
    const double d = std::max(s.d, 0.0), a = std::sqrt(R * d);
    const double kt = 8 * L.G_star * a,
                 gt = 2 * std::sqrt(5.0 / 6.0) * std::fabs(L.beta) * std::sqrt(kt * m);
    if (std::fabs(kt * s.xi) > mu * fn) return -std::copysign(mu * fn, s.xi);
    return std::clamp(-kt * s.xi - gt * uc, -mu * fn, mu * fn);
  };
  auto deriv = [&](const S& s) {
    const double fn = normal_force(L, s.d, s.u, m, R);
    const double uc = s.vx - (R - std::max(s.d, 0.0)) * s.wy;
    const double ft = ft_of(s, fn, uc);
    return S{s.u, -fn / m, ft / m, -(R - std::max(s.d, 0.0)) * ft / I, uc};
  };
  const double h = L.collision_time(m, R, vn0) / 100000;
  S s{0, vn0, vt0, 0, 0};
  for (long k = 0; k < 20000000; ++k) {
    S n = rk4_step(deriv, s, h);
    {
      const double fn = normal_force(L, n.d, n.u, m, R),
                   kt = 8 * L.G_star * std::sqrt(R * std::max(n.d, 0.0));
      if (kt > 0 && std::fabs(kt * n.xi) > mu * fn) n.xi = std::copysign(mu * fn / kt, n.xi);
    }
    if (n.d <= 0 && k > 0) return {n.vx, -n.u, n.wy};
    s = n;
  }
  return {std::nan(""), 0, 0};
}

}  // namespace

TEST_CASE("every contact law: head-on contact time and restitution against its own ODE",
          "[physics][laws]") {
  const double m = sphere_mass(R), ms = 0.5 * m, Rs = 0.5 * R, v = 0.1;
  for (const LawCase& lc : kLaws) {
    for (double e_rest : {1.0, 0.8, 0.5}) {
      const ContactLaw L = law_of(lc, e_rest, 0.0);
      const double tc = L.collision_time(ms, Rs, v), dt = tc / 400;
      const Impact im = head_on(L, v, dt);
      REQUIRE(im.done);
      double t_ref = 0;
      const double e_ref = ode_restitution(L, Rs, ms, v, &t_ref);
      INFO(lc.name << " e = " << e_rest << ": restitution " << im.v_after / v << " (ODE " << e_ref
                   << "), t_c " << im.duration << " (ODE " << t_ref << ")");
      CHECK(std::fabs(im.v_after / v - e_ref) < 0.003);
      CHECK(std::fabs(im.duration / t_ref - 1) < 0.005);
      if (L.uses<HookeNormal>()) {
        // the closed form of the linear spring-dashpot: undamped t_c = pi sqrt(m*/k) and
        // e = 1 exactly; damped, the Fn >= 0 clamp ends the contact a little early
        if (e_rest == 1.0) {
          CHECK(std::fabs(im.duration / (3.14159265358979 * std::sqrt(ms / L.kn)) - 1) < 0.005);
          CHECK(std::fabs(im.v_after / v - 1) < 1e-3);
        } else {
          CHECK(im.duration < hooke_time(L, ms));
          CHECK(im.v_after / v > e_rest - 1e-3);
          CHECK(im.v_after / v < e_rest + 0.08);
        }
        // LIGGGHTS' stiffness: the peak overlap at hooke_velocity equals Hertz's
        const double dmax_hooke = 0.1 * std::sqrt(ms / L.kn);
        CHECK(std::fabs(dmax_hooke / hertz_peak_overlap(ms, Rs, L.E_star, 0.1) - 1) < 1e-9);
      }
    }
  }
}

// Velocity Verlet is second order for a smooth force; the contact onset is not smooth: Hooke's
// force has a kink at delta = 0 (order 2 survives, measured 2.0), Hertz's delta^(3/2) has an
// unbounded second derivative there and the impact's energy error falls as dt^1.5 (measured
// 1.49 between tc/25 and tc/50). A wrong integrator (first order) would give ~1.
TEST_CASE("every contact law: energy error of an elastic impact falls with the integrator's order",
          "[physics][laws]") {
  const double ms = 0.5 * sphere_mass(R), Rs = 0.5 * R, v = 0.1;
  for (const LawCase& lc : kLaws) {
    const ContactLaw L = law_of(lc, 1.0, 0.0);
    const double tc = L.collision_time(ms, Rs, v);
    const double e1 = std::fabs(head_on(L, v, tc / 25).v_after / v - 1);
    const double e2 = std::fabs(head_on(L, v, tc / 50).v_after / v - 1);
    INFO(lc.name << ": |1 - e| at tc/25 " << e1 << ", at tc/50 " << e2);
    const double order = std::log2(e1 / e2);
    INFO("order " << order);
    if (L.uses<HookeNormal>()) {
      CHECK(order > 1.8);
      CHECK(order < 2.4);
    } else {
      CHECK(order > 1.35);
      CHECK(order < 1.7);
    }
  }
}

TEST_CASE("every contact law: oblique impact, sliding impulse ratio and sticking spin",
          "[physics][laws][friction]") {
  const double m = sphere_mass(R), mu = 0.2;
  for (const LawCase& lc : kLaws) {
    const ContactLaw L = law_of(lc, 0.8, mu);
    const double dt = L.collision_time(m, R, 0.2) / 400;
    INFO(lc.name);
    // sliding: vt0 = 1 m/s at vn0 = 0.2 m/s slides for the whole contact
    const Oblique o = oblique(L, 1.0, 0.2, mu, dt);
    const double Jt = m * (1.0 - o.vx), Jn = m * (o.vz + 0.2);
    if (L.uses<NoTangential>()) {
      CHECK(Jt == 0.0);
      CHECK(o.wy == 0.0);
      continue;
    }
    INFO("Jt/Jn = " << Jt / Jn);
    CHECK(std::fabs(Jt / Jn / mu - 1) < 0.005);
    if (!L.uses<NoRolling>()) continue;  // the reference has no rolling torque
    // sticking: a slow tangential speed; spin and tangential speed against the reference
    const Oblique s = oblique(L, 0.01, 0.2, mu, dt), ref = oblique_reference(L, 0.01, 0.2, mu);
    INFO("sticking spin " << s.wy << " (reference " << ref.wy << "), vx " << s.vx << " (" << ref.vx
                          << ")");
    CHECK(s.wy > 0);
    CHECK(std::fabs(s.wy / ref.wy - 1) < 0.02);
    CHECK(std::fabs(s.vx / ref.vx - 1) < 0.02);
  }
}

TEST_CASE(
    "rolling resistance epsd: a sphere rolling on a plane decelerates at (5/7) mu_r g and stops",
    "[physics][laws][rolling]") {
  const double g = 9.81, v0 = 0.05;
  for (const LawCase& lc : kLaws) {
    if (std::string(lc.tangential) != "mindlin") continue;
    const ContactLaw L = law_of(lc, 0.8, 0.5);
    const double m = sphere_mass(R);
    Engine e(params_of(
        L, 0.2 * L.time_scale(R, kRho, kYoung, kNu) * (L.uses<HookeNormal>() ? 0.25 : 1.0), g));
    Wall w = Wall::plane("floor", 0, 0, 0, 0, 0, 1);
    w.friction = 0.5;
    e.add_wall(w);
    auto& p = e.particles();
    // resting on the floor at its static overlap, rolling without slip
    const double d_static =
        L.uses<HookeNormal>() ? m * g / L.kn : std::pow(m * g / (L.kn43 * std::sqrt(R)), 2.0 / 3.0);
    p.add(0, 0, R - d_static, R, kRho);
    p.vx[0] = v0;
    p.wy[0] = v0 / R;
    e.setup();
    auto step_to = [&](double t) {
      while (e.time() < t) e.step(1);
    };
    step_to(0.01);
    const double t1 = e.time(), v1 = p.vx[0];
    const double a_ref = 5.0 / 7.0 * lc.mu_r * g, t_stop = v0 / std::max(a_ref, 1e-9);
    const double t2_target = lc.mu_r > 0 ? 0.6 * t_stop : 0.1;
    step_to(t2_target);
    const double t2 = e.time(), v2 = p.vx[0];
    const double a = (v1 - v2) / (t2 - t1);
    INFO(lc.name << ": deceleration " << a << " m/s2 (analytic " << a_ref << "), v " << v1 << " -> "
                 << v2);
    if (lc.mu_r > 0) {
      CHECK(std::fabs(a / a_ref - 1) < 0.03);
      // rolling, not sliding: the contact point stays (nearly) at rest
      CHECK(std::fabs(p.vx[0] - R * p.wy[0]) < 0.01 * v0);
      step_to(t_stop * 1.6);
      INFO("after the stop: v = " << p.vx[0] << " m/s, omega R = " << p.wy[0] * R << " m/s");
      CHECK(std::fabs(p.vx[0]) < 0.01 * v0);
      CHECK(std::fabs(p.wy[0] * R) < 0.01 * v0);
    } else {
      CHECK(std::fabs(a) <
            0.01 * 5.0 / 7.0 * 0.05 * g);  // without rolling resistance it keeps rolling
    }
  }
}

TEST_CASE("bad law input: unknown part, parameter out of range, impossible combination",
          "[unit][laws]") {
  auto make = [&](const char* n, const char* t, const char* r, double mu_r, double kn = 0,
                  double v = 0.1) {
    return ContactLaw::from_parts(params(n, t, r, 0.8, 0.2, mu_r, kn, v));
  };
  auto cohesive = [&](const char* c, double k_c) {
    LawParams p = params("hertz", "mindlin", "none", 0.8, 0.2, 0.0);
    p.cohesion = c;
    p.cohesion_energy_density = k_c;
    return ContactLaw::from_parts(p);
  };
  CHECK_THROWS_WITH(cohesive("jkr", 1e5), Catch::Contains("material.cohesion = 'jkr'"));
  CHECK_THROWS_WITH(cohesive("sjkr", 0),
                    Catch::Contains("needs material.cohesion_energy_density > 0"));
  CHECK_THROWS_WITH(cohesive("none", -1), Catch::Contains("cohesion_energy_density must be >= 0"));
  CHECK(cohesive("sjkr", 1e5).name() == "hertz+mindlin+sjkr");
  CHECK_THROWS_WITH(make("hertzian", "mindlin", "none", 0),
                    Catch::Contains("material.normal = 'hertzian'"));
  CHECK_THROWS_WITH(make("hertz", "coulomb", "none", 0),
                    Catch::Contains("material.tangential = 'coulomb'"));
  CHECK_THROWS_WITH(make("hertz", "mindlin", "cdt", 0),
                    Catch::Contains("material.rolling = 'cdt'"));
  CHECK_THROWS_WITH(make("hertz", "mindlin", "epsd", -0.1),
                    Catch::Contains("rolling_friction must be >= 0"));
  CHECK_THROWS_WITH(make("hertz", "mindlin", "epsd", 0.0),
                    Catch::Contains("needs material.rolling_friction > 0"));
  CHECK_THROWS_WITH(make("hertz", "none", "epsd", 0.1),
                    Catch::Contains("needs material.tangential = 'mindlin'"));
  CHECK_THROWS_WITH(make("hooke", "mindlin", "none", 0, -5.0),
                    Catch::Contains("hooke_kn must be > 0"));
  CHECK_THROWS_WITH(make("hooke", "mindlin", "none", 0, 0.0, 0.0),
                    Catch::Contains("hooke_velocity must be > 0"));
  CHECK(make("hooke", "mindlin", "none", 0, 1234.0).kn == 1234.0);

  // through the tool: one line, exit 1, no output
  const std::string dir = "/tmp/vanecell_laws_" + std::to_string(getpid());
  std::system(("mkdir -p " + dir).c_str());
  const std::string scene = dir + "/box.toml", table = dir + "/one.tsv", out = dir + "/out.h5",
                    err = dir + "/err.txt";
  std::ofstream(scene) << "[geometry]\nkind = \"box\"\nbox = [4.0, 4.0, 4.0]\n[run]\nthreads = 1\n";
  std::ofstream(table) << "2e-3 2e-3 1e-3 0 0 0 0 0 0 5e-4\n";
  for (const std::string bad :
       {"--material.normal hertzian", "--material.rolling epsd --material.rolling_friction -1",
        "--material.normal hooke --material.hooke_kn -3",
        "--material.tangential none --material.rolling epsd --material.rolling_friction 0.1",
        "--material.cohesion sjkr", "--material.cohesion glue",
        "--material.cohesion sjkr --material.cohesion_energy_density nan"}) {
    const std::string cmd = std::string(VANECELL_BIN_DIR) + "/simulate run --scene " + scene +
                            " --init " + table + " --steps 10 --out " + out + " " + bad + " 2>" +
                            err;
    const int st = std::system(cmd.c_str());
    INFO(bad);
    CHECK(WEXITSTATUS(st) == 1);
    std::ifstream e(err);
    std::string line, rest;
    std::getline(e, line);
    CHECK(line.rfind("simulate: error: ", 0) == 0);
    CHECK(!std::getline(e, rest));
    CHECK(!std::ifstream(out).good());
  }
  std::system(("rm -rf " + dir).c_str());
}

namespace {
// The overlap at which the elastic Hertz force (4/3) E* sqrt(R*) delta^(3/2) balances the SJKR
// attraction k_c pi lens2(delta) plus an external load F (bisection to machine precision:
// the function below changes sign once on (d_lo, d_hi), the stable equilibrium).
template <class Lens>
double sjkr_equilibrium(const ContactLaw& L, double Rs, double k_c, double F, Lens lens2,
                        double d_lo, double d_hi) {
  auto excess = [&](double d) {
    return L.kn43 * std::sqrt(Rs) * std::pow(d, 1.5) - k_c * 3.14159265358979323846 * lens2(d) - F;
  };
  REQUIRE(excess(d_lo) < 0);
  REQUIRE(excess(d_hi) > 0);
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (d_lo + d_hi);
    (excess(mid) < 0 ? d_lo : d_hi) = mid;
  }
  return 0.5 * (d_lo + d_hi);
}
}  // namespace

TEST_CASE(
    "cohesion sjkr: a sphere on a wall and two spheres held together rest at the analytic "
    "equilibrium overlap",
    "[physics][laws][cohesion]") {
  // k_c = 1e5 J/m3 holds a 1 mm glass sphere about 9x deeper than its weight does, so a law
  // that dropped the cohesion, or took the area of another circle, misses by far more than the
  // tolerance. At rest, velocity Verlet's fixed point is the exact force balance: the overlap
  // matches the root to round-off once the damped oscillation (restitution 0.5, a period of
  // ~55 steps) has died out, 1e-6 relative is far above that and far below the 2x of a wrong
  // area (the Hertz area pi R* delta instead of the intersection circle's ~2 pi R* delta).
  const double k_c = 1e5, g = 9.81;
  LawParams lp = params("hertz", "mindlin", "none", 0.5, 0.3, 0.0);
  lp.cohesion = "sjkr";
  lp.cohesion_energy_density = k_c;
  const ContactLaw L = ContactLaw::from_parts(lp);
  REQUIRE(L.uses<SjkrCohesion>());
  const double dt = 0.2 * L.time_scale(0.8 * R, kRho, kYoung, kNu);
  const double m = sphere_mass(R);

  SECTION("a sphere resting on a wall under gravity") {
    const double d_eq = sjkr_equilibrium(
        L, R, k_c, m * g, [](double d) { return d * (2 * R - d); }, 1e-9, 0.1 * R);
    const double d_weight = std::pow(m * g / (L.kn43 * std::sqrt(R)), 2.0 / 3.0);
    INFO("equilibrium overlap " << d_eq << " m, by the weight alone " << d_weight << " m");
    REQUIRE(d_weight < 0.2 * d_eq);
    Engine e(params_of(L, dt, g));
    e.add_wall(Wall::plane("floor", 0, 0, 0, 0, 0, 1));
    e.particles().add(0, 0, R - 0.5 * d_eq, R, kRho);
    e.setup();
    e.step(20000);
    const auto& p = e.particles();
    const double d = R - p.z[0];
    INFO("overlap " << d << " m against " << d_eq << " m; vz " << p.vz[0] << " m/s");
    CHECK(std::fabs(d / d_eq - 1) < 1e-6);
    // the wall carries the weight: cohesion and elasticity balance inside the contact
    CHECK(std::fabs(e.wall_loads()[0].f[2] / (-m * g) - 1) < 1e-6);
  }
  SECTION("two spheres of different radii without gravity") {
    const double ri = R, rj = 0.8 * R, Rs = ri * rj / (ri + rj);
    auto lens2 = [&](double d) {
      const double r = ri + rj - d;
      return d * (2 * (ri + rj) - d) * (2 * ri - d) * (2 * rj - d) / (4 * r * r);
    };
    const double d_eq = sjkr_equilibrium(L, Rs, k_c, 0.0, lens2, 1e-12, 0.1 * rj);
    INFO("equilibrium overlap " << d_eq << " m (" << d_eq / rj << " of the smaller radius)");
    Engine e(params_of(L, dt));
    e.particles().add(0, 0, 0, ri, kRho);
    e.particles().add(ri + rj - 0.5 * d_eq, 0, 0, rj, kRho);
    e.setup();
    e.step(20000);
    const auto& p = e.particles();
    const double d = ri + rj - std::fabs(p.x[1] - p.x[0]);
    INFO("overlap " << d << " m against " << d_eq << " m");
    CHECK(std::fabs(d / d_eq - 1) < 1e-6);
    // momentum: the attraction is a pair of equal and opposite forces
    CHECK(std::fabs(p.mass[0] * p.vx[0] + p.mass[1] * p.vx[1]) < 1e-15);
  }
}
