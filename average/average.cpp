// Axisymmetric coarse graining (paper section 2.3, Appendix C; docs/DESIGN.md §6).
//
// Choices where the paper is silent (each one is tested in tests/average):
// * Grid. r bins of width Delta = bin*d with edges aligned on the vane tip Ri (so the first
//   layer next to the tip, the one the mu(I) fit uses, is a whole bin), the innermost sliver
//   merged into its neighbour and the outermost bin ending on the outer wall Ro; z bins of
//   width Delta from the bottom up to the highest particle. Bin volume
//   alpha (r_hi^2 - r_lo^2)/2 (z_hi - z_lo): the annulus of 2 pi r dr dz times alpha/(2 pi).
// * Particle volume (Eq. 3). A sphere's volume is split between the bins it overlaps, not
//   given whole to its centre's bin: the fraction in a bin is the product of the exact
//   fractions of the sphere between the bin's two r planes and two z planes (spherical-cap
//   volumes, the r planes taken flat: error O(R/r)). This conserves total volume exactly, is
//   exact for a sphere centred on a corner, and removes the O(d/Delta) layering noise that
//   centre-point binning shows at Delta = 1.2 d (Appendix C). Every particle-based average
//   (Eqs. 4, 5, 11, the kinetic stress) uses the same volume weights.
// * Fluctuations. v' = v - <v>(x) with <v>(x) the time-averaged field at the particle's own
//   position: in each bin the mean velocity is fitted as a plane a + G.(r - r_c, z - z_c) by
//   volume-weighted least squares over all particles and snapshots, and v' is the residual.
//   Subtracting only the bin mean would add (Delta dv/dr)^2/12 of mean-shear "temperature" in
//   the shear band; the plane removes it (rigid rotation gives T = 0 exactly). The fit uses
//   running moments, so one pass over the snapshots suffices. /fields/v_* is the plain
//   volume-weighted mean of Eq. 4.
// * Contact stress (Eq. 6). Each contact's -F (x) l is spread along its branch vector (centre
//   of i to centre of j; wall: to the contact point): a bin receives the fraction of the
//   branch length that lies inside it, rotated into the local basis of that piece's midpoint.
//   This is the line-integral form of the Irving-Kirkwood/Goldhirsch stress: the volume
//   integral of sigma is exactly sum -F (x) l whatever the grid, and the stress is smooth
//   across bin edges; putting each contact at its contact point would jump by a whole
//   contact when a contact point crosses an edge.
// * Strain rate (Eq. 8). Pairs of particles whose centres lie in the same bin and whose
//   separation, in the Cartesian frame aligned with (e_r, e_theta, e_z) at the pair's
//   midpoint, is between d and 2d in each of the three directions (the paper's criterion).
//   One pair fixes only grad v . dx; we take the least-squares gradient of all pairs of the
//   bin, G = (sum dx dx)^-1 sum dx dv, which is Eq. 8's pair average made exact for any linear
//   field (a rigid rotation gives D = 0 to round-off). Working in a local Cartesian frame
//   keeps the curvature terms (-v_theta/r) that cylindrical component differences would miss.
// * gamma_dot_v = -r d(v_theta/r)/dr by centred (three-point, non-uniform) differences of
//   the mean field, each bin's mean taken at its volume-weighted mean radius.
// * Standard errors: the selected snapshots are cut into B consecutive blocks; every scalar is
//   computed per block, SE = std(block values)/sqrt(B).
#include "average.hpp"

#include "field_sets.hpp"
#include "grid.hpp"

#include <omp.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <numeric>

#include "atomic.hpp"
#include "error.hpp"
#include "fields_xdmf.hpp"
#include "format.hpp"
#include "h5.hpp"
#include "layout.hpp"
#include "provenance.hpp"
#include "scene.hpp"

namespace vc::average {

namespace L = vc::layout::samples;
namespace LF = vc::layout::fields;
namespace LS = vc::layout::fields::scalar;
namespace LT = vc::layout::fields::tensor;

const std::vector<std::string>& scalar_field_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const auto& f : sets::Standard::fields())
      if (!f.tensor) v.emplace_back(f.name);
    return v;
  }();
  return names;
}

const std::vector<std::string>& tensor_field_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const auto& f : sets::Standard::fields())
      if (f.tensor) v.emplace_back(f.name);
    return v;
  }();
  return names;
}

const std::vector<std::string>& field_set_names() {
  static const std::vector<std::string> names = [] {
    const auto n = sets::Standard::names();
    return std::vector<std::string>(n.begin(), n.end());
  }();
  return names;
}

