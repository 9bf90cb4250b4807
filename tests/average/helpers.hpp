// Synthetic particle files for the tests of average: packings in an annular wedge with
// imposed velocity fields and contact sets whose coarse-grained fields are known.
#pragma once
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "average/average.hpp"
#include "average/synthetic.hpp"

namespace vt {

inline std::string tmp(const std::string& stem) {
  return "/tmp/vanecell_avg_" + std::to_string(getpid()) + "_" + stem;
}

constexpr double kPi = 3.14159265358979323846;

struct Cell {
  double d = 1e-3, Ri = 10e-3, Ro = 30e-3, H = 12e-3, alpha = 2 * kPi / 3;  // 120 deg wedge
};

inline vc::average::SamplesHeader header(const Cell& c) {
  vc::average::SamplesHeader h;
  h.d_mean = c.d;
  h.Ri = c.Ri;
  h.Ro = c.Ro;
  h.bed_height = c.H;
  h.wedge_angle = c.alpha;
  h.blades = 6;
  return h;
}

/// Simple cubic lattice of spacing a, rotated by rot about z and shifted by (ox, oy), with
/// uniform jitter +-jit per coordinate; keeps centres with r in [r0, r1], theta in
/// [0, alpha), z in [0, H] with the first layer at a/2.
inline std::vector<double> lattice(const Cell& c, double a, double r0, double r1, double rot,
                                   double ox, double oy, double jit, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-jit, jit);
  std::vector<double> pos;
  const int n = static_cast<int>(std::ceil(r1 / a)) + 2;
  const double cr = std::cos(rot), sr = std::sin(rot);
  for (int i = -n; i <= n; ++i)
    for (int j = -n; j <= n; ++j) {
      const double x0 = i * a + ox, y0 = j * a + oy;
      const double x = cr * x0 - sr * y0, y = sr * x0 + cr * y0;
      const double r = std::hypot(x, y);
      double th = std::atan2(y, x);
      if (th < 0) th += 2 * kPi;
      if (r < r0 || r > r1 || th >= c.alpha) continue;
      for (int k = 0; (k + 0.5) * a <= c.H; ++k) {
        pos.push_back(x + (jit > 0 ? u(rng) : 0));
        pos.push_back(y + (jit > 0 ? u(rng) : 0));
        pos.push_back((k + 0.5) * a + (jit > 0 ? u(rng) : 0));
      }
    }
  return pos;
}

/// Velocity field v(x, y, z) -> (vx, vy, vz) applied to all particles.
using VField = std::function<void(const double*, double*)>;

inline std::vector<double> velocities(const std::vector<double>& pos, const VField& f) {
  std::vector<double> v(pos.size());
  for (size_t p = 0; p < pos.size() / 3; ++p) f(&pos[3 * p], &v[3 * p]);
  return v;
}

/// Azimuthal field v_theta(r).
inline VField azimuthal(std::function<double(double)> vt) {
  return [vt](const double* x, double* v) {
    const double r = std::hypot(x[0], x[1]), w = vt(r);
    v[0] = -w * x[1] / r;
    v[1] = w * x[0] / r;
    v[2] = 0;
  };
}

/// A samples file of a vane-driven Couette flow (V = 0.01, omega = 3 rad/s): one jittered
/// lattice filling the cell (spheres of 0.45 d, 1.05 d apart, drawn from rng) in every snapshot,
/// moving with v_theta = B (1/r - r/Ro^2), B = 0.05 m/s x Ri, which vanishes at the outer wall.
struct CouetteFile {
  Cell c;
  std::vector<double> pos;
  vc::average::SamplesWriter w;
  CouetteFile(const std::string& path, std::mt19937& rng)
      : pos(lattice(c, 1.05 * c.d, c.Ri, c.Ro - 0.5 * c.d, 0.4, 0.3e-3, 0.2e-3, 0.1 * c.d, rng)),
        w(path, moving_header(c), std::vector<double>(pos.size() / 3, 0.45 * c.d)) {}
  /// The lattice at time t with the flow's velocities; contacts are the caller's.
  vc::average::SnapshotData snapshot(double t) const {
    vc::average::SnapshotData sd;
    sd.time = t;
    sd.position = pos;
    sd.velocity = velocities(
        pos, azimuthal([](double r) { return 0.05 * 10e-3 / r - 0.05 * r * 10e-3 / 9e-4; }));
    return sd;
  }

 private:
  static vc::average::SamplesHeader moving_header(const Cell& c) {
    vc::average::SamplesHeader h = header(c);
    h.speed = 0.01;
    h.omega = 3.0;
    return h;
  }
};

inline vc::average::Params params(const std::string& in, double bin = 2.0) {
  vc::average::Params p;
  p.in = in;
  p.out = in + ".fields.h5";
  p.bin = bin;
  p.zmin = 0;
  p.strain_min = 0;
  p.min_samples = 1;
  p.quiet = true;
  return p;
}

/// Volume of bin (ir, iz) of the wedge: alpha/2 (r1^2 - r0^2) (z1 - z0).
inline double bin_volume(const Cell& c, const vc::average::Fields& f, size_t ir, size_t iz) {
  return c.alpha * 0.5 * (f.r_edges[ir + 1] * f.r_edges[ir + 1] - f.r_edges[ir] * f.r_edges[ir]) *
         (f.z_edges[iz + 1] - f.z_edges[iz]);
}

inline double at(const vc::average::Fields& f, const std::string& n, size_t ir, size_t iz) {
  return f.scalar.at(n)[ir * f.nz + iz];
}
inline double tens(const vc::average::Fields& f, const std::string& n, size_t ir, size_t iz, int a,
                   int b) {
  return f.tensor.at(n)[9 * (ir * f.nz + iz) + 3 * a + b];
}

}  // namespace vt
