// The averaged fields as field sets (docs/DESIGN.md §2 "Fields file", §6), composed the way
// MercuryCG composes CG<Coordinates, Function, Fields>: the coarse-graining loop
// (average.cpp) knows bins, kernels and snapshots, and hands each sample to the sets; a set
// owns its running sums, what one particle, contact piece or velocity pair adds to them,
// its finalisation, the names and units of its fields and its own validity. A new field goes
// into the set it belongs to (plus its name in layout.hpp); a new set into `Standard` below.
//
// Contract of a set (every member static; NoSums provides the empty defaults):
//   name                          group name, layout::fields::group (its mask /valid/<name>)
//   fields()                      its datasets: name, unit, scalar or [3,3] tensor
//   Sums                          running sums of one bin, plain doubles (blocks add as arrays)
//   add_centre(Sums&)             a particle centre lies in the bin (once per particle)
//   add_particle(Sums&, sample)   a particle's volume weight in the bin (kernel pieces)
//   add_contact(Sums&, piece)     a piece of a contact's branch vector in the bin
//   add_pair(Sums&, pair)         a velocity pair of Eq. 8 in the bin
//   occupied(all sums)            false: the bin has no fields at all (no particle volume)
//   finalize_bin(ctx, sums, F)    its fields of one bin into F; may read the fields of the
//                                 sets listed before it
//   finalize_grid(grid, sums, F)  fields that need neighbouring bins (after every bin)
//   valid(ctx, q, F, SE, masks)   1 where its fields are usable; may require the masks of the
//                                 sets before it (masks.at(group))
// Sets are finalised and validated in list order. Every field of a set is NaN where the bin
// has no data for it; a set's validity looks only at its own fields (and the sets it needs),
// so a field undefined in some bins invalidates only its own set there.
#pragma once
#include <Eigen/Dense>
#include <cmath>
#include <cstddef>
#include <limits>
#include <map>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "layout.hpp"

namespace vc::average::sets {

namespace LS = vc::layout::fields::scalar;
namespace LT = vc::layout::fields::tensor;
namespace LG = vc::layout::fields::group;

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// --- what the coarse-graining loop hands to the sets ---------------------------------------

// One particle's volume weight in one bin.
struct ParticleSample {
  double wt;      // m3: particle volume times the fraction of it in the bin
  double r;       // m: radius of the particle's centre
  double dr, dz;  // -: (r - r_c)/Delta, (z - z_c)/Delta, centre relative to the bin centre
  double v[3];    // m/s: velocity, cylindrical (r, theta, z) at the particle
};

// One piece of a contact's branch vector in one bin, in the local basis of its midpoint.
struct ContactPiece {
  double w;     // -: fraction of the branch in the bin
  double f[3];  // N: force on i from j
  double l[3];  // m: branch vector i -> j (wall: i -> contact point)
};

// One velocity pair of Eq. 8, in the Cartesian frame of the pair's midpoint.
struct PairSample {
  double s[3];   // -: separation / d
  double dv[3];  // m/s: velocity difference
};

// --- what the sets hand back ----------------------------------------------------------------

struct FieldInfo {
  const char* name;  // layout::fields::scalar or ::tensor
  const char* unit;  // SI
  bool tensor;       // [nr, nz, 3, 3] (local r, theta, z basis) instead of [nr, nz]
};

// Fields of one set of sums, by name: scalars [nb], tensors [9 nb].
struct Values {
  std::map<std::string, std::vector<double>> s, t;
};

// One bin, as finalize_bin sees it.
struct BinCtx {
  size_t b;       // bin index ir*nz + iz
  double V;       // m3: bin volume times the number of snapshots summed
  double d;       // m: mean diameter
  double rho;     // kg/m3: particle density
  double window;  // s: the time the selected snapshots span
};

struct GridShape {
  size_t nr, nz;
  bool planar = false;  // the shear box's layers (r: the gradient y, theta: the flow x)
  double delta = 0;     // m: the bin size (dr, dz are offsets in units of it)
};

// What validity is judged against (the average options, resolved).
struct ValidCtx {
  bool above_zmin;    // the bin's bottom is at or above --zmin
  long min_samples;   // particle centres (and, for the strain rate, pairs) needed
  double strain_min;  // accumulated strain needed (<= 0: only a defined strain)
};

using Masks = std::map<std::string, std::vector<uint8_t>>;

// --- helpers --------------------------------------------------------------------------------

// Sums of a set as one array of doubles.
template <class S>
void add_sums(S& a, const S& b) {
  if constexpr (!std::is_empty_v<S>) {
    static_assert(sizeof(S) % sizeof(double) == 0 && std::is_trivially_copyable_v<S>,
                  "a set's Sums must be plain doubles");
    double* x = reinterpret_cast<double*>(&a);
    const double* y = reinterpret_cast<const double*>(&b);
    for (size_t k = 0; k < sizeof(S) / sizeof(double); ++k) x[k] += y[k];
  }
}

inline bool finite(const std::vector<double>& v, size_t q) { return std::isfinite(v[q]); }

namespace {  // (one user, average.cpp: internal linkage keeps its inlining, so its rounding)
// Pseudo-inverse of a symmetric matrix (directions the data do not span are dropped).
Eigen::Matrix3d pinv_sym(const Eigen::Matrix3d& M) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(M);
  const auto& ev = es.eigenvalues();
  const double tol = 1e-9 * std::max(std::fabs(ev.maxCoeff()), 1e-300);
  Eigen::Vector3d inv;
  for (int k = 0; k < 3; ++k) inv[k] = ev[k] > tol ? 1.0 / ev[k] : 0.0;
  return es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
}
}  // namespace