const std::map<std::string, std::string>& field_set_of() {
  static const std::map<std::string, std::string> m = sets::Standard::set_of();
  return m;
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Grid bin_grid(double Ri, double rmax, double zmax, double delta, double alpha) {
  Grid g;
  g.alpha = alpha;
  g.delta = delta;
  // r edges: ... Ri - Delta, Ri, Ri + Delta ... ; slivers under Delta/2 merged.
  const double start = Ri > 0 ? Ri - std::floor(Ri / delta) * delta : 0.0;
  g.re.push_back(0.0);
  for (double e = start; e < rmax - 0.5 * delta; e += delta)
    if (e >= 0.5 * delta) g.re.push_back(e);
  g.re.push_back(rmax);
  g.nr = g.re.size() - 1;
  g.nz = std::max<size_t>(1, static_cast<size_t>(std::ceil(zmax / delta - 1e-9)));
  for (size_t k = 0; k <= g.nz; ++k) g.ze.push_back(k * delta);
  return g;
}

// Volume fractions of a sphere (centre r, z, radius R) in the bins, appended to out.
void particle_weights(const Ctx& cx, double r, double z, double R, std::vector<Weight>& out) {
  out.clear();
  const Grid& g = cx.g;
  if (cx.kernel == Kernel::box) {
    int r0 = g.rbin(std::max(r - R, g.re.front())), r1 = g.rbin(std::min(r + R, g.re.back()));
    int z0 = g.zbin(std::max(z - R, g.ze.front())), z1 = g.zbin(std::min(z + R, g.ze.back()));
    if (r0 < 0 || r1 < 0 || z0 < 0 || z1 < 0) return;
    double fr[64], fz[64];
    if (r1 - r0 >= 64 || z1 - z0 >= 64) throw Error("bin too small for the particle size");
    for (int i = r0; i <= r1; ++i) {
      // The outermost edges are open: a cap poking past the axis, the wall or the top stays in.
      double lo = i == 0 ? -R : g.re[i] - r,
             hi = i + 1 == static_cast<int>(g.nr) ? R : g.re[i + 1] - r;
      fr[i - r0] = cap_fraction(hi, R) - cap_fraction(lo, R);
    }
    for (int k = z0; k <= z1; ++k) {
      double lo = k == 0 ? -R : g.ze[k] - z,
             hi = k + 1 == static_cast<int>(g.nz) ? R : g.ze[k + 1] - z;
      fz[k - z0] = cap_fraction(hi, R) - cap_fraction(lo, R);
    }
    for (int i = r0; i <= r1; ++i)
      for (int k = z0; k <= z1; ++k) {
        double w = fr[i - r0] * fz[k - z0];
        if (w > 0) out.push_back({i * static_cast<int>(g.nz) + k, w});
      }
    return;
  }
  // Gaussian (MercuryCG-style): weight ~ exp(-|dx|^2/2w^2) times the bin's (r, z) area, cut at
  // 3w and normalised to one per particle, so volume is conserved at the domain boundaries.
  const double s = cx.sigma_k, cut = 3.0 * s;
  int r0 = g.rbin(std::max(r - cut, g.re.front())), r1 = g.rbin(std::min(r + cut, g.re.back()));
  int z0 = g.zbin(std::max(z - cut, g.ze.front())), z1 = g.zbin(std::min(z + cut, g.ze.back()));
  if (r0 < 0 || r1 < 0 || z0 < 0 || z1 < 0) return;
  double sum = 0;
  for (int i = r0; i <= r1; ++i)
    for (int k = z0; k <= z1; ++k) {
      double dr = g.rc(i) - r, dz = g.zc(k) - z;
      double w = std::exp(-(dr * dr + dz * dz) / (2 * s * s)) * (g.re[i + 1] - g.re[i]) *
                 (g.ze[k + 1] - g.ze[k]);
      if (w > 1e-12) {
        out.push_back({i * static_cast<int>(g.nz) + k, w});
        sum += w;
      }
    }
  if (sum <= 0) {
    out.clear();
    return;
  }
  for (auto& x : out) x.w /= sum;
}

struct Piece {
  int bin;
  double w;      // fraction of the branch
  double er[2];  // radial unit vector at the piece
};

// The pieces of the segment x0 -> x0 + l in the bins (box kernel: exact crossings).
void segment_pieces(const Ctx& cx, const double* x0, const double* l, std::vector<Piece>& out,
                    std::vector<Weight>& tmp) {
  out.clear();
  const Grid& g = cx.g;
  auto push_at = [&](double t, double frac) {
    double p[3] = {x0[0] + t * l[0], x0[1] + t * l[1], x0[2] + t * l[2]};
    double r = std::hypot(p[0], p[1]);
    double er[2] = {1.0, 0.0};
    if (r > 0) {
      er[0] = p[0] / r;
      er[1] = p[1] / r;
    }
    if (cx.kernel == Kernel::box) {
      int ir = g.rbin(r), iz = g.zbin(p[2]);
      if (ir < 0 || iz < 0) return;
      out.push_back({ir * static_cast<int>(g.nz) + iz, frac, {er[0], er[1]}});
    } else {
      particle_weights(cx, r, p[2], 0.0, tmp);
      for (auto& w : tmp) out.push_back({w.bin, frac * w.w, {er[0], er[1]}});
    }
  };
  if (cx.kernel == Kernel::gaussian) {
    // Two-point Gauss-Legendre along the branch: exact for cubic variation of the kernel.
    const double h = 0.5 / std::sqrt(3.0);
    push_at(0.5 - h, 0.5);
    push_at(0.5 + h, 0.5);
    return;
  }
  double ts[160];
  int nt = 0;
  ts[nt++] = 0.0;
  ts[nt++] = 1.0;
  // r crossings: |a + t b|^2 = R_e^2 in the (x, y) plane.
  const double A = l[0] * l[0] + l[1] * l[1], B = 2 * (x0[0] * l[0] + x0[1] * l[1]),
               C = x0[0] * x0[0] + x0[1] * x0[1];
  if (A > 0) {
    double tstar = std::clamp(-B / (2 * A), 0.0, 1.0);
    double rmin = std::sqrt(std::max(0.0, A * tstar * tstar + B * tstar + C));
    double rmax = std::max(std::sqrt(C), std::sqrt(std::max(0.0, A + B + C)));
    auto lo = std::upper_bound(g.re.begin() + 1, g.re.end() - 1, rmin);
    auto hi = std::upper_bound(g.re.begin() + 1, g.re.end() - 1, rmax);
    for (auto it = lo; it != hi && nt < 156; ++it) {
      double disc = B * B - 4 * A * (C - *it * *it);
      if (disc < 0) continue;
      double sq = std::sqrt(disc);
      for (double t : {(-B - sq) / (2 * A), (-B + sq) / (2 * A)})
        if (t > 0 && t < 1) ts[nt++] = t;
    }
  }
  if (l[2] != 0) {
    double za = std::min(x0[2], x0[2] + l[2]), zb = std::max(x0[2], x0[2] + l[2]);
    for (size_t k = 1; k < g.nz && nt < 158; ++k) {
      if (g.ze[k] <= za || g.ze[k] >= zb) continue;
      ts[nt++] = (g.ze[k] - x0[2]) / l[2];
    }
  }
  std::sort(ts, ts + nt);
  for (int k = 0; k + 1 < nt; ++k) {
    double dt = ts[k + 1] - ts[k];
    if (dt > 0) push_at(0.5 * (ts[k] + ts[k + 1]), dt);
  }
}

void accumulate_snapshot(const Ctx& cx, const std::vector<double>& radius, const SnapshotInput& in,
                         std::vector<Particle>& parts, std::vector<std::vector<Acc>>& tacc,
                         std::vector<Acc>& acc, long& outside) {
  if (cx.g.planar) return accumulate_planar(cx, radius, in, tacc, acc, outside);
  const Grid& g = cx.g;
  const size_t N = radius.size(), nb = g.nbins();
  const double D = g.delta, d = cx.d;
  const auto& pos = *in.pos;
  const auto& vel = *in.vel;
  parts.resize(N);
  long out_count = 0;
#pragma omp parallel reduction(+ : out_count)
  {
    auto& A = tacc[omp_get_thread_num()];
    std::fill(A.begin(), A.end(), Acc{});
    std::vector<Weight> ws;
#pragma omp for schedule(static)
    for (size_t p = 0; p < N; ++p) {
      const double x = pos[3 * p], y = pos[3 * p + 1], z = pos[3 * p + 2];
      const double r = std::hypot(x, y);
      double cr = 1, sr = 0;
      if (r > 0) {
        cr = x / r;
        sr = y / r;
      }
      Particle& P = parts[p];
      P.r = r;
      P.z = z;
      P.R = radius[p];
      double th = std::atan2(y, x);
      th = std::fmod(th, g.alpha);
      if (th < 0) th += g.alpha;
      P.th = th;
      const double vx = vel[3 * p], vy = vel[3 * p + 1];
      P.vr = vx * cr + vy * sr;
      P.vt = -vx * sr + vy * cr;
      P.vz = vel[3 * p + 2];
      int ir = g.rbin(r), iz = g.zbin(z);
      P.bin = (ir < 0 || iz < 0) ? -1 : ir * static_cast<int>(g.nz) + iz;
      if (P.bin < 0) {
        ++out_count;
        continue;
      }
      Std::add_centre(A[P.bin]);
      const double Vp = 4.0 / 3.0 * kPi * P.R * P.R * P.R;
      particle_weights(cx, r, z, P.R, ws);
      for (const auto& w : ws) {
        const size_t ib = w.bin / g.nz, kb = w.bin % g.nz;
        const sets::ParticleSample ps{
            Vp * w.w, r, (r - g.rc(ib)) / D, (z - g.zc(kb)) / D, {P.vr, P.vt, P.vz}};
        Std::add_particle(A[w.bin], ps);
      }
    }
    // Contacts: -F (x) l spread along the branch (see the header comment).
    std::vector<Piece> pieces;
    const auto& ci = *in.ci;
    const auto& F = *in.force;
    const auto& Lb = *in.branch;
    const size_t C = ci.size();
#pragma omp for schedule(static)
    for (size_t k = 0; k < C; ++k) {
      const size_t i = static_cast<size_t>(ci[k]);
      segment_pieces(cx, &pos[3 * i], &Lb[3 * k], pieces, ws);
      const double* f = &F[3 * k];
      const double* l = &Lb[3 * k];
      for (const auto& pc : pieces) {
        const double er0 = pc.er[0], er1 = pc.er[1];
        const sets::ContactPiece cp{pc.w,
                                    {f[0] * er0 + f[1] * er1, -f[0] * er1 + f[1] * er0, f[2]},
                                    {l[0] * er0 + l[1] * er1, -l[0] * er1 + l[1] * er0, l[2]}};
        Std::add_contact(A[pc.bin], cp);
      }
    }
  }
  outside += out_count;
  // Pairs for the strain rate (Eq. 8): particles grouped by the bin of their centre.
  std::vector<int> start(nb + 1, 0), order(N);
  for (size_t p = 0; p < N; ++p)
    if (parts[p].bin >= 0) ++start[parts[p].bin + 1];
  for (size_t b = 0; b < nb; ++b) start[b + 1] += start[b];
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (size_t p = 0; p < N; ++p)
      if (parts[p].bin >= 0) order[fill[parts[p].bin]++] = static_cast<int>(p);
  }
  const double alpha = g.alpha;
#pragma omp parallel for schedule(dynamic, 1)
  for (size_t b = 0; b < nb; ++b) {
    int* beg = order.data() + start[b];
    int* end = order.data() + start[b + 1];
    const int n = static_cast<int>(end - beg);
    if (n < 2) continue;
    std::sort(beg, end, [&](int a, int c) { return parts[a].th < parts[c].th; });
    const double rlo = g.re[b / g.nz];
    // |dx_theta| = (r_i + r_j) sin(dtheta/2) < 2d bounds the angular search window.
    const double win = rlo > d ? 2.0 * std::asin(std::min(1.0, d / rlo)) * 1.0001 : kPi;
    const bool brute = 2.0 * win >= alpha;
    Acc& a = tacc[omp_get_thread_num()][b];
    auto pair = [&](const Particle& P, const Particle& Q, double dth) {
      const double h = 0.5 * dth, ch = std::cos(h), sh = std::sin(h);
      const double dx[3] = {(Q.r - P.r) * ch, (Q.r + P.r) * sh, Q.z - P.z};
      for (int u = 0; u < 3; ++u) {
        const double m = std::fabs(dx[u]);
        if (!(m > d && m < 2 * d)) return;
      }
      // Velocities in the midpoint frame: P sits at angle -h, Q at +h.
      const double vp[3] = {P.vr * ch + P.vt * sh, -P.vr * sh + P.vt * ch, P.vz};
      const double vq[3] = {Q.vr * ch - Q.vt * sh, Q.vr * sh + Q.vt * ch, Q.vz};
      const double dv0 = vq[0] - vp[0], dv1 = vq[1] - vp[1], dv2 = vq[2] - vp[2];
      Std::add_pair(a, sets::PairSample{{dx[0] / d, dx[1] / d, dx[2] / d}, {dv0, dv1, dv2}});
    };
    if (brute) {
      for (int i = 0; i < n; ++i)
        for (int j = i + 1; j < n; ++j) {
          const Particle &P = parts[beg[i]], &Q = parts[beg[j]];
          double dth = Q.th - P.th;
          dth -= alpha * std::round(dth / alpha);  // minimal periodic image
          pair(P, Q, dth);
        }
    } else {
      for (int i = 0; i < n; ++i) {
        const Particle& P = parts[beg[i]];
        for (int s = 1; s < n; ++s) {
          const Particle& Q = parts[beg[(i + s) % n]];
          double dth = Q.th - P.th;
          if (dth < 0) dth += alpha;
          if (dth > win) break;
          pair(P, Q, dth);
        }
      }
    }
  }
  for (auto& t : tacc) Std::add(acc, t);
}

