// Contact mechanics of the engine against theory (docs/DESIGN.md §5): Hertz contact time and
// peak overlap, restitution of the damped law, walls (plane, cylinder), oblique impacts
// with friction.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <functional>

#include "helpers.hpp"

using namespace vc::sim;
using namespace vc::sim::test;

namespace {

constexpr double R = 0.5e-3;  // sphere radius / m (d = 1 mm)

struct Impact {
  double duration = 0;  // contact time / s
  double peak = 0;      // peak overlap / m
  double v_after = 0;   // normal separation speed after contact / m s-1
  bool done = false;
};

// Steps the engine until the contact (overlap() > 0) has begun and ended; crossing times are
// interpolated linearly between steps. vsep(): normal separation speed (> 0 separating).
Impact run_impact(Engine& e, const std::function<double()>& overlap,
                  const std::function<double()>& vsep, long max_steps = 2000000) {
  Impact im;
  double prev = overlap(), t_on = -1;
  for (long s = 0; s < max_steps; ++s) {
    e.step(1);
    const double d = overlap();
    if (t_on < 0 && d > 0 && prev <= 0) t_on = e.time() - e.dt() * d / (d - prev);
    if (t_on >= 0) im.peak = std::max(im.peak, d);
    if (t_on >= 0 && d <= 0 && prev > 0) {
      const double t_off = e.time() - e.dt() * d / (d - prev);
      im.duration = t_off - t_on;
      im.v_after = vsep();
      im.done = true;
      return im;
    }
    prev = d;
  }
  return im;
}

Engine two_spheres(double e_rest, double v, double dt_fraction) {
  return head_on_pair(params(e_rest, 0.0, dt_fraction, R), R, 1e-6, v);
}

}  // namespace

TEST_CASE("head-on pair: contact time and peak overlap match Hertz theory (e -> 1)",
          "[physics][contact]") {
  for (double v : {0.05, 0.5}) {
    Engine e = two_spheres(1.0, v, 0.01);
    const auto& p = e.particles();
    const Impact im = run_impact(
        e, [&] { return 2 * R - std::fabs(p.x[1] - p.x[0]); },
        [&] { return std::fabs(p.vx[1] - p.vx[0]) * (p.x[1] > p.x[0] ? 1 : -1); });
    REQUIRE(im.done);
    const double ms = 0.5 * sphere_mass(R), Rs = 0.5 * R;
    const double Es = e.params().law.E_star;
    const double tc = hertz_time(ms, Rs, Es, v), dmax = hertz_peak_overlap(ms, Rs, Es, v);
    INFO("v = " << v << ": t_c DEM " << im.duration << " theory " << tc << ", peak " << im.peak
                << " theory " << dmax);
    CHECK(std::fabs(im.duration / tc - 1) < 0.01);
    CHECK(std::fabs(im.peak / dmax - 1) < 0.01);
    CHECK(std::fabs(im.v_after / v - 1) < 1e-3);  // elastic: no energy lost
  }
}

// Why the measured restitution is not e: beta = ln e / sqrt(ln^2 e + pi^2) is the exact
// restitution of a LINEAR spring-dashpot. Here both the spring (delta^1.5) and the damping
// coefficient (sqrt(Sn m*) ~ delta^(1/4)) grow with the overlap, so the dissipated fraction
// differs from the linear case; moreover Fn >= 0 is clamped at the end of the contact (the
// dashpot would pull the spheres together while the spring is nearly relaxed), which lets
// the spheres separate earlier and with a slightly different speed. The right reference is
// therefore the same nonlinear, non-attractive law integrated accurately (RK4 above), not e.
TEST_CASE("head-on pair: restitution equals that of the damped non-attractive contact ODE",
          "[physics][contact]") {
  for (double e_rest : {0.5, 0.8, 0.95}) {
    const double v = 0.5;
    Engine e = two_spheres(e_rest, v, 0.01);
    const auto& p = e.particles();
    const Impact im = run_impact(
        e, [&] { return 2 * R - std::fabs(p.x[1] - p.x[0]); },
        [&] { return (p.vx[1] - p.vx[0]) * (p.x[1] > p.x[0] ? 1 : -1); });
    REQUIRE(im.done);
    const double ref = reference_restitution(e.params().law, 0.5 * R, 0.5 * sphere_mass(R), v);
    const double meas = im.v_after / v;
    INFO("e = " << e_rest << ": DEM " << meas << ", ODE " << ref);
    CHECK(std::fabs(meas - ref) < 0.005);
    CHECK(std::fabs(ref - e_rest) > 2e-4);  // the law's restitution is not exactly e
  }
}