// Defaults of the contract: no sums, nothing to add, nothing across bins.
struct NoSums {
  struct Sums {};
  template <class S>
  static void add_centre(S&) {}
  template <class S>
  static void add_particle(S&, const ParticleSample&) {}
  template <class S>
  static void add_contact(S&, const ContactPiece&) {}
  template <class S>
  static void add_pair(S&, const PairSample&) {}
  template <class A>
  static bool occupied(const A&) {
    return true;
  }
  template <class A>
  static void finalize_grid(const GridShape&, const std::vector<A>&, Values&) {}
};

// --- the sets -------------------------------------------------------------------------------

// Solid fraction (Eq. 3) and volume-weighted mean velocity (Eq. 4).
struct Density : NoSums {
  static constexpr const char* name = LG::density;
  static const std::vector<FieldInfo>& fields() {
    static const std::vector<FieldInfo> f{{LS::phi, "-", false},
                                          {LS::v_r, "m/s", false},
                                          {LS::v_theta, "m/s", false},
                                          {LS::v_z, "m/s", false}};
    return f;
  }
  // The volume-weighted moments of the particle samples, position and velocity to second
  // order: the mean velocity and its plane fit here, the fluctuations around that plane
  // (Kinetic) from the same sums. (One struct, one loop: the sums then round exactly as
  // they did before the sets existed.)
  struct Sums {
    double rsum;   // m4: sum w r, for the volume-weighted mean radius
    double n;      // -: particle centres in the bin
    double w;      // m3: sum of volume weights V_p f_pb
    double x[2];   // m3: sum w dr, w dz (offsets from the bin centre / Delta)
    double xx[3];  // m3: sum w dr dr, dr dz, dz dz
    double v[3];   // m4/s: sum w v_c (cylindrical components r, theta, z)
    double xv[6];  // m4/s: sum w dr v_c (0..2), w dz v_c (3..5)
    double vv[6];  // m5/s2: sum w v_a v_b: rr rt rz tt tz zz
  };
  static void add_centre(Sums& a) { a.n += 1; }
  static void add_particle(Sums& a, const ParticleSample& p) {
    const double wt = p.wt, r = p.r, dr = p.dr, dz = p.dz;
    const double vc[3] = {p.v[0], p.v[1], p.v[2]};
    a.w += wt;
    a.rsum += wt * r;
    a.x[0] += wt * dr;
    a.x[1] += wt * dz;
    a.xx[0] += wt * dr * dr;
    a.xx[1] += wt * dr * dz;
    a.xx[2] += wt * dz * dz;
    for (int c = 0; c < 3; ++c) {
      a.v[c] += wt * vc[c];
      a.xv[c] += wt * dr * vc[c];
      a.xv[3 + c] += wt * dz * vc[c];
    }
    a.vv[0] += wt * vc[0] * vc[0];
    a.vv[1] += wt * vc[0] * vc[1];
    a.vv[2] += wt * vc[0] * vc[2];
    a.vv[3] += wt * vc[1] * vc[1];
    a.vv[4] += wt * vc[1] * vc[2];
    a.vv[5] += wt * vc[2] * vc[2];
  }
  template <class A>
  static bool occupied(const A& all) {
    return std::get<Sums>(all).w > 0;
  }
  template <class A>
  static void finalize_bin(const BinCtx& c, const A& all, Values& F) {
    const Sums& a = std::get<Sums>(all);
    F.s[LS::phi][c.b] = a.w / c.V;  // Eq. 3
    F.s[LS::v_r][c.b] = a.v[0] / a.w;
    F.s[LS::v_theta][c.b] = a.v[1] / a.w;
    F.s[LS::v_z][c.b] = a.v[2] / a.w;
  }
  template <class A>
  static bool valid(const ValidCtx& c, const A& all, size_t q, const Values& F, const Values& SE,
                    const Masks&) {
    bool ok = c.above_zmin && std::get<Sums>(all).n >= c.min_samples;
    for (const auto& f : fields()) ok = ok && finite(F.s.at(f.name), q);
    return ok && finite(SE.s.at(LS::phi), q) && finite(SE.s.at(LS::v_theta), q);
  }
};