using sets::Values;

// Fields of one set of sums (all snapshots, or one block of nsnap snapshots).
Values finalize(const Ctx& cx, const std::vector<Acc>& acc, long nsnap, double window, double rho) {
  const Grid& g = cx.g;
  std::vector<double> V(g.nbins());
  for (size_t b = 0; b < V.size(); ++b) V[b] = g.volume(b / g.nz, b % g.nz) * nsnap;
  return Std::finalize({g.nr, g.nz, g.planar, g.delta}, acc, V, cx.d, rho, window);
}

struct Input {
  explicit Input(h5::File file) : f(std::move(file)) {}
  h5::File f;
  size_t N = 0, S = 0, C = 0, K = 0;
  std::vector<double> radius, time;
  std::vector<uint64_t> offset;
  double d = 0, rho = 0, Ri = 0, Ro = 0, H = 0, alpha = 0;
};

double positive_attr(const h5::File& f, const char* name, bool allow_zero = false) {
  double v = f.attr_double("/", name);
  if (!std::isfinite(v) || v < 0 || (!allow_zero && v == 0))
    throw Error(f.path() + ": /: attribute '" + name + "' must be " +
                (allow_zero ? "non-negative" : "positive") + ", got " + std::to_string(v));
  return v;
}

Input open_input(const std::string& path) {
  Input in(h5::File::open(path));
  auto& f = in.f;
  require_schema(f, L::schema);
  in.d = positive_attr(f, L::attr_d_mean);
  in.rho = positive_attr(f, L::attr_rho_p);
  in.Ri = positive_attr(f, L::attr_Ri, true);
  in.Ro = positive_attr(f, L::attr_Ro, true);
  in.H = positive_attr(f, L::attr_bed_height, true);
  in.alpha = positive_attr(f, L::attr_wedge_angle);
  // a float32 attribute (a file written by numpy) holds 2 pi rounded up by 2.8e-8 relative
  if (in.alpha > 2 * kPi * (1 + 1e-6))
    throw Error(path + ": /: attribute 'wedge_angle' exceeds 2 pi");
  in.alpha = std::min(in.alpha, 2 * kPi);
  for (const char* ds :
       {L::radius, L::time, L::position, L::velocity, L::angular_velocity, L::contact_offset,
        L::contact_i, L::contact_j, L::contact_force, L::contact_branch, L::contact_point})
    if (!f.exists(ds)) f.fail(ds, "dataset missing");
  auto rs = f.shape(L::radius);
  if (rs.size() != 1 || rs[0] == 0) f.fail(L::radius, "expected a non-empty [N] dataset");
  in.N = rs[0];
  auto ts = f.shape(L::time);
  if (ts.size() != 1) f.fail(L::time, "expected an [S] dataset");
  in.S = ts[0];
  if (in.S == 0) f.fail(L::time, "the file has no snapshots");
  for (const char* ds : {L::position, L::velocity, L::angular_velocity})
    if (f.shape(ds) != h5::Shape{in.S, in.N, 3})
      f.fail(ds, "expected shape [" + std::to_string(in.S) + "," + std::to_string(in.N) + ",3]");
  if (f.shape(L::contact_offset) != h5::Shape{in.S + 1})
    f.fail(L::contact_offset, "expected shape [S+1]");
  auto cs = f.shape(L::contact_i);
  if (cs.size() != 1) f.fail(L::contact_i, "expected a [C] dataset");
  in.C = cs[0];
  if (f.shape(L::contact_j) != h5::Shape{in.C}) f.fail(L::contact_j, "expected shape [C]");
  for (const char* ds : {L::contact_force, L::contact_branch, L::contact_point})
    if (f.shape(ds) != h5::Shape{in.C, 3}) f.fail(ds, "expected shape [C,3]");
  in.radius = f.read<double>(L::radius);
  for (double r : in.radius)
    if (!(r > 0) || !std::isfinite(r)) f.fail(L::radius, "radii must be positive and finite");
  in.time = f.read<double>(L::time);
  in.offset = f.read<uint64_t>(L::contact_offset);
  if (in.offset.front() != 0 || in.offset.back() != in.C)
    f.fail(L::contact_offset, "offsets must run from 0 to the number of contacts");
  for (size_t s = 0; s < in.S; ++s)
    if (in.offset[s + 1] < in.offset[s]) f.fail(L::contact_offset, "offsets must not decrease");
  in.K = f.exists(L::wall_name) ? f.shape(L::wall_name)[0] : 0;
  return in;
}