TEST_CASE("sphere on a plane and inside a cylinder: Hertz time, peak overlap, restitution",
          "[physics][contact][walls]") {
  const double v = 0.3;
  const double m = sphere_mass(R);
  for (int shape = 0; shape < 2; ++shape) {
    for (double e_rest : {1.0, 0.8}) {
      Engine e(params(e_rest, 0.0, 0.01, R));
      auto& p = e.particles();
      const double Rc = 10e-3;
      if (shape == 0) {
        e.add_wall(Wall::plane("floor", 0, 0, 0, 0, 0, 1));
        p.add(0, 0, R + 1e-6, R, kRho);
        p.vz[0] = -v;
      } else {
        e.add_wall(Wall::cylinder("outer", Rc, true));
        p.add(Rc - R - 1e-6, 0, 0, R, kRho);
        p.vx[0] = v;
      }
      e.setup();
      auto overlap = [&] {
        return shape == 0 ? R - p.z[0] : R - (Rc - std::hypot(p.x[0], p.y[0]));
      };
      auto vsep = [&] { return shape == 0 ? p.vz[0] : -p.vx[0]; };
      const Impact im = run_impact(e, overlap, vsep);
      REQUIRE(im.done);
      const double Es = e.params().law.E_star;
      // infinite wall radius and mass: R* = R, m* = m
      double t_ref = 0;
      const double e_ref = reference_restitution(e.params().law, R, m, v, &t_ref);
      INFO((shape == 0 ? "plane" : "cylinder")
           << " e = " << e_rest << ": t_c " << im.duration << " (ODE " << t_ref << ", Hertz "
           << hertz_time(m, R, Es, v) << "), restitution " << im.v_after / v << " (ODE " << e_ref
           << ")");
      CHECK(std::fabs(im.v_after / v - e_ref) < 0.005);
      CHECK(std::fabs(im.duration / t_ref - 1) < 0.01);
      if (e_rest == 1.0) {
        CHECK(std::fabs(im.duration / hertz_time(m, R, Es, v) - 1) < 0.01);
        CHECK(std::fabs(im.peak / hertz_peak_overlap(m, R, Es, v) - 1) < 0.01);
      }
    }
  }
}