// gamma_dot_v = -r d(v_theta/r)/dr of the mean field (Fig. 2b): centred three-point
// (non-uniform) differences, each bin's mean taken at its volume-weighted mean radius.
// Needs the neighbours, so it is a set of its own: a bin without neighbours invalidates only it.
struct MeanShear : NoSums {
  static constexpr const char* name = LG::mean_shear;
  static const std::vector<FieldInfo>& fields() {
    static const std::vector<FieldInfo> f{{LS::gamma_dot_v, "1/s", false}};
    return f;
  }
  template <class A>
  static void finalize_bin(const BinCtx&, const A&, Values&) {}
  // The shear box: gamma_dot_v = d v_x / dy, the slope of v_theta along r of the plane
  // fitted to the velocities in each layer (Kinetic's fit; a layer needs no neighbours, so the
  // whole box as one layer has it too).
  template <class A>
  static void planar_shear(const GridShape& g, const std::vector<A>& acc, Values& F) {
    auto& gv = F.s.at(LS::gamma_dot_v);
    for (size_t b = 0; b < g.nr * g.nz; ++b) {
      const Density::Sums& a = std::get<Density::Sums>(acc[b]);
      if (!(a.w > 0)) continue;
      Eigen::Matrix3d M;
      M << a.w, a.x[0], a.x[1], a.x[0], a.xx[0], a.xx[1], a.x[1], a.xx[1], a.xx[2];
      const Eigen::Vector3d Y(a.v[1], a.xv[1], a.xv[4]);
      Eigen::FullPivLU<Eigen::Matrix3d> lu(M);
      if (lu.rank() != 3) continue;
      gv[b] = lu.solve(Y)(1) / g.delta;
    }
  }
  template <class A>
  static void finalize_grid(const GridShape& g, const std::vector<A>& acc, Values& F) {
    const size_t nb = g.nr * g.nz;
    if (g.planar) return planar_shear(g, acc, F);
    std::vector<double> rbar(nb, kNaN);
    for (size_t b = 0; b < nb; ++b) {
      const Density::Sums& a = std::get<Density::Sums>(acc[b]);
      if (a.w > 0) rbar[b] = a.rsum / a.w;
    }
    const auto& vt = F.s.at(LS::v_theta);
    auto& gv = F.s.at(LS::gamma_dot_v);
    for (size_t iz = 0; iz < g.nz; ++iz)
      for (size_t ir = 0; ir < g.nr; ++ir) {
        const size_t b = ir * g.nz + iz;
        if (!std::isfinite(vt[b]) || !(rbar[b] > 0)) continue;
        auto ok = [&](long k) {
          if (k < 0 || k >= static_cast<long>(g.nr)) return false;
          size_t q = k * g.nz + iz;
          return std::isfinite(vt[q]) && rbar[q] > 0;
        };
        const bool lo = ok(static_cast<long>(ir) - 1), hi = ok(static_cast<long>(ir) + 1);
        if (!lo && !hi) continue;
        const double x0 = rbar[b], w0 = vt[b] / x0;
        double dw;
        if (lo && hi) {
          const size_t bm = b - g.nz, bp = b + g.nz;
          const double xm = rbar[bm], xp = rbar[bp], wm = vt[bm] / xm, wp = vt[bp] / xp;
          const double hm = x0 - xm, hp = xp - x0;
          dw = (-hp / (hm * (hm + hp))) * wm + ((hp - hm) / (hm * hp)) * w0 +
               (hm / (hp * (hm + hp))) * wp;
        } else {
          const size_t q = lo ? b - g.nz : b + g.nz;
          dw = (vt[q] / rbar[q] - w0) / (rbar[q] - x0);
        }
        gv[b] = std::isfinite(dw) ? -x0 * dw : kNaN;  // neighbours at the same mean radius
      }
  }
  template <class A>
  static bool valid(const ValidCtx&, const A&, size_t q, const Values& F, const Values&,
                    const Masks& m) {
    return m.at(LG::density)[q] && finite(F.s.at(LS::gamma_dot_v), q);
  }
};