Scene scene_of(const h5::File& f) {
  if (!f.has_attr("/", layout::attr_scene)) throw Error(f.path() + ": /: no scene attribute");
  try {
    return parse_scene(f.attr_string("/", layout::attr_scene));
  } catch (const Error& e) { throw Error(f.path() + ": /: scene attribute: " + e.what()); }
}

void check_finite(const h5::File& f, const char* ds, size_t s, const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) f.fail(ds, "non-finite value in snapshot " + std::to_string(s));
}

// The options of the run resolved against the file's scene (bin, zmin, strain_min) and
// checked; the scene written into the output records them.
void resolve_options(const Params& p, Scene& scene, Fields& out) {
  out.bin_d = std::isnan(p.bin) ? scene.analysis.bin : p.bin;
  out.zmin = std::isnan(p.zmin) ? scene.analysis.zmin : p.zmin;
  out.strain_min = std::isnan(p.strain_min) ? scene.analysis.strain_min : p.strain_min;
  if (!(out.bin_d > 0) || !std::isfinite(out.bin_d)) throw Error("--bin must be positive");
  if (!std::isfinite(out.zmin)) throw Error("--zmin must be finite");
  if (!std::isfinite(out.strain_min)) throw Error("--strain-min must be finite");
  if (p.blocks < 1) throw Error("--blocks must be at least 1");
  if (p.min_samples < 0) throw Error("--min-samples must be non-negative");
  if (!(p.width > 0)) throw Error("--width must be positive");
  if (p.tmin > p.tmax) throw Error("--tmin must not exceed --tmax");
  scene.analysis.bin = out.bin_d;
  scene.analysis.zmin = out.zmin;
  scene.analysis.strain_min = out.strain_min;
  out.scene = to_toml(scene);
}

