// Small builders shared by the simulate tests (and tests/extremes): an engine with the glass
// beads of the default scene (docs/DESIGN.md §3).
#pragma once
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "simulate/contact/contact.hpp"
#include "simulate/engine/engine.hpp"

namespace vc::sim::test {

/// The row of the particle with a given id (rows move at every rebuild's sort); throws if
/// there is none.
inline size_t row_of(const Engine& e, uint64_t id) {
  const auto& p = e.particles();
  for (size_t i = 0; i < p.n_real; ++i)
    if (p.id[i] == id) return i;
  throw std::runtime_error("no particle of id " + std::to_string(id));
}

constexpr double kRho = 2400, kYoung = 2e7, kNu = 0.22;

inline EngineParams params(double restitution, double mu, double dt_fraction, double r_min,
                           double gravity = 0, double skin = 1e-4, int threads = 1) {
  EngineParams p;
  p.law = ContactLaw::from_material(kYoung, kNu, restitution, mu);
  p.dt = dt_fraction * rayleigh_time(r_min, kRho, kYoung, kNu);
  p.skin = skin;
  p.gravity = gravity;
  p.threads = threads;
  return p;
}

inline double sphere_mass(double r) {
  return kRho * 4.0 / 3.0 * 3.14159265358979323846 * r * r * r;
}

/// Classical RK4 of an impact's overlap d'' = acc(d, d') from first touch at speed v0, step h,
/// until the overlap returns to zero: separation speed / impact speed (NaN if it never
/// separates) and, optionally, the contact duration (crossing interpolated linearly).
template <class Acc>
double rk4_impact(Acc acc, double h, double v0, double* duration = nullptr) {
  double d = 0, u = v0, t = 0;
  for (long k = 0; k < 100000000; ++k) {
    const double k1d = u, k1u = acc(d, u);
    const double k2d = u + 0.5 * h * k1u, k2u = acc(d + 0.5 * h * k1d, u + 0.5 * h * k1u);
    const double k3d = u + 0.5 * h * k2u, k3u = acc(d + 0.5 * h * k2d, u + 0.5 * h * k2u);
    const double k4d = u + h * k3u, k4u = acc(d + h * k3d, u + h * k3u);
    const double dn = d + h / 6 * (k1d + 2 * k2d + 2 * k3d + k4d);
    const double un = u + h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u);
    if (dn <= 0 && k > 0) {
      if (duration) *duration = t + h * d / (d - dn);
      return -un / v0;
    }
    d = dn;
    u = un;
    t += h;
  }
  return std::nan("");
}

/// Reference: the normal law as an ODE for the overlap, m* delta'' = -Fn(delta, delta'),
/// Fn = max(0, (4/3) E* sqrt(R*) delta^1.5 + 2 sqrt(5/6)|beta| sqrt(Sn m*) delta') (the
/// non-attractive clamp included), classical RK4 at 200,000 steps per Hertz time, independent
/// of the engine. Returns separation speed / impact speed (NaN if it never separates) and,
/// optionally, the contact duration.
inline double reference_restitution(const ContactLaw& L, double Rs, double ms, double v0,
                                    double* duration = nullptr) {
  auto acc = [&](double d, double u) {
    if (d <= 0) return 0.0;
    const double s = std::sqrt(Rs * d);
    const double fn = L.kn43 * s * d + L.c_damp * L.sqrt_2E * std::sqrt(s) * std::sqrt(ms) * u;
    return -std::max(0.0, fn) / ms;
  };
  return rk4_impact(acc, hertz_time(ms, Rs, L.E_star, v0) / 200000, v0, duration);
}

/// Two spheres of radius R on the x axis, a gap of 2 gap apart, closing head-on at speed v
/// (v/2 each), set up.
inline Engine head_on_pair(const EngineParams& prm, double R, double gap, double v) {
  Engine e(prm);
  auto& p = e.particles();
  p.add(-R - gap, 0, 0, R, kRho);
  p.add(R + gap, 0, 0, R, kRho);
  p.vx[0] = 0.5 * v;
  p.vx[1] = -0.5 * v;
  e.setup();
  return e;
}

/// State of the reference integrations of an oblique impact on a floor: overlap d, its rate u
/// (> 0 approaching), tangential velocity vx, spin wy and tangential spring xi.
struct ObliqueState {
  double d, u, vx, wy, xi;
};

/// One classical RK4 step of length h of s' = deriv(s).
template <class Deriv>
ObliqueState rk4_step(Deriv deriv, const ObliqueState& s, double h) {
  using S = ObliqueState;
  auto add = [](const S& a, const S& b, double c) {
    return S{a.d + c * b.d, a.u + c * b.u, a.vx + c * b.vx, a.wy + c * b.wy, a.xi + c * b.xi};
  };
  const S k1 = deriv(s), k2 = deriv(add(s, k1, 0.5 * h)), k3 = deriv(add(s, k2, 0.5 * h)),
          k4 = deriv(add(s, k3, h));
  return {s.d + h / 6 * (k1.d + 2 * k2.d + 2 * k3.d + k4.d),
          s.u + h / 6 * (k1.u + 2 * k2.u + 2 * k3.u + k4.u),
          s.vx + h / 6 * (k1.vx + 2 * k2.vx + 2 * k3.vx + k4.vx),
          s.wy + h / 6 * (k1.wy + 2 * k2.wy + 2 * k3.wy + k4.wy),
          s.xi + h / 6 * (k1.xi + 2 * k2.xi + 2 * k3.xi + k4.xi)};
}

/// A sphere of radius R just above a floor with sliding friction mu, moving at (vt0, -vn0),
/// set up (the oblique-impact tests of every law).
inline Engine sphere_over_floor(const EngineParams& prm, double R, double vt0, double vn0,
                                double mu) {
  Engine e(prm);
  Wall w = Wall::plane("floor", 0, 0, 0, 0, 0, 1);
  w.friction = mu;
  e.add_wall(w);
  auto& p = e.particles();
  p.add(0, 0, R + 1e-7, R, kRho);
  p.vx[0] = vt0;
  p.vz[0] = -vn0;
  e.setup();
  return e;
}

}  // namespace vc::sim::test