// Velocity fluctuations: granular temperature (Eq. 11) and the kinetic stress
// rho_p phi <v'v'>, v' the residual of a plane fitted to the velocities in the bin (average.cpp
// header): both are the same residual covariance, finalised from the moments of Density.
struct Kinetic : NoSums {
  static constexpr const char* name = LG::kinetic;
  static const std::vector<FieldInfo>& fields() {
    static const std::vector<FieldInfo> f{{LS::T, "m2/s2", false}, {LT::sigma_kinetic, "Pa", true}};
    return f;
  }
  // <v'v'>: the covariance of the velocities about the plane fitted to them in the bin.
  static Eigen::Matrix3d residual_covariance(const Density::Sums& a) {
    static const int kSym[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};
    // Local plane fit v = c0 + c1 dr + c2 dz; residual second moments = <v'v'>.
    Eigen::Matrix3d M;
    M << a.w, a.x[0], a.x[1], a.x[0], a.xx[0], a.xx[1], a.x[1], a.xx[1], a.xx[2];
    Eigen::Matrix3d Y;  // rows: regressors 1, dr, dz; columns: components
    for (int k = 0; k < 3; ++k) {
      Y(0, k) = a.v[k];
      Y(1, k) = a.xv[k];
      Y(2, k) = a.xv[3 + k];
    }
    M /= a.w;
    Y /= a.w;
    Eigen::Matrix3d Bc = pinv_sym(M) * Y;
    // Bc goes to memory before cov uses it, as it did before the sets existed: under
    // -ffp-contract=fast the compiler otherwise fuses this code into multiply-adds
    // differently and T changes in the last bit (the refactoring kept every field identical).
    asm volatile("" : : "r"(Bc.data()) : "memory");
    Eigen::Matrix3d vv;
    for (int u = 0; u < 3; ++u)
      for (int v = 0; v < 3; ++v) vv(u, v) = a.vv[kSym[u][v]] / a.w;
    Eigen::Matrix3d cov = vv - Y.transpose() * Bc;
    cov = 0.5 * (cov + cov.transpose());
    for (int u = 0; u < 3; ++u) cov(u, u) = std::max(cov(u, u), 0.0);  // round-off only
    return cov;
  }
  template <class A>
  static void finalize_bin(const BinCtx& c, const A& all, Values& F) {
    const Eigen::Matrix3d cov = residual_covariance(std::get<Density::Sums>(all));
    F.s[LS::T][c.b] = cov.trace() / 3.0;  // Eq. 11
    // Eq. 6, compression positive: rho_p phi <v'v'>.
    const double phi = F.s[LS::phi][c.b];
    Eigen::Matrix3d sk = c.rho * phi * cov;
    for (int u = 0; u < 9; ++u) F.t[LT::sigma_kinetic][9 * c.b + u] = sk(u / 3, u % 3);
  }
  template <class A>
  static bool valid(const ValidCtx&, const A&, size_t q, const Values& F, const Values& SE,
                    const Masks& m) {
    return m.at(LG::density)[q] && finite(F.s.at(LS::T), q) && finite(SE.s.at(LS::T), q);
  }
};