// The snapshots selected: index range, stride and time range together.
std::vector<size_t> select_snapshots(const Params& p, const Input& in) {
  const long S = static_cast<long>(in.S);
  const long last = p.last < 0 ? S - 1 : p.last;
  if (p.first < 0 || p.first >= S)
    throw Error(p.in + ": --first " + std::to_string(p.first) + " outside 0.." +
                std::to_string(S - 1));
  if (last < p.first || last >= S)
    throw Error(p.in + ": --last " + std::to_string(p.last) + " outside " +
                std::to_string(p.first) + ".." + std::to_string(S - 1));
  std::vector<size_t> sel;
  if (p.stride < 1) throw Error("--stride must be >= 1 (got " + std::to_string(p.stride) + ")");
  for (long s = p.first; s <= last; s += p.stride)
    if (in.time[s] >= p.tmin && in.time[s] <= p.tmax) sel.push_back(static_cast<size_t>(s));
  if (sel.empty()) throw Error(p.in + ": no snapshot in the selected time/index range");
  return sel;
}

// The chute's bulk, where its layers are valid: from this far above its base (d; the base's
// roughness orders the first grains) to this far below its bed height (the dilute surface
// layer, where grains leave the flow on ballistic flights).
constexpr double kChuteBase = 2.0, kChuteSurface = 3.0;

