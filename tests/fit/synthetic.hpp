// Synthetic fields files (schema vanecell.fields/2) for the fit tests: every field follows
// one of the paper's laws with known parameters, plus Gaussian noise of known relative size,
// and the standard errors written are exactly that noise's size. Fields are independent
// datasets, so each fit's inputs follow its own law (the set is not mutually consistent,
// which the fits do not need).
#pragma once
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "closures.hpp"
#include "h5.hpp"
#include "layout.hpp"
#include "profile_solver.hpp"
#include "provenance.hpp"
#include "scene.hpp"

namespace synth {

constexpr double kPi = 3.14159265358979323846;

struct Laws {
  double mu_s = std::tan(20.1 * kPi / 180), dmu = 0.4438, I0 = 0.55;  // Eq. 1
  double c = 1e-4, n = -3.2;                                          // T scaling
  double a = 0.0085, b = 1.367;                                       // viscosity
  double alpha3 = 0.68, b2 = 0.233;                                   // Eq. 33
  double c0 = std::log(0.66), c1 = -7.4, c2 = -21.0;                  // velocity
  double L = 0.522, DT = 4.0;                                         // Eq. 45 at depth Hm
  double noise = 0.02;                                                // relative
  double phi_lo = 0.55, phi_hi = 0.6349;
  bool eq45_T = true;  // T on the Hm row from Eq. 45 (then fit other depths for T scaling)
  /// A of tau/Pm = A (Ri/r)^2 as a function of depth / d.
  double A(double depth) const { return 0.4524 + 0.004 * (depth - 20.0); }
};

inline const std::vector<double>& paper_speeds() {
  static const std::vector<double> v{0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.04};
  return v;
}

/// Writes a fields file for speed index s of ns. nr_bins x nz_bins bins of 2 d from r = 0 and
/// z = 0 (paper-sized: 29 x 19); bins inside the vane are invalid (NaN), as `average` writes.
/// `tweak` may edit the arrays before writing (failure-mode tests).
using Tweak = std::function<void(std::vector<std::vector<double>>& f, std::vector<uint8_t>& valid,
                                 size_t nr, size_t nz)>;
/// `groups` may edit each field group's mask /valid/<group> (initially /fields/valid);
/// `version1` writes a vanecell.fields/1 file (no /valid/<group>).
using GroupTweak = std::function<void(const std::string& group, std::vector<uint8_t>& mask)>;
inline void write_fields(const std::string& path, size_t s, size_t ns, const Laws& L, unsigned seed,
                         const Tweak& tweak = nullptr, const GroupTweak& groups = nullptr,
                         bool version1 = false) {
  vc::Scene sc;
  const double d = sc.particles.d_mean, rho = sc.particles.density, g = sc.run.gravity;
  const double Ri = sc.geometry.Ri * d, Ro = sc.geometry.Ro * d, bed = 39.0 * d;
  const double V = paper_speeds()[s % paper_speeds().size()] * (1.0 + 0.1 * (s / 7));
  const double omega = vc::omega_from_speed(sc, V), Pm = vc::characteristic_pressure(sc);
  const size_t nr = 29, nz = 19;
  std::vector<double> r(nr), z(nz);
  for (size_t i = 0; i < nr; ++i) r[i] = (2.0 * i + 1.0) * d;
  for (size_t j = 0; j < nz; ++j) z[j] = (2.0 * j + 1.0) * d;
  size_t i0 = 0;
  while (r[i0] <= Ri) ++i0;
  vc::closures::ClosureParams cp;
  cp.alpha3 = L.alpha3;
  cp.b2 = L.b2;
  std::mt19937 rng(seed);
  std::normal_distribution<double> N(0.0, 1.0);

  const char* names[] = {"phi",       "v_r",         "v_theta", "v_z", "T", "P",     "tau",
                         "gamma_dot", "gamma_dot_v", "eta",     "mu",  "I", "strain"};
  enum { PHI, VR, VT, VZ, TT, PP, TAU, GD, GDV, ETA, MU, II, STRAIN, NF };
  std::vector<std::vector<double>> F(NF, std::vector<double>(nr * nz, NAN)),
      S(NF, std::vector<double>(nr * nz, NAN));
  std::vector<uint8_t> valid(nr * nz, 0);
  const double vt = omega * Ri;
  // The row fit's FieldsData::row_at_depth picks for depth Hm (same arithmetic, first wins).
  size_t jHm = 0;
  {
    const double zt = bed - sc.geometry.Hm * d;
    for (size_t j = 1; j < nz; ++j)
      if (std::fabs(z[j] - zt) < std::fabs(z[jHm] - zt)) jHm = j;
  }
  for (size_t i = i0; i < nr; ++i)
    for (size_t j = 0; j < nz; ++j) {
      size_t id = i * nz + j, k = i - i0;
      double phi =
          L.phi_lo + (L.phi_hi - L.phi_lo) * (k + 0.37 * double(s) / ns + 0.11 * (j % 3)) / 14.5;
      double P = 0.6 * rho * g * (bed - z[j]);
      double u = (double(s) + (j + 0.5) / nz) / ns;
      double Itip = 0.003 * std::pow(0.25 / 0.003, u);
      double I = k == 0 ? Itip : Itip * std::exp(-0.3 * k);
      double gd = I * std::sqrt(P / rho) / d;
      double T = L.c * std::pow(cp.phi_c - phi, L.n) * (gd * d) * (gd * d);
      double mu = k == 0 ? L.mu_s + L.dmu * I / (L.I0 + I) : vc::closures::muKT_eq33(phi, I, cp);
      double eta = L.a * std::pow(1 - phi / cp.phi_c, -L.b) * P * d / std::sqrt(T);
      double x = (r[i] - Ri) / (Ro - Ri);
      double v = vt * std::exp(L.c0 + x * (L.c1 + x * L.c2));
      double tau = Pm * L.A((bed - z[j]) / d) * (Ri / r[i]) * (Ri / r[i]);
      double vals[NF] = {phi, 0.0, v, 0.0, T, P, tau, gd, gd, eta, mu, I, gd * 10.0};
      for (int q = 0; q < NF; ++q) {
        F[q][id] = vals[q];
        S[q][id] = L.noise * std::fabs(vals[q]) + (vals[q] == 0 ? 1e-6 : 0.0);
      }
      valid[id] = 1;
    }
  if (L.eq45_T) {
    // T(r) on the Hm row from Eq. 45 with the velocity law above (solver of common/).
    vc::profile::ProfileProblem p;
    p.Ri = sc.geometry.Ri;
    p.Ro = sc.geometry.Ro;
    p.d = d;
    p.DT = L.DT;
    p.L = L.L;
    p.vel = {L.c0, L.c1, L.c2, vt};
    p.T_inner = F[TT][i0 * nz + jHm];
    auto sol = vc::profile::solve_eq45(p);
    for (size_t i = i0 + 1; i < nr; ++i) {
      double T = vc::profile::interpolate(sol, r[i] / d);
      F[TT][i * nz + jHm] = T;
      S[TT][i * nz + jHm] = L.noise * T;
    }
  }
  // Noise on the measured quantities (phi and I are the abscissae and stay exact).
  for (int q : {VT, TT, PP, TAU, GD, ETA, MU})
    for (size_t id = 0; id < nr * nz; ++id)
      if (valid[id]) F[q][id] += S[q][id] * N(rng);
  if (tweak) tweak(F, valid, nr, nz);

  auto f = vc::h5::File::create(path);
  vc::write_provenance(f, version1 ? vc::layout::fields::schema_v1 : vc::layout::fields::schema,
                       "synthetic", vc::to_toml(sc));
  namespace A = vc::layout::samples;
  f.set_attr("/", A::attr_speed, V);
  f.set_attr("/", A::attr_omega, omega);
  f.set_attr("/", A::attr_d_mean, d);
  f.set_attr("/", A::attr_rho_p, rho);
  f.set_attr("/", A::attr_gravity, g);
  f.set_attr("/", A::attr_Ri, Ri);
  f.set_attr("/", A::attr_Ro, Ro);
  f.set_attr("/", A::attr_bed_height, bed);
  f.set_attr("/", A::attr_wedge_angle, 2 * kPi);
  f.set_attr("/", A::attr_blades, int64_t{6});
  f.set_attr("/", vc::layout::fields::attr_bin, 2 * d);
  f.set_attr("/", vc::layout::fields::attr_window, 10.0);
  f.set_attr("/", vc::layout::fields::attr_n_snapshots, int64_t{100});
  f.write(vc::layout::fields::grid_r, r);
  f.write(vc::layout::fields::grid_z, z);
  for (int q = 0; q < NF; ++q) {
    f.write(std::string(vc::layout::fields::fields_group) + names[q], F[q], {nr, nz});
    f.write(std::string(vc::layout::fields::stderr_group) + names[q], S[q], {nr, nz});
  }
  f.write(vc::layout::fields::valid, valid, {nr, nz});
  if (version1) return;
  for (const char* g : vc::layout::fields::group_names) {  // every group valid where all are
    std::vector<uint8_t> m = valid;
    if (groups) groups(g, m);
    f.write(std::string(vc::layout::fields::valid_group) + g, m, {nr, nz});
  }
}

/// Fields files of the 7 speeds of the paper's sweep, speed s at stem + "<s>.h5" with noise
/// seed seed0 + s.
struct Sweep {
  std::vector<std::string> files;
  std::string list;  // " file0 file1 ...", as fit's --fields takes them
};
inline Sweep write_sweep(const std::string& stem, const Laws& L, unsigned seed0) {
  Sweep w;
  for (size_t s = 0; s < 7; ++s) {
    w.files.push_back(stem + std::to_string(s) + ".h5");
    write_fields(w.files.back(), s, 7, L, seed0 + s);
    w.list += " " + w.files.back();
  }
  return w;
}

}  // namespace synth