namespace {
struct Oblique {
  double vx, vz, wy;
};
Oblique oblique_dem(double vt0, double vn0, double mu, double e_rest) {
  Engine e = sphere_over_floor(params(e_rest, 0.0, 0.01, R), R, vt0, vn0, mu);
  auto& p = e.particles();
  const Impact im = run_impact(
      e, [&] { return R - p.z[0]; }, [&] { return p.vz[0]; });
  REQUIRE(im.done);
  return {p.vx[0], p.vz[0], p.wy[0]};
}

// Reference for the oblique impact on a plane: overlap d, its rate u, tangential velocity vx,
// spin wy and the spring xi of the same law, RK4 at 100,000 steps per contact; the Coulomb
// cap (spring beyond mu Fn rescaled onto it, spring + dashpot clamped to +-mu Fn) is applied
// after every step as the law states.
Oblique oblique_reference(double vt0, double vn0, double mu, double e_rest) {
  const ContactLaw L = ContactLaw::from_material(kYoung, kNu, e_rest, mu);
  const double m = sphere_mass(R), I = 0.4 * m * R * R, sm = std::sqrt(m);
  using S = ObliqueState;
  auto forces = [&](const S& s, double& fn, double& ft, double& uc) {
    const double d = std::max(s.d, 0.0), sr = std::sqrt(R * d);
    const double a = R - d;
    uc = s.vx - a * s.wy;  // contact-point slip velocity along x
    const double sq = L.sqrt_2E * std::sqrt(sr) * sm;
    fn = std::max(0.0, L.kn43 * sr * d + L.c_damp * sq * s.u);
    const double kt = L.kt8 * sr, gt = L.c_damp * L.t_ratio * sq;
    if (std::fabs(kt * s.xi) > mu * fn)
      ft = -std::copysign(mu * fn, s.xi);
    else
      ft = std::clamp(-kt * s.xi - gt * uc, -mu * fn, mu * fn);
  };
  auto deriv = [&](const S& s) {
    double fn, ft, uc;
    forces(s, fn, ft, uc);
    return S{s.u, -fn / m, ft / m, -(R - std::max(s.d, 0.0)) * ft / I, uc};
  };
  const double h = hertz_time(m, R, L.E_star, vn0) / 100000;
  S s{0, vn0, vt0, 0, 0};
  for (long k = 0; k < 10000000; ++k) {
    S n = rk4_step(deriv, s, h);
    // Coulomb cap of the law: a spring beyond mu Fn / kt is rescaled onto it
    {
      const double d = std::max(n.d, 0.0), sr = std::sqrt(R * d),
                   sq = L.sqrt_2E * std::sqrt(sr) * sm;
      const double fn = std::max(0.0, L.kn43 * sr * d + L.c_damp * sq * n.u);
      const double kt = L.kt8 * sr;
      if (kt > 0 && std::fabs(kt * n.xi) > mu * fn) n.xi = std::copysign(mu * fn / kt, n.xi);
    }
    if (n.d <= 0 && k > 0) return {n.vx, -n.u, n.wy};
    s = n;
  }
  FAIL("oblique reference did not separate");
  return {};
}
}  // namespace

TEST_CASE("oblique impact with friction: sliding impulse ratio is mu, sticking spin is right",
          "[physics][contact][friction]") {
  const double m = sphere_mass(R), mu = 0.2;
  SECTION("sliding: tangential impulse = mu x normal impulse") {
    const double vt0 = 1.0, vn0 = 0.2;
    const Oblique o = oblique_dem(vt0, vn0, mu, 0.8);
    const double Jt = m * (vt0 - o.vx), Jn = m * (o.vz + vn0);
    INFO("Jt/Jn = " << Jt / Jn);
    CHECK(std::fabs(Jt / Jn / mu - 1) < 0.005);
    // angular impulse = integral of (R - delta) Ft: slightly below R Jt (delta/R ~ 1.5%)
    CHECK(o.wy > 0);
    const double ratio = o.wy * 0.4 * m * R * R / (R * Jt);
    CHECK(ratio < 1.0);
    CHECK(ratio > 0.97);
  }
  SECTION("sticking: rebound spin has the sign of rolling and the size of the reference law") {
    const double vt0 = 0.01, vn0 = 0.2;
    const Oblique o = oblique_dem(vt0, vn0, mu, 0.8);
    const Oblique ref = oblique_reference(vt0, vn0, mu, 0.8);
    INFO("spin DEM " << o.wy << " reference " << ref.wy << " rolling " << 5.0 / 7.0 * vt0 / R);
    CHECK(o.wy > 0);  // rolls forward, as on a floor
    CHECK(std::fabs(o.wy / ref.wy - 1) < 0.02);
    CHECK(std::fabs(o.vx / ref.vx - 1) < 0.02);
    // sticking: far below the gross-sliding spin, and the tangential impulse < mu Jn
    const double Jt = m * (vt0 - o.vx), Jn = m * (o.vz + vn0);
    CHECK(Jt < 0.99 * mu * Jn);
  }
}