// The grid and kernel of the average: r to the outer wall (or the farthest particle without
// one), z to the top of the highest particle of the first selected snapshot (or the bed
// height if higher); pos: that snapshot's positions.
// The shear box's grid (grid.hpp): layers of about `bin` across the gradient y, as many as
// fit Ly (one: the whole box), the whole height as one z bin. The chute's: layers of `bin`
// from its floor z = 0 up to 4 d above the bed height (grains above, in flight, are outside),
// the whole box across the slope as one bin.
Ctx planar_context(const Params& p, const Input& in, const Scene& s, const Fields& out) {
  const bool chute = s.geometry.kind == "chute";
  if (p.kernel != Kernel::box)
    throw Error(std::string("average: the ") + (chute ? "chute" : "shear box") +
                " is averaged over exact layers (--kernel box)");
  Ctx cx;
  cx.d = in.d;
  for (int c = 0; c < 3; ++c) cx.L[c] = s.geometry.box.at(c) * s.particles.d_mean;
  Grid& g = cx.g;
  g.planar = true;
  g.alpha = cx.L[0];
  if (chute) {
    cx.grad = 2;
    cx.periodic_grad = false;
    g.delta = out.bin_d * in.d;
    const size_t n = std::max<size_t>(1, std::ceil((in.H + 4 * in.d) / g.delta));
    for (size_t i = 0; i <= n; ++i) g.re.push_back(g.delta * i);
    g.nr = n;
    g.ze = {0.0, cx.L[1]};
    g.nz = 1;
    return cx;
  }
  if (!in.f.has_attr("/", layout::samples::attr_shear_velocity))
    throw Error(in.f.path() + ": /: a shear box's particle file needs attribute 'shear_velocity'");
  cx.shear_velocity = in.f.attr_double("/", layout::samples::attr_shear_velocity);
  const size_t n = std::max<size_t>(1, std::lround(cx.L[1] / (out.bin_d * in.d)));
  g.delta = cx.L[1] / n;
  for (size_t i = 0; i <= n; ++i) g.re.push_back(cx.L[1] * i / n);
  g.re.back() = cx.L[1];
  g.nr = n;
  g.ze = {0.0, cx.L[2]};
  g.nz = 1;
  return cx;
}

Ctx make_context(const Params& p, const Input& in, const Fields& out, std::vector<double>& pos,
                 size_t first, double& rmax) {
  const double d = in.d, delta = out.bin_d * d;
  // particle_weights spans at most 64 bins per direction; refuse here, not inside OpenMP
  if (*std::max_element(in.radius.begin(), in.radius.end()) >= 31 * delta)
    throw Error("--bin " + std::to_string(out.bin_d) +
                " d is too small for the largest particle (needs bin > diameter/62)");
  // Eq. 8 takes pairs whose separations in r, theta and z all lie between d and 2 d, both
  // centres in one bin: a bin narrower than 2 d holds few such pairs, one of d or less none
  if (out.bin_d < 2.0)
    warn("average",
         "--bin " + num(out.bin_d) +
             " d is below the 2 d of the strain-rate pairs (Eq. 8: d..2d apart in r, theta "
             "and z within one bin): " +
             (out.bin_d <= 1.0
                  ? "no pair fits, so no strain rate and no valid bin"
                  : "few pairs fit, so many bins lack a strain rate and are not valid") +
             "; phi, velocities, T and stresses are unaffected");
  pos = in.f.read_rows<double>(L::position, first, 1);
  check_finite(in.f, L::position, first, pos);
  double ztop = in.H;
  rmax = 0;
  for (size_t k = 0; k < in.N; ++k) {
    rmax = std::max(rmax, std::hypot(pos[3 * k], pos[3 * k + 1]) + in.radius[k]);
    ztop = std::max(ztop, pos[3 * k + 2] + in.radius[k]);
  }
  if (in.Ro > 0) rmax = in.Ro;
  Ctx cx;
  cx.g = bin_grid(in.Ri, rmax, ztop, delta, in.alpha);
  cx.kernel = p.kernel;
  cx.sigma_k = p.width * delta;
  cx.d = d;
  return cx;
}

// What accumulate_snapshot() reads of one snapshot besides its positions.
struct SnapshotData {
  std::vector<double> vel, force, branch;
  std::vector<int64_t> ci, cj;
};

// Snapshot s's velocities and contacts, checked (finite, rows and walls in range); pos holds
// its positions (read here unless `have_pos`).
SnapshotData read_snapshot(const Input& in, size_t s, bool have_pos, std::vector<double>& pos) {
  SnapshotData sd;
  if (!have_pos) pos = in.f.read_rows<double>(L::position, s, 1);
  sd.vel = in.f.read_rows<double>(L::velocity, s, 1);
  if (!have_pos) check_finite(in.f, L::position, s, pos);
  check_finite(in.f, L::velocity, s, sd.vel);
  const hsize_t c0 = in.offset[s], nc = in.offset[s + 1] - in.offset[s];
  sd.ci = in.f.read_rows<int64_t>(L::contact_i, c0, nc);
  sd.cj = in.f.read_rows<int64_t>(L::contact_j, c0, nc);
  sd.force = in.f.read_rows<double>(L::contact_force, c0, nc);
  sd.branch = in.f.read_rows<double>(L::contact_branch, c0, nc);
  check_finite(in.f, L::contact_force, s, sd.force);
  check_finite(in.f, L::contact_branch, s, sd.branch);
  for (size_t c = 0; c < nc; ++c) {
    const int64_t i = sd.ci[c], j = sd.cj[c];
    if (i < 0 || i >= static_cast<int64_t>(in.N))
      in.f.fail(L::contact_i, "particle row " + std::to_string(i) + " out of range in snapshot " +
                                  std::to_string(s));
    if (j >= static_cast<int64_t>(in.N) ||
        (j < 0 && in.K > 0 && -(j + 1) >= static_cast<int64_t>(in.K)))
      in.f.fail(L::contact_j, "row or wall " + std::to_string(j) + " out of range in snapshot " +
                                  std::to_string(s));
  }
  return sd;
}