// Contact stress (Eq. 6): -sum F (x) l over the branch pieces in the bin, per volume.
struct Contact : NoSums {
  static constexpr const char* name = LG::contact;
  static const std::vector<FieldInfo>& fields() {
    static const std::vector<FieldInfo> f{{LT::sigma_contact, "Pa", true}};
    return f;
  }
  struct Sums {
    double c[9];  // N m: sum -F_a l_b (local basis) over branch pieces
    double nc;    // -: contacts (branch fractions) in the bin
  };
  static void add_contact(Sums& a, const ContactPiece& p) {
    for (int u = 0; u < 3; ++u)
      for (int v = 0; v < 3; ++v) a.c[3 * u + v] -= p.w * p.f[u] * p.l[v];
    a.nc += p.w;
  }
  template <class A>
  static void finalize_bin(const BinCtx& c, const A& all, Values& F) {
    const Sums& a = std::get<Sums>(all);
    for (int u = 0; u < 9; ++u) F.t[LT::sigma_contact][9 * c.b + u] = a.c[u] / c.V;
  }
  template <class A>
  static bool valid(const ValidCtx&, const A&, size_t q, const Values& F, const Values&,
                    const Masks& m) {
    bool ok = m.at(LG::density)[q];
    for (int u = 0; u < 9; ++u) ok = ok && std::isfinite(F.t.at(LT::sigma_contact)[9 * q + u]);
    return ok;
  }
};

// The total stress and its invariants: kinetic plus contact.
struct Stress : NoSums {
  static constexpr const char* name = LG::stress;
  static const std::vector<FieldInfo>& fields() {
    static const std::vector<FieldInfo> f{
        {LS::P, "Pa", false},        {LS::tau, "Pa", false},
        {LS::sigma_rr, "Pa", false}, {LS::sigma_thetatheta, "Pa", false},
        {LS::sigma_zz, "Pa", false}, {LT::sigma, "Pa", true}};
    return f;
  }
  template <class A>
  static void finalize_bin(const BinCtx& c, const A&, Values& F) {
    Eigen::Matrix3d sk, sc;
    for (int u = 0; u < 9; ++u) {
      sk(u / 3, u % 3) = F.t[LT::sigma_kinetic][9 * c.b + u];
      sc(u / 3, u % 3) = F.t[LT::sigma_contact][9 * c.b + u];
    }
    Eigen::Matrix3d sig = sk + sc;
    const double P = sig.trace() / 3.0;
    Eigen::Matrix3d dev = sig - P * Eigen::Matrix3d::Identity();
    F.s[LS::P][c.b] = P;
    F.s[LS::tau][c.b] = std::sqrt(0.5 * (dev.array() * dev.array()).sum());
    F.s[LS::sigma_rr][c.b] = sig(0, 0);
    F.s[LS::sigma_thetatheta][c.b] = sig(1, 1);
    F.s[LS::sigma_zz][c.b] = sig(2, 2);
    for (int u = 0; u < 9; ++u) F.t[LT::sigma][9 * c.b + u] = sig(u / 3, u % 3);
  }
  template <class A>
  static bool valid(const ValidCtx&, const A&, size_t q, const Values& F, const Values& SE,
                    const Masks& m) {
    bool ok = m.at(LG::kinetic)[q] && m.at(LG::contact)[q];
    for (const auto& f : fields())
      if (!f.tensor) ok = ok && finite(F.s.at(f.name), q);
    return ok && finite(SE.s.at(LS::P), q) && finite(SE.s.at(LS::tau), q);
  }
};