// The standard error of every scalar field from the scatter of the block means (NaN with
// fewer than two blocks or a non-finite block mean).
void block_errors(const std::vector<Values>& per, int B, size_t nb, Fields& out) {
  for (const auto& n : scalar_field_names()) {
    auto& se = out.stderr_[n];
    se.assign(nb, kNaN);
    if (B < 2) continue;
    for (size_t q = 0; q < nb; ++q) {
      double m = 0, m2 = 0;
      int cnt = 0;
      for (const auto& f : per) {
        double x = f.s.at(n)[q];
        if (!std::isfinite(x)) {
          cnt = -1;
          break;
        }
        m += x;
        ++cnt;
      }
      if (cnt < 2) continue;
      m /= cnt;
      for (const auto& f : per) m2 += (f.s.at(n)[q] - m) * (f.s.at(n)[q] - m);
      se[q] = std::sqrt(m2 / (cnt * (cnt - 1.0)));
    }
  }
}

}  // namespace

Fields compute_fields(const Params& p) {
  if (p.in.empty()) throw Error("no input file (--in)");
  if (!p.out.empty() && p.out == p.in) throw Error("--out must differ from --in");
  Input in = open_input(p.in);
  Scene scene = scene_of(in.f);
  Fields out;
  resolve_options(p, scene, out);

  const std::vector<size_t> sel = select_snapshots(p, in);
  if (p.threads > 0) omp_set_num_threads(p.threads);
  const int nth = omp_get_max_threads();

  std::vector<double> pos;
  double rmax = 0;
  const bool planar = scene.geometry.kind == "shear" || scene.geometry.kind == "chute";
  const Ctx cx =
      planar ? planar_context(p, in, scene, out) : make_context(p, in, out, pos, sel.front(), rmax);
  const Grid& g = cx.g;
  const size_t nb = g.nbins();
  const double d = in.d, delta = out.bin_d * d;

  const int B = static_cast<int>(std::min<size_t>(p.blocks, sel.size()));
  std::vector<std::vector<Acc>> block(B, std::vector<Acc>(nb, Acc{}));
  std::vector<std::vector<Acc>> tacc(nth, std::vector<Acc>(nb, Acc{}));
  std::vector<Particle> parts;
  long outside = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (size_t k = 0; k < sel.size(); ++k) {
    const size_t s = sel[k];
    SnapshotData sd = read_snapshot(in, s, k == 0 && !planar, pos);
    // Block b holds snapshots [b*n/B, (b+1)*n/B) of the selection.
    const int b = static_cast<int>((k * B) / sel.size());
    SnapshotInput si{&pos, &sd.vel, &sd.ci, &sd.cj, &sd.force, &sd.branch, in.time[s]};
    accumulate_snapshot(cx, in.radius, si, parts, tacc, block[b], outside);
    if (!p.quiet && (k + 1) % std::max<size_t>(1, sel.size() / 10) == 0) {
      const double el =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::fprintf(stderr, "average: %zu/%zu snapshots, %.3g particle-snapshots/s\n", k + 1,
                   sel.size(), (k + 1) * static_cast<double>(in.N) / std::max(el, 1e-9));
    }
  }
  if (outside > 0)
    warn("average", std::to_string(outside) + " particle samples lay outside the grid (r > " +
                        std::to_string(rmax) + " m or z outside [0, " +
                        std::to_string(g.ze.back()) + "] m) and were left out");

  // Window: the time the selected snapshots span (strain = gamma_dot * window).
  const double window = in.time[sel.back()] - in.time[sel.front()];
  std::vector<Acc> total(nb, Acc{});
  std::vector<long> bsnap(B, 0);
  for (size_t k = 0; k < sel.size(); ++k) ++bsnap[(k * B) / sel.size()];
  for (auto& bl : block) Std::add(total, bl);
  Values all = finalize(cx, total, static_cast<long>(sel.size()), window, in.rho);
  std::vector<Values> per;
  if (B >= 2)
    for (int b = 0; b < B; ++b) per.push_back(finalize(cx, block[b], bsnap[b], window, in.rho));
  else
    warn("average",
         "standard errors need at least 2 blocks of snapshots; /stderr holds NaN and no bin is "
         "valid");

  out.nr = g.nr;
  out.nz = g.nz;
  out.r_edges = g.re;
  out.z_edges = g.ze;
  for (size_t i = 0; i < g.nr; ++i) out.r.push_back(g.rc(i));
  for (size_t k = 0; k < g.nz; ++k) out.z.push_back(g.zc(k));
  out.scalar = all.s;
  out.tensor = all.t;
  block_errors(per, B, nb, out);
  // Validity per field set (each judges its own fields, field_sets.hpp); /fields/valid is
  // their conjunction. With one block every /stderr is NaN, so nothing is valid.
  Values se{out.stderr_, {}};
  // (the shear box has no bottom: --zmin does not apply; the chute's layers are analysed in
  // its bulk, from kChuteBase above the base to kChuteSurface below the bed height)
  const double zlow = planar ? -INFINITY : out.zmin * d * (1 - 1e-12) - 1e-15;
  const bool chute = scene.geometry.kind == "chute";
  const double blo = (scene.chute.base + kChuteBase) * d, bhi = in.H - kChuteSurface * d;
  out.valid_set = Std::valid(nb, total, all, se, [&](size_t q) {
    const size_t ir = q / g.nz;
    const bool inside = chute ? g.re[ir] >= blo * (1 - 1e-12) && g.re[ir + 1] <= bhi * (1 + 1e-12)
                              : g.ze[q % g.nz] >= zlow;
    return sets::ValidCtx{inside, p.min_samples, out.strain_min};
  });
  out.valid.assign(nb, 1);
  out.n_particles.resize(nb);
  out.n_pairs.resize(nb);
  for (size_t q = 0; q < nb; ++q) {
    out.n_particles[q] = std::get<sets::Density::Sums>(total[q]).n;
    out.n_pairs[q] = std::get<sets::StrainRate::Sums>(total[q]).np;
    for (const auto& m : out.valid_set) out.valid[q] = out.valid[q] && m.second[q];
  }
  if (std::find(out.valid.begin(), out.valid.end(), 1) == out.valid.end())
    warn("average",
         "no bin is valid (check --zmin, --strain-min and --min-samples against the data)");
  out.bin = delta;
  out.window = window;
  out.d_mean = d;
  out.rho_p = in.rho;
  out.n_snapshots = static_cast<long>(sel.size());
  out.first = static_cast<long>(sel.front());
  out.last = static_cast<long>(sel.back());
  out.blocks = B;
  return out;
}

void write_fields(const Params& p, const Fields& fl) {
  if (p.out.empty()) throw Error("no output file (--out)");
  h5::File in = h5::File::open(p.in);
  AtomicOutput ao(p.out);
  {
    h5::File f = h5::File::create(ao.tmp_path());
    // Copy the particle file's root attributes (provenance), then overwrite schema/writer.
    // (the attribute's type is found by reading; a failing write is an error, not a type)
    for (const auto& name : in.attr_names("/")) {
      int kind = 0;
      int64_t iv = 0;
      std::string sv;
      std::vector<double> dv;
      try {
        iv = in.attr_int("/", name);
        kind = 1;
      } catch (const Error&) {
        try {
          sv = in.attr_string("/", name);
          kind = 2;
        } catch (const Error&) {
          try {
            dv = in.attr_doubles("/", name);
            kind = 3;
          } catch (const Error&) {}
        }
      }
      if (kind == 1)
        f.set_attr("/", name, iv);
      else if (kind == 2)
        f.set_attr("/", name, sv);
      else if (kind == 3 && dv.size() == 1)
        f.set_attr("/", name, dv[0]);
      else if (kind == 3)
        f.set_attr("/", name, dv);
    }
    write_provenance(f, LF::schema, "average", fl.scene);
    f.set_attr("/", LF::attr_bin, fl.bin);
    f.set_attr("/", LF::attr_window, fl.window);
    f.set_attr("/", LF::attr_n_snapshots, static_cast<int64_t>(fl.n_snapshots));
    f.set_attr("/", "input", p.in);
    f.set_attr("/", "kernel", p.kernel == Kernel::box ? "box" : "gaussian");
    f.set_attr("/", "first_snapshot", static_cast<int64_t>(fl.first));
    f.set_attr("/", "last_snapshot", static_cast<int64_t>(fl.last));
    f.set_attr("/", "blocks", static_cast<int64_t>(fl.blocks));
    f.set_attr("/", "zmin", fl.zmin * fl.d_mean);
    f.set_attr("/", "strain_min", fl.strain_min);
    f.set_attr("/", "min_samples", static_cast<int64_t>(p.min_samples));
    const hsize_t nr = fl.nr, nz = fl.nz;
    f.write<double>(LF::grid_r, fl.r);
    f.write<double>(LF::grid_z, fl.z);
    f.write<double>(LF::grid_r_edges, fl.r_edges);
    f.write<double>(LF::grid_z_edges, fl.z_edges);
    for (const auto& n : scalar_field_names()) {
      f.write<double>(LF::fields_group + n, fl.scalar.at(n), {nr, nz});
      f.write<double>(LF::stderr_group + n, fl.stderr_.at(n), {nr, nz});
    }
    for (const auto& n : tensor_field_names())
      f.write<double>(LF::fields_group + n, fl.tensor.at(n), {nr, nz, 3, 3});
    f.write<uint8_t>(LF::valid, fl.valid, {nr, nz});
    for (const auto& n : field_set_names())
      f.write<uint8_t>(LF::valid_group + n, fl.valid_set.at(n), {nr, nz});
    f.write<double>(LF::n_particles, fl.n_particles, {nr, nz});
    f.write<double>(LF::n_pairs, fl.n_pairs, {nr, nz});
    f.close();  // a failed write throws before the rename
  }
  ao.commit();
  write_fields_xdmf(p.out);
}

}  // namespace vc::average