// Strain rate by the pair estimator of Eq. 8, made exact for linear fields: the least-squares
// gradient G = (sum dx dx)^-1 sum dx dv over the pairs of the bin.
struct StrainRate : NoSums {
  static constexpr const char* name = LG::strain_rate;
  static const std::vector<FieldInfo>& fields() {
    static const std::vector<FieldInfo> f{
        {LS::gamma_dot, "1/s", false}, {LS::strain, "-", false}, {LT::D, "1/s", true}};
    return f;
  }
  struct Sums {
    double np;      // -: velocity pairs
    double pxx[6];  // -: sum dx_a dx_b / d^2 over pairs (rr rt rz tt tz zz)
    double pxv[9];  // m/s: sum dx_a dv_b / d over pairs
  };
  static void add_pair(Sums& a, const PairSample& p) {
    const double* s = p.s;
    a.np += 1;
    a.pxx[0] += s[0] * s[0];
    a.pxx[1] += s[0] * s[1];
    a.pxx[2] += s[0] * s[2];
    a.pxx[3] += s[1] * s[1];
    a.pxx[4] += s[1] * s[2];
    a.pxx[5] += s[2] * s[2];
    for (int u = 0; u < 3; ++u)
      for (int v = 0; v < 3; ++v) a.pxv[3 * u + v] += s[u] * p.dv[v];
  }
  template <class A>
  static void finalize_bin(const BinCtx& c, const A& all, Values& F) {
    static const int kSym[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};
    const Sums& a = std::get<Sums>(all);
    if (!(a.np >= 3)) return;
    Eigen::Matrix3d Pxx, Pxv;
    for (int u = 0; u < 3; ++u)
      for (int v = 0; v < 3; ++v) {
        Pxx(u, v) = a.pxx[kSym[u][v]];
        Pxv(u, v) = a.pxv[3 * u + v];
      }
    Eigen::FullPivLU<Eigen::Matrix3d> lu(Pxx);
    if (lu.rank() != 3) return;
    Eigen::Matrix3d G = lu.solve(Pxv) / c.d;  // G_ab = d v_b / d x_a
    Eigen::Matrix3d S = 0.5 * (G + G.transpose());
    Eigen::Matrix3d Dd = S - S.trace() / 3.0 * Eigen::Matrix3d::Identity();
    const double gd = std::sqrt(2.0 * (Dd.array() * Dd.array()).sum());
    F.s[LS::gamma_dot][c.b] = gd;
    for (int u = 0; u < 9; ++u) F.t[LT::D][9 * c.b + u] = Dd(u / 3, u % 3);
    F.s[LS::strain][c.b] = gd * c.window;
  }
  // Valid also needs enough pairs and the accumulated strain of steady shear (strain_min).
  template <class A>
  static bool valid(const ValidCtx& c, const A& all, size_t q, const Values& F, const Values& SE,
                    const Masks& m) {
    const double strain = F.s.at(LS::strain)[q];
    return m.at(LG::density)[q] && std::get<Sums>(all).np >= c.min_samples &&
           (c.strain_min <= 0 ? std::isfinite(strain) : strain > c.strain_min) &&
           finite(F.s.at(LS::gamma_dot), q) && finite(SE.s.at(LS::gamma_dot), q);
  }
};

// The rheology numbers: viscosity eta = tau/gamma_dot (Eq. 13), friction mu = tau/P and
// inertial number I = gamma_dot d/sqrt(P/rho_p).
struct Rheology : NoSums {
  static constexpr const char* name = LG::rheology;
  static const std::vector<FieldInfo>& fields() {
    static const std::vector<FieldInfo> f{
        {LS::eta, "Pa s", false}, {LS::mu, "-", false}, {LS::I, "-", false}};
    return f;
  }
  template <class A>
  static void finalize_bin(const BinCtx& c, const A&, Values& F) {
    const double P = F.s[LS::P][c.b], tau = F.s[LS::tau][c.b], gd = F.s[LS::gamma_dot][c.b];
    Eigen::Matrix3d sig;
    for (int u = 0; u < 9; ++u) sig(u / 3, u % 3) = F.t[LT::sigma][9 * c.b + u];
    // mu and I need P > 0; a P at round-off level of the stresses counts as zero.
    const bool P_pos = P > 1e-9 * sig.norm();
    if (!std::isnan(gd)) {  // the strain rate is defined
      if (gd > 0) F.s[LS::eta][c.b] = tau / gd;
      if (P_pos) F.s[LS::I][c.b] = gd * c.d / std::sqrt(P / c.rho);
    }
    if (P_pos) F.s[LS::mu][c.b] = tau / P;
  }
  template <class A>
  static bool valid(const ValidCtx&, const A&, size_t q, const Values& F, const Values&,
                    const Masks& m) {
    bool ok = m.at(LG::stress)[q] && m.at(LG::strain_rate)[q];
    for (const auto& f : fields()) ok = ok && finite(F.s.at(f.name), q);
    return ok;
  }
};

// --- the composition ------------------------------------------------------------------------

template <class... Sets>
struct FieldSets {
  using Sums = std::tuple<typename Sets::Sums...>;
  static constexpr size_t kSets = sizeof...(Sets);

  static void add_centre(Sums& a) {
    each(a, [](auto set, auto& s) { decltype(set)::type::add_centre(s); });
  }
  static void add_particle(Sums& a, const ParticleSample& p) {
    each(a, [&](auto set, auto& s) { decltype(set)::type::add_particle(s, p); });
  }
  static void add_contact(Sums& a, const ContactPiece& p) {
    each(a, [&](auto set, auto& s) { decltype(set)::type::add_contact(s, p); });
  }
  static void add_pair(Sums& a, const PairSample& p) {
    each(a, [&](auto set, auto& s) { decltype(set)::type::add_pair(s, p); });
  }
  static void add(std::vector<Sums>& dst, const std::vector<Sums>& src) {
    for (size_t b = 0; b < dst.size(); ++b)
      add_all(dst[b], src[b], std::index_sequence_for<Sets...>{});
  }

  // Every field, in set order.
  static std::vector<FieldInfo> fields() {
    std::vector<FieldInfo> out;
    (append(out, Sets::fields()), ...);
    return out;
  }
  static std::vector<const char*> names() { return {Sets::name...}; }
  // The set of each field, by field name.
  static std::map<std::string, std::string> set_of() {
    std::map<std::string, std::string> m;
    (add_names<Sets>(m), ...);
    return m;
  }

  // The fields of one set of sums; V[b]: bin volume times snapshots (m3).
  static Values finalize(const GridShape& g, const std::vector<Sums>& acc,
                         const std::vector<double>& V, double d, double rho, double window) {
    const size_t nb = g.nr * g.nz;
    Values F;
    for (const auto& f : fields())
      (f.tensor ? F.t[f.name] : F.s[f.name]).assign(f.tensor ? 9 * nb : nb, kNaN);
    for (size_t b = 0; b < nb; ++b) {
      if (!(Sets::occupied(acc[b]) && ...)) continue;  // no data
      const BinCtx c{b, V[b], d, rho, window};
      (Sets::finalize_bin(c, acc[b], F), ...);
    }
    (Sets::finalize_grid(g, acc, F), ...);
    return F;
  }

  // Validity of each set; ctx(q) gives the bin's ValidCtx.
  template <class CtxOf>
  static Masks valid(size_t nb, const std::vector<Sums>& total, const Values& F, const Values& SE,
                     const CtxOf& ctx) {
    Masks m;
    (valid_of<Sets>(nb, total, F, SE, ctx, m), ...);
    return m;
  }

 private:
  template <class T>
  struct tag {
    using type = T;
  };
  template <class Fn, size_t... I>
  static void each_impl(Sums& a, Fn&& fn, std::index_sequence<I...>) {
    (fn(tag<std::tuple_element_t<I, std::tuple<Sets...>>>{}, std::get<I>(a)), ...);
  }
  template <class Fn>
  static void each(Sums& a, Fn&& fn) {
    each_impl(a, fn, std::index_sequence_for<Sets...>{});
  }
  template <size_t... I>
  static void add_all(Sums& a, const Sums& b, std::index_sequence<I...>) {
    (add_sums(std::get<I>(a), std::get<I>(b)), ...);
  }
  template <class Set>
  static void add_names(std::map<std::string, std::string>& m) {
    for (const auto& f : Set::fields()) m[f.name] = Set::name;
  }
  static void append(std::vector<FieldInfo>& out, const std::vector<FieldInfo>& f) {
    out.insert(out.end(), f.begin(), f.end());
  }
  template <class Set, class CtxOf>
  static void valid_of(size_t nb, const std::vector<Sums>& total, const Values& F, const Values& SE,
                       const CtxOf& ctx, Masks& m) {
    std::vector<uint8_t> v(nb, 0);
    for (size_t q = 0; q < nb; ++q) v[q] = Set::valid(ctx(q), total[q], q, F, SE, m) ? 1 : 0;
    m[Set::name] = std::move(v);
  }
};

// The fields average writes. Order matters: a set may read the fields of those before it.
using Standard = FieldSets<Density, MeanShear, Kinetic, Contact, Stress, StrainRate, Rheology>;

}  // namespace vc::average::sets
