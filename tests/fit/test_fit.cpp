// Tests of the fit stage: parameter recovery with honest standard errors, the paper's
// numbers, failure modes, bad input files, `fit curves` (black box) and the whole tool on
// synthetic fields files of 7 speeds.
#include <unistd.h>
#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "closures.hpp"
#include "error.hpp"
#include "fit/fields_input.hpp"
#include "fit/fits.hpp"
#include "h5.hpp"
#include "nls.hpp"
#include "profile_solver.hpp"
#include "synthetic.hpp"
#include "tests/support/tool_run.hpp"

using namespace vc::fit;
using Catch::Matchers::Contains;
using vc::NlsProblem;  // the least-squares core (common/nls.hpp)
using vc::solve_nls;
namespace C = vc::closures;

namespace {

const double kPi = 3.14159265358979323846;

std::string tmpname(const std::string& stem) { return vc::testing::tmp_path("fit", stem); }

using Run = vc::testing::Result;
using vc::testing::exists;
Run run_fit(const std::string& args) { return vc::testing::run_tool("fit", args); }

std::vector<double> linspace(double a, double b, int n) {
  std::vector<double> v(n);
  for (int i = 0; i < n; ++i) v[i] = a + (b - a) * i / (n - 1);
  return v;
}

/// Repeated noise draws of one fit: the first draw within 2 SE of the truth for every
/// parameter, >= 85 % of all draws within 2 SE (95 % expected), and the mean SE within 30 % of
/// the scatter of the estimates over the draws.
template <class Fit>
void check_recovery(const std::vector<double>& truth, int draws, Fit fit) {
  const size_t p = truth.size();
  std::vector<std::vector<double>> est(p), se(p);
  std::mt19937 rng(12345);
  for (int k = 0; k < draws; ++k) {
    FitResult r = fit(rng);
    REQUIRE(r.value.size() >= p);
    for (size_t q = 0; q < p; ++q) {
      est[q].push_back(r.value[q]);
      se[q].push_back(r.se[q]);
      if (k == 0) {
        INFO(r.fit << " " << r.names[q] << " = " << r.value[q] << " +- " << r.se[q] << ", truth "
                   << truth[q]);
        CHECK(std::fabs(r.value[q] - truth[q]) < 2 * r.se[q]);
      }
    }
  }
  for (size_t q = 0; q < p; ++q) {
    double m = 0, s2 = 0, mse = 0;
    int within = 0;
    for (int k = 0; k < draws; ++k) {
      m += est[q][k] / draws;
      mse += se[q][k] / draws;
      if (std::fabs(est[q][k] - truth[q]) < 2 * se[q][k]) ++within;
    }
    for (int k = 0; k < draws; ++k) s2 += (est[q][k] - m) * (est[q][k] - m);
    double sd = std::sqrt(s2 / (draws - 1));
    INFO("parameter " << q << ": mean " << m << " truth " << truth[q] << " scatter " << sd
                      << " mean SE " << mse << " within 2 SE " << within << "/" << draws);
    CHECK(within >= 0.85 * draws);
    CHECK(mse / sd == Approx(1.0).margin(0.3));
  }
}

/// y_i = truth_i (1 + rel N) with sigma_i = rel truth_i.
// Eq. 33 on a grid: nphi solid fractions in [phi_lo, phi_hi], nI inertial numbers from 0.003
// to I_max (log-spaced) at each.
void muKT_grid(const C::ClosureParams& cp, double phi_lo, double phi_hi, int nphi, int nI,
               double I_max, std::vector<double>& phi, std::vector<double>& I,
               std::vector<double>& t) {
  for (double p : linspace(phi_lo, phi_hi, nphi))
    for (int k = 0; k < nI; ++k) {
      phi.push_back(p);
      I.push_back(0.003 * std::pow(I_max / 0.003, k / double(nI - 1)));
      t.push_back(C::muKT_eq33(p, I.back(), cp));
    }
}

void noisy(std::mt19937& rng, const std::vector<double>& t, double rel, std::vector<double>& y,
           std::vector<double>& s) {
  std::normal_distribution<double> N(0, 1);
  y.resize(t.size());
  s.resize(t.size());
  for (size_t i = 0; i < t.size(); ++i) {
    s[i] = rel * std::fabs(t[i]);
    y[i] = t[i] + s[i] * N(rng);
  }
}

std::map<std::string, std::vector<std::string>> read_tsv(const std::string& path) {
  std::map<std::string, std::vector<std::string>> m;
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> c;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, '\t')) c.push_back(x);
    if (line.back() == '\t') c.push_back("");
    m[c[0] + " " + c[1]] = c;
  }
  return m;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
TEST_CASE("recovery: stress A/r^2", "[physics][fit][recovery]") {
  auto x = linspace(1.05, 2.05, 15);
  std::vector<double> t;
  for (double r : x) t.push_back(0.4928 / (r * r));
  check_recovery({0.4928}, 100, [&](std::mt19937& rng) {
    std::vector<double> y, s;
    noisy(rng, t, 0.02, y, s);
    return fit_stress(x, y, s);
  });
}

TEST_CASE("recovery: velocity profile and model comparison", "[physics][fit][recovery]") {
  // Fig. 3 of the paper: exp(2.215 - 9.054 x - 38.6 x^2) shape, slip 0.66 at the tip.
  auto x = linspace(0.0167, 0.95, 15);
  const double c0 = std::log(0.66), c1 = -7.4, c2 = -21.0;
  std::vector<double> t;
  for (double v : x) t.push_back(std::exp(c0 + c1 * v + c2 * v * v));
  check_recovery({c0, c1, c2}, 100, [&](std::mt19937& rng) {
    std::vector<double> y, s;
    noisy(rng, t, 0.03, y, s);
    return fit_velocity(x, y, s);
  });
  std::mt19937 rng(7);
  std::vector<double> y, s;
  noisy(rng, t, 0.03, y, s);
  FitResult r = fit_velocity(x, y, s);
  std::map<std::string, double> d;
  for (auto& row : r.derived) d[row.parameter] = row.value;
  CHECK(d["gaussian_better"] == 1.0);  // the data are Gaussian: strongly preferred
  CHECK(d["dAIC_exp_minus_gauss"] > 100);
  CHECK(d["F_test_p"] < 1e-6);
  CHECK(d["slip"] == Approx(0.66).epsilon(0.05));
  // Pure exponential data: the extra term does not pay (F test not significant).
  std::vector<double> te;
  for (double v : x) te.push_back(std::exp(c0 - 9.0 * v));
  noisy(rng, te, 0.03, y, s);
  FitResult re = fit_velocity(x, y, s);
  for (auto& row : re.derived) d[row.parameter] = row.value;
  CHECK(d["F_test_p"] > 0.001);
  CHECK(std::fabs(re.value[2]) < 3 * re.se[2]);
}

TEST_CASE("fit and solve_profile get the same velocity coefficients for the same bins",
          "[fit][velocity]") {
  // fit reports v_theta/(Omega Ri) = exp(c0 + c1 x + c2 x^2) (closures.h5 /velocity) and
  // solve_profile takes the same profile from DEM bins (r/d, v_theta in m/s) as Eq. 45's
  // shear source: one fit (common/velocity_profile) behind both. vref is a power of two and
  // x is formed as solve_profile forms it, so both see the very same numbers and must agree
  // to the last bit.
  const double Ri = 8.0, Ro = 18.0, vref = 0.125;  // / d, / d, m/s
  const double c0 = std::log(0.66), c1 = -7.4, c2 = -21.0;
  std::mt19937 rng(11);
  for (int n : {3, 5, 15}) {
    std::vector<double> r, x, t;
    for (int k = 0; k < n; ++k) {
      r.push_back(Ri + (k + 0.5) * (Ro - Ri) / n);
      x.push_back((r.back() - Ri) / (Ro - Ri));
      t.push_back(std::exp(c0 + c1 * x.back() + c2 * x.back() * x.back()));
    }
    std::vector<double> u, s;
    noisy(rng, t, 0.03, u, s);
    std::vector<double> v(n), err(n);
    for (int k = 0; k < n; ++k) {
      v[k] = u[k] * vref;
      err[k] = s[k] * vref;
    }
    INFO(n << " bins");
    const vc::profile::VelocityCoeffs sp =
        vc::profile::velocity_coeffs_from_dem(r, v, err, Ri, Ro, vref);
    CHECK(sp.vref == vref);
    if (n == 3) {
      // 3 bins: a shear source for solve_profile (the curve through them), too few for a
      // reported fit with error bars.
      CHECK_THROWS_WITH(fit_velocity(x, u, s), Contains("velocity") && Contains("too few"));
      for (int k = 0; k < n; ++k)
        CHECK(vref * std::exp(sp.c0 + x[k] * (sp.c1 + x[k] * sp.c2)) == Approx(v[k]).epsilon(1e-9));
      continue;
    }
    const FitResult f = fit_velocity(x, u, s);
    REQUIRE(f.value.size() == 3);
    CHECK(f.value[0] == sp.c0);
    CHECK(f.value[1] == sp.c1);
    CHECK(f.value[2] == sp.c2);
  }
}

TEST_CASE("recovery and the paper's numbers: mu(I) (Eq. 1)", "[physics][fit][recovery][paper]") {
  const double mus = std::tan(20.1 * kPi / 180);
  std::vector<double> I;
  for (int k = 0; k < 60; ++k) I.push_back(0.003 * std::pow(0.25 / 0.003, k / 59.0));
  std::vector<double> t;
  for (double v : I) t.push_back(C::mu_I(v, mus, 0.4438, 0.55));
  check_recovery({mus, 0.4438, 0.55}, 100, [&](std::mt19937& rng) {
    std::vector<double> y, s;
    noisy(rng, t, 0.01, y, s);
    return fit_mu_I(I, y, s);
  });
  // Noise-free data give the paper's numbers back to fit precision.
  std::vector<double> s(t.size(), 1e-4);
  FitResult r = fit_mu_I(I, t, s);
  CHECK(r.value[0] == Approx(mus).epsilon(1e-6));
  CHECK(r.derived[0].value == Approx(20.1).epsilon(1e-6));  // mu_s in degrees
  CHECK(r.value[1] == Approx(0.4438).epsilon(1e-6));
  CHECK(r.value[2] == Approx(0.55).epsilon(1e-6));
}

TEST_CASE("recovery and the paper's numbers: T scaling", "[physics][fit][recovery][paper]") {
  auto phi = linspace(0.592, 0.635, 40);
  std::vector<double> t;
  for (double p : phi) t.push_back(1e-4 * std::pow(0.64 - p, -3.2));
  check_recovery({1e-4, -3.2}, 100, [&](std::mt19937& rng) {
    std::vector<double> y, s;
    noisy(rng, t, 0.05, y, s);
    return fit_T_scaling(phi, y, s, 0.64);
  });
  FitResult r = fit_T_scaling(phi, t, std::vector<double>(t.size(), 1.0), 0.64);
  CHECK(r.value[0] == Approx(1e-4).epsilon(1e-6));
  CHECK(r.value[1] == Approx(-3.2).epsilon(1e-6));
}

TEST_CASE("recovery and the paper's numbers: viscosity a, b", "[physics][fit][recovery][paper]") {
  auto phi = linspace(0.58, 0.635, 40);
  std::vector<double> t;
  for (double p : phi) t.push_back(0.0085 * std::pow(1 - p / 0.64, -1.367));
  check_recovery({0.0085, 1.367}, 100, [&](std::mt19937& rng) {
    std::vector<double> y, s;
    noisy(rng, t, 0.05, y, s);
    return fit_viscosity(phi, y, s, 0.64);
  });
  FitResult r = fit_viscosity(phi, t, std::vector<double>(t.size(), 0.01), 0.64);
  CHECK(r.value[0] == Approx(0.0085).epsilon(1e-6));
  CHECK(r.value[1] == Approx(1.367).epsilon(1e-6));
}

TEST_CASE("recovery and the paper's numbers: mu_KT alpha3, b2 (Eq. 33)",
          "[physics][fit][recovery][paper]") {
  C::ClosureParams cp;  // alpha3 0.68, b2 0.233, alpha1 0.58
  std::vector<double> phi, I, t;
  muKT_grid(cp, 0.55, 0.635, 10, 8, 0.2, phi, I, t);
  check_recovery({0.68, 0.233}, 100, [&](std::mt19937& rng) {
    std::vector<double> y, s;
    noisy(rng, t, 0.01, y, s);
    return fit_muKT(phi, I, y, s, cp, false);
  });
  FitResult r = fit_muKT(phi, I, t, std::vector<double>(t.size(), 1e-3), cp, false);
  CHECK(r.value[0] == Approx(0.68).epsilon(1e-6));
  CHECK(r.value[1] == Approx(0.233).epsilon(1e-6));
  // alpha1 fitted together: recovered from exact data.
  C::ClosureParams start = cp;
  start.alpha1 = 0.4;
  FitResult r3 = fit_muKT(phi, I, t, std::vector<double>(t.size(), 1e-3), start, true);
  CHECK(r3.value[2] == Approx(0.58).epsilon(1e-4));
}

TEST_CASE("mu_KT with H of Eq. 33 from g0_MA: recovered with that choice, not with g0_CSM",
          "[physics][fit][recovery]") {
  // The paper's text computes H of Eq. 33 with g0 of Eq. 34; its numbers follow from the
  // printed Ma-Ahmadi g0 (docs/dense-regime.md). `fit --muKT-H-g0 ma` fits that law.
  C::ClosureParams cp;
  std::vector<double> phi, I, t;
  for (double p : linspace(0.55, 0.635, 10))
    for (int k = 0; k < 8; ++k) {
      phi.push_back(p);
      I.push_back(0.003 * std::pow(0.2 / 0.003, k / 7.0));
      t.push_back(C::muKT_eq33(p, I.back(), cp, C::g0_MA, C::g0_MA));
    }
  const std::vector<double> s(t.size(), 1e-3);
  FitResult ma = fit_muKT(phi, I, t, s, cp, false, C::g0_MA);
  CHECK(ma.value[0] == Approx(0.68).epsilon(1e-6));
  CHECK(ma.value[1] == Approx(0.233).epsilon(1e-6));
  // the same points read with g0_CSM: the I term is 10-1000x smaller there (0.0002-0.04
  // against 0.45-0.52), so the dense term must absorb it and the fit is far from the law
  FitResult csm = fit_muKT(phi, I, t, s, cp, false, C::g0_CSM);
  CHECK(csm.chi2_red > 100.0);
}

TEST_CASE("mu_KT over one cell's narrow phi range: alpha3 and b2 degenerate, the pivot holds",
          "[physics][fit][recovery]") {
  // The small cell's points span phi ~0.60-0.625 (make demo). There, noise moves alpha3 and
  // b2 along their valley (correlation > 0.95), while the dense term at the fit's pivot,
  // mu1 = alpha3 (phi_c - phi*)^b2, is recovered with the error it reports.
  C::ClosureParams cp;
  std::vector<double> phi, I, t;
  muKT_grid(cp, 0.60, 0.625, 8, 4, 0.03, phi, I, t);
  auto derived = [](const FitResult& r, const std::string& name) {
    for (const Row& d : r.derived)
      if (d.parameter == name) return d;
    FAIL("no derived row " << name);
    return Row{};
  };
  std::mt19937 rng(2468);
  const int draws = 200;
  std::vector<double> a3, mu1, mu1_se, pull;
  for (int k = 0; k < draws; ++k) {
    std::vector<double> y, s;
    noisy(rng, t, 0.01, y, s);
    FitResult r = fit_muKT(phi, I, y, s, cp, false);
    CHECK(derived(r, "corr_alpha3_b2").value > 0.95);
    const double ph = derived(r, "phi_pivot").value;
    CHECK(ph >= 0.60);
    CHECK(ph <= 0.625);
    const Row m = derived(r, "mu1_pivot");
    CHECK(m.value == Approx(r.value[0] * std::pow(cp.phi_c - ph, r.value[1])).epsilon(1e-12));
    a3.push_back(r.value[0]);
    mu1.push_back(m.value);
    mu1_se.push_back(m.stderr_);
    pull.push_back((m.value - cp.alpha3 * std::pow(cp.phi_c - ph, cp.b2)) / m.stderr_);
  }
  auto mean = [](const std::vector<double>& v) {
    return std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  };
  auto sd = [&](const std::vector<double>& v) {
    const double m = mean(v);
    double s2 = 0;
    for (double x : v) s2 += (x - m) * (x - m);
    return std::sqrt(s2 / (v.size() - 1));
  };
  // relative scatter: mu1 several times steadier than alpha3
  CHECK(sd(mu1) / mean(mu1) < sd(a3) / mean(a3) / 3);
  // the reported error is the realised one: pulls of unit spread (200 draws: sd of an sd
  // ~5 %, bounds at ~4 of it) and no bias beyond 3 / sqrt(draws)
  CHECK(sd(pull) > 0.8);
  CHECK(sd(pull) < 1.2);
  CHECK(std::fabs(mean(pull)) < 3.0 / std::sqrt(double(draws)));
}

TEST_CASE("recovery: correlation length (Eqs. 41, 43)", "[physics][fit][recovery]") {
  C::ClosureParams cp;
  auto phi = linspace(0.59, 0.635, 30);
  std::vector<double> t;
  for (double p : phi) t.push_back(C::correlation_length(p, cp));
  check_recovery({std::sqrt(0.19), 0.5}, 100, [&](std::mt19937& rng) {
    std::vector<double> y, s;
    noisy(rng, t, 0.05, y, s);
    return fit_correlation_length(phi, y, s, cp);
  });
}

TEST_CASE("D_T from Savage's k/eta over the dense range is about 4", "[physics][fit]") {
  C::ClosureParams cp;
  FitResult r = diffusion_DT(linspace(0.49, 0.636, 50), cp);
  CHECK(r.value[0] == Approx(4.0).margin(0.1));  // paper section 6.3: D_T = 4, little variation
  CHECK(r.derived[0].value < 0.05);              // spread
}

// ---------------------------------------------------------------------------------------------
TEST_CASE("each fit takes the bins of the field groups it reads; version 1 files", "[fit][valid]") {
  // B: no strain rate anywhere (as bins of 1 d give). The profile fits (stress, velocity, L~
  // of Eq. 45) read no strain rate and must give A's numbers; the rheology fits have no
  // point. C: the same data as a version 1 file: /fields/valid stands for every group.
  synth::Laws L;
  std::vector<FieldsData> A, B, C;
  for (size_t s = 0; s < 3; ++s) {
    const std::string a = tmpname("grp_a.h5"), b = tmpname("grp_b.h5"), c = tmpname("grp_c.h5");
    synth::write_fields(a, s, 3, L, 40 + s);
    synth::write_fields(b, s, 3, L, 40 + s, nullptr,
                        [](const std::string& g, std::vector<uint8_t>& m) {
                          if (g == vc::layout::fields::group::strain_rate ||
                              g == vc::layout::fields::group::rheology)
                            std::fill(m.begin(), m.end(), 0);
                        });
    synth::write_fields(c, s, 3, L, 40 + s, nullptr, nullptr, true);
    A.push_back(read_fields(a));
    B.push_back(read_fields(b));
    C.push_back(read_fields(c));
    for (auto p : {a, b, c}) std::remove(p.c_str());
  }
  FitOptions opt;
  opt.skip_failed = true;
  opt.depths = {20, 30};
  const auto ra = fits_from_fields(A, opt), rb = fits_from_fields(B, opt),
             rc = fits_from_fields(C, opt);
  REQUIRE(ra.size() == rb.size());
  REQUIRE(ra.size() == rc.size());
  for (size_t k = 0; k < ra.size(); ++k) {
    INFO(ra[k].group);
    CHECK(ra[k].state == "ok");
    CHECK(rc[k].state == "ok");
    CHECK(rc[k].value == ra[k].value);
    const bool profile =
        ra[k].fit == "stress" || ra[k].fit == "velocity" || ra[k].fit == "temperature";
    CHECK(rb[k].state == (profile ? "ok" : "failed"));
    if (profile) CHECK(rb[k].value == ra[k].value);
  }
}

TEST_CASE("mu_KT fits the dense region only; the bins below it are counted", "[fit][valid]") {
  // Bins at the free surface are partly above the bed: a low phi and a mu that is no dense
  // term's. B: the bins below 0.9 phi_c given mu = 0.15. The fit over the dense region must
  // not see them; with the bound off, it does.
  synth::Laws L;
  std::vector<FieldsData> A;
  for (size_t s = 0; s < 3; ++s) {
    const std::string a = tmpname("dense_a.h5");
    synth::write_fields(a, s, 3, L, 40 + s);
    A.push_back(read_fields(a));
    std::remove(a.c_str());
  }
  const double phimin = 0.9 * C::ClosureParams{}.phi_c;
  std::vector<FieldsData> B = A;
  int weak = 0;
  for (FieldsData& F : B)
    for (size_t id = 0; id < F.phi.size(); ++id)
      if (F.phi[id] > 0 && F.phi[id] <= phimin) {
        F.mu[id] = 0.15;
        ++weak;
      }
  REQUIRE(weak > 0);
  auto muKT = [](const std::vector<FieldsData>& F, double frac) {
    FitOptions o;
    o.skip_failed = true;
    o.depths = {20, 30};
    o.muKT_phi_min_frac = frac;
    for (FitResult& r : fits_from_fields(F, o))
      if (r.fit == "mu_KT") return r;
    FAIL("no mu_KT fit");
    return FitResult{};
  };
  auto attr = [](const FitResult& r, const std::string& k) {
    for (const auto& [name, v] : r.attrs)
      if (name == k) return v;
    FAIL("no attribute " << k);
    return 0.0;
  };
  const FitResult a = muKT(A, 0.9), b = muKT(B, 0.9), off = muKT(B, 0.0);
  REQUIRE(a.state == "ok");
  REQUIRE(b.state == "ok");
  REQUIRE(off.state == "ok");
  CHECK(attr(a, "phi_min") == Approx(phimin));
  CHECK(attr(a, "excluded_phi_le_phi_min") > 0);
  CHECK(attr(b, "excluded_phi_le_phi_min") == attr(a, "excluded_phi_le_phi_min"));
  CHECK(b.value == a.value);
  CHECK(b.n_points == a.n_points);
  // Eq. 33 (the synthetic laws: alpha3 0.68, b2 0.233) within 3 SE of the dense points' fit
  CHECK(std::fabs(a.value[0] - L.alpha3) < 3 * a.se[0]);
  CHECK(std::fabs(a.value[1] - L.b2) < 3 * a.se[1]);
  // the bound off: the weak points join and the law no longer follows the points
  CHECK(off.n_points == a.n_points + int(attr(a, "excluded_phi_le_phi_min")));
  CHECK(off.chi2_red > 5 * std::max(a.chi2_red, 1.0));
}

TEST_CASE("the velocity profile ends at its first bin with v_theta <= 0", "[fit][valid]") {
  // Far from the vane the creeping flow is noise about zero, and the fits take log v: a bin
  // whose mean is <= 0 made the whole depth fail (the paper wedge, V = 0.01, 25 d). The
  // profile now stops there, and says how many valid bins it left out.
  synth::Laws L;
  const std::string a = tmpname("cut.h5");
  synth::write_fields(a, 1, 3, L, 41);
  FieldsData F = read_fields(a);
  std::remove(a.c_str());
  const size_t j = F.row_at_depth(20), i0 = F.tip_column();
  std::vector<double> x0, u0, s0;
  size_t cut0 = 99;
  F.velocity_profile(j, x0, u0, s0, &cut0);
  CHECK(cut0 == 0);
  REQUIRE(x0.size() > 10);
  F.v_theta[F.idx(i0 + 8, j)] = -1e-6;  // the ninth bin from the tip
  std::vector<double> x, u, s;
  size_t cut = 0;
  F.velocity_profile(j, x, u, s, &cut);
  CHECK(x.size() == 8);
  CHECK(cut == x0.size() - 8);  // that bin and every valid bin beyond it
  for (size_t k = 0; k < x.size(); ++k) CHECK(x[k] == x0[k]);
  const FitResult r = fit_velocity(x, u, s);  // fits; with the bin kept it threw
  CHECK(r.value.size() == 3);
  CHECK_THROWS_WITH(fit_velocity(
                        x0,
                        [&] {
                          auto v = u0;
                          v[8] = -1e-6 / (F.omega * F.Ri);
                          return v;
                        }(),
                        s0),
                    Contains("under a logarithm"));
}

TEST_CASE("failure modes give errors naming the fit", "[unit][fit][errors]") {
  std::vector<double> one{1.2}, y1{0.3}, s1{0.01};
  CHECK_THROWS_WITH(fit_stress(one, y1, s1), Contains("stress") && Contains("too few points"));
  std::vector<double> same(10, 0.6), y(10, 1.0), s(10, 0.1);
  CHECK_THROWS_WITH(fit_T_scaling(same, y, s, 0.64),
                    Contains("T_scaling") && Contains("no spread"));
  auto phi = linspace(0.59, 0.63, 10);
  auto yneg = y;
  yneg[3] = -0.1;
  CHECK_THROWS_WITH(fit_T_scaling(phi, yneg, s, 0.64),
                    Contains("T_scaling") && Contains("non-positive") && Contains("logarithm"));
  CHECK_THROWS_WITH(fit_viscosity(phi, yneg, s, 0.64),
                    Contains("viscosity") && Contains("logarithm"));
  auto ynan = y;
  ynan[2] = NAN;
  CHECK_THROWS_WITH(fit_viscosity(phi, ynan, s, 0.64),
                    Contains("viscosity") && Contains("non-finite"));
  auto szero = s;
  szero[1] = 0.0;
  CHECK_THROWS_WITH(fit_viscosity(phi, y, szero, 0.64), Contains("standard error"));
  auto phic = phi;
  phic[0] = 0.64;
  CHECK_THROWS_WITH(fit_T_scaling(phic, y, s, 0.64), Contains("phi_c - phi"));
  std::vector<double> I{0.01, 0.02}, mu{0.4, 0.41}, sm{0.01, 0.01};
  CHECK_THROWS_WITH(fit_mu_I(I, mu, sm), Contains("mu_I") && Contains("too few points"));
  CHECK_THROWS_WITH(fit_velocity(phi, yneg, s), Contains("velocity") && Contains("logarithm"));
  CHECK_THROWS_WITH(diffusion_DT({0.5}, C::ClosureParams{}),
                    Contains("diffusion") && Contains("too few"));
  // No convergence: a hard problem with a budget of one iteration.
  auto x = linspace(0.0, 1.0, 20);
  NlsProblem pr{"demo", {"k"}, {50.0},
                {},     {},    [&](size_t i, const double* p) { return std::exp(-p[0] * x[i]); }};
  for (double v : x) {
    pr.y.push_back(std::exp(-0.3 * v));
    pr.sigma.push_back(1e-3);
  }
  pr.max_iter = 1;
  CHECK_THROWS_WITH(solve_nls(pr), Contains("demo") && Contains("no convergence"));
  // Unidentifiable parameters (the model ignores one): singular.
  NlsProblem ps{"degenerate",
                {"a", "b"},
                {1.0, 1.0},
                std::vector<double>(20, 1.0),
                std::vector<double>(20, 0.1),
                [&](size_t, const double* p) { return p[0]; }};
  CHECK_THROWS_WITH(solve_nls(ps), Contains("degenerate") && Contains("not determined"));
}

// ---------------------------------------------------------------------------------------------
TEST_CASE("fit curves: columns and values (black box)", "[blackbox][fit]") {
  const std::string out = tmpname("curves.tsv");
  Run r = run_fit("curves --phi-min 0.3 --phi-max 0.6 --n 4 --tsv " + out);
  REQUIRE(r.code == 0);
  std::ifstream f(out);
  std::string header, row;
  std::getline(f, header);
  CHECK(header ==
        "phi\tg0_MA\tg0_CS\tg0_CSM\tf\tH\tJ\tK\tH_CSM\tmuKT_dense\tmuKT_slope\t"
        "k_over_eta\tL_over_d\te_eff");
  std::getline(f, row);
  std::vector<double> v;
  std::stringstream ss(row);
  std::string c;
  while (std::getline(ss, c, '\t')) v.push_back(std::stod(c));
  REQUIRE(v.size() == 14);
  // The hand-computed values of tests/common/test_closures.cpp at phi = 0.3.
  const double want[] = {0.3,         3.951780923, 2.741434880,  3.806243209, 9.356198882,
                         1.580377019, 1.615494030, 0.8668504526, 1.533222800, 0.5288633850,
                         1.032857707, 4.551902554, 0.7475450016, 0.6353565092};
  for (int k = 0; k < 14; ++k) CHECK(v[k] == Approx(want[k]).epsilon(1e-8));
  int n = 1;
  while (std::getline(f, row)) ++n;
  CHECK(n == 4);
  // Overrides: --e 1 gives K = 0 and --alpha3 scales muKT_dense.
  r = run_fit("curves --phi-min 0.3 --phi-max 0.6 --n 2 --e 1 --mu_p 0 --alpha3 1.36 --tsv " + out);
  REQUIRE(r.code == 0);
  std::ifstream f2(out);
  std::getline(f2, header);
  std::getline(f2, row);
  v.clear();
  std::stringstream s2(row);
  while (std::getline(s2, c, '\t')) v.push_back(std::stod(c));
  CHECK(v[7] == 0.0);
  CHECK(v[9] == Approx(2 * 0.5288633850).epsilon(1e-8));
  CHECK(v[13] == 1.0);
  // Literature set: the true Ma-Ahmadi g0.
  r = run_fit("curves --phi-min 0.3 --phi-max 0.6 --n 2 --closure-set literature --tsv " + out);
  REQUIRE(r.code == 0);
  std::ifstream f3(out);
  std::getline(f3, header);
  std::getline(f3, row);
  CHECK(std::stod(row.substr(row.find('\t') + 1)) == Approx(2.456662236).epsilon(1e-8));
  std::remove(out.c_str());
  // phi_max >= phi_c: a domain error, one line, no file.
  r = run_fit("curves --phi-min 0.3 --phi-max 0.64 --n 4 --tsv " + out);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("fit: error:") && Contains("phi_c"));
  CHECK(!exists(out));
  r = run_fit("curves --phi-min 0.3 --phi-max 0.6 --n 4 --e 1.5 --tsv " + out);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("e = 1.5"));
}

// ---------------------------------------------------------------------------------------------
TEST_CASE("whole tool on 7 synthetic speeds recovers the paper's numbers",
          "[blackbox][fit][paper]") {
  synth::Laws L;
  const synth::Sweep sweep = synth::write_sweep(tmpname("fields_"), L, 100);
  const std::string out = tmpname("closures.h5"), tsv = tmpname("closures.tsv");
  auto t0 = std::chrono::steady_clock::now();
  // Depth 25 d (= Hm) carries the Eq. 45 temperature profile, so T scaling uses 20 and 30.
  Run r = run_fit("--fields" + sweep.list + " --out " + out + " --tsv " + tsv + " --depths 20,30");
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  WARN("fit of 7 speeds, 29 x 19 bins each: " << secs << " s");
  INFO(r.err);
  REQUIRE(r.code == 0);
  auto m = read_tsv(tsv);
  auto val = [&](const std::string& k) {
    REQUIRE(m.count(k));
    return std::stod(m[k][2]);
  };
  auto se = [&](const std::string& k) {
    REQUIRE(m.count(k));
    return std::stod(m[k][3]);
  };
  // Within 2.5 SE (several parameters are checked at once), and a useful SE.
  auto near = [&](const std::string& k, double truth, double max_rel_se = 0.1) {
    INFO(k << " = " << val(k) << " +- " << se(k) << " truth " << truth);
    CHECK(std::fabs(val(k) - truth) < 2.5 * se(k));
    CHECK(se(k) < max_rel_se * std::fabs(truth));
  };
  near("mu_I mu_s", std::tan(20.1 * kPi / 180));
  // I0 = 0.55 lies beyond the data's I <= 0.25 (as in the paper): dmu and I0 are correlated
  // and only loosely determined by 2 % noise on mu.
  near("mu_I dmu", 0.4438, 0.3);
  near("mu_I I0", 0.55, 0.4);
  near("T_scaling c", 1e-4);
  near("T_scaling n", -3.2);
  near("viscosity a", 0.0085);
  near("viscosity b", 1.367);
  near("mu_KT alpha3", 0.68);
  near("mu_KT b2", 0.233);
  near("temperature L_tilde", 0.522);
  near("stress A_over_Ri2[V=0.005,depth=20]", L.A(20));
  near("velocity c1[V=0.005,depth=30]", L.c1);
  near("velocity slip[V=0.04,depth=20]", 0.66);
  // shear-band width: c1 x + c2 x^2 = ln 0.01 at x = 0.32415 of the 30 d gap (9.724 d)
  near("velocity band_width_d[V=0.04,depth=20]", 9.724, 0.05);
  CHECK(val("velocity gaussian_better[V=0.04,depth=20]") == 1.0);
  CHECK(std::stoi(m["mu_I mu_s"][4]) == 7 * 14);  // tip layer, z >= 10 d: 14 rows x 7 speeds
  CHECK(val("diffusion DT") == Approx(4.0).margin(0.15));
  CHECK(val("mu_I chi2_red") == Approx(1.0).margin(0.5));
  // closures.h5: schema, provenance, groups with covariance and points.
  auto f = vc::h5::File::open(out);
  CHECK(f.attr_string("/", "schema") == "vanecell.closures/1");
  CHECK(f.attr_string("/", "writer").rfind("fit ", 0) == 0);
  CHECK(f.attr_string("/", "scene").find("[geometry]") != std::string::npos);
  CHECK(f.attr_string("/mu_I", "state") == "ok");
  CHECK(f.attr_string("/mu_I", "parameters") == "mu_s,dmu,I0");
  CHECK(f.attr_doubles("/mu_I", "covariance").size() == 9);
  CHECK(f.attr_int("/mu_I", "n_points") == 98);
  CHECK(f.read<double>("/mu_I/I").size() == 98);
  CHECK(f.attr_double("/viscosity", "residual") > 0);
  CHECK(f.attr_string("/velocity/V0.005_depth20", "better_model") == "gaussian");
  CHECK(f.exists("/temperature/V0.005_depth25/T_model"));
  for (auto& p : sweep.files) std::remove(p.c_str());
  std::remove(out.c_str());
  std::remove(tsv.c_str());
}

TEST_CASE("a failing fit stops the tool unless --skip-failed", "[blackbox][fit][errors]") {
  synth::Laws L;
  L.phi_lo = 0.50;
  L.phi_hi = 0.585;  // nothing above 0.59: T scaling and correlation length have no points
  const std::string fin = tmpname("dilute.h5"), out = tmpname("c.h5"), tsv = tmpname("c.tsv");
  // the slowest and fastest speeds beside the middle one: one speed spans too narrow a range
  // of I to determine mu(I) (fit refuses its optimum, dmu < 0), three determine it
  const std::string slow = tmpname("dilute_slow.h5"), fast = tmpname("dilute_fast.h5");
  synth::write_fields(slow, 0, 7, L, 6);
  synth::write_fields(fast, 6, 7, L, 7);
  synth::write_fields(fin, 3, 7, L, 5);
  const std::string others = " --fields " + slow + " --fields " + fast;
  Run r = run_fit("--fields " + fin + others + " --out " + out + " --depths 20,30");
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("fit: error: T_scaling: too few points"));
  CHECK(!exists(out));
  r = run_fit("--fields " + fin + others + " --out " + out + " --tsv " + tsv +
              " --depths 20,30 --skip-failed");
  CHECK(r.code == 0);
  CHECK_THAT(r.err, Contains("warning: failed: T_scaling"));
  auto f = vc::h5::File::open(out);
  CHECK(f.attr_string("/T_scaling", "state") == "failed");
  CHECK_THAT(f.attr_string("/T_scaling", "message"), Contains("too few points"));
  CHECK(f.attr_string("/mu_I", "state") == "ok");
  auto m = read_tsv(tsv);
  CHECK(m.count("mu_I mu_s") == 1);
  CHECK(m.count("T_scaling c") == 0);
  std::ifstream t(tsv);
  std::stringstream ss;
  ss << t.rdbuf();
  CHECK_THAT(ss.str(), Contains("# failed\tT_scaling\tT_scaling: too few points"));
  // A NaN in a valid bin is an error naming the fit; the same NaN with valid = 0 is ignored.
  synth::write_fields(slow, 0, 7, synth::Laws{}, 6);
  synth::write_fields(fast, 6, 7, synth::Laws{}, 7);
  synth::write_fields(fin, 3, 7, synth::Laws{}, 5, [](auto& F, auto& valid, size_t, size_t nz) {
    // a dense gap bin of a depth row (r = 43 d, 6 bins beyond the tip: phi ~0.585, inside
    // mu_KT's domain; z = 9 d, depth 30)
    size_t id = 21 * nz + 4;
    F[10][id] = NAN;  // mu
    (void)valid;
  });
  r = run_fit("--fields " + fin + others + " --out " + out + " --depths 20,30");
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("mu_KT: non-finite mu"));
  synth::write_fields(fin, 3, 7, synth::Laws{}, 5, [](auto& F, auto& valid, size_t, size_t nz) {
    size_t id = 21 * nz + 4;
    F[10][id] = NAN;
    valid[id] = 0;
  });
  r = run_fit("--fields " + fin + others + " --out " + out + " --depths 20,30");
  INFO(r.err);
  CHECK(r.code == 0);
  // the single middle speed alone: mu(I) is refused, not written with dmu < 0
  r = run_fit("--fields " + fin + " --out " + out + " --depths 20,30 --skip-failed");
  CHECK(r.code == 0);
  CHECK_THAT(r.err,
             Contains("mu_I: fitted mu_s") && Contains("outside the physical domain of Eq. 1"));
  for (auto p : {fin, slow, fast, out, tsv}) std::remove(p.c_str());
}

TEST_CASE("bad input files give one-line errors and no output", "[blackbox][fit][errors]") {
  const std::string out = tmpname("bad_out.h5");
  const std::string txt = tmpname("not_h5.h5");
  { std::ofstream(txt) << "hello\n"; }
  Run r = run_fit("--fields " + txt + " --out " + out);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("fit: error:") && Contains(txt));
  CHECK(!exists(out));
  // Wrong schema.
  const std::string wrong = tmpname("wrong.h5");
  {
    auto f = vc::h5::File::create(wrong);
    vc::write_provenance(f, "vanecell.samples/1", "test", "");
  }
  r = run_fit("--fields " + wrong + " --out " + out);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("schema") && Contains(vc::layout::fields::schema));
  // Missing dataset.
  const std::string miss = tmpname("miss.h5");
  synth::write_fields(miss, 0, 7, synth::Laws{}, 1);
  {
    // Rewrite without /fields/eta: copy through a fresh file lacking it.
    auto src = vc::h5::File::open(miss);
    const std::string m2 = tmpname("miss2.h5");
    auto f = vc::h5::File::create(m2);
    for (auto a : src.attr_names("/")) {
      if (a == "schema" || a == "writer" || a == "scene")
        f.set_attr("/", a, src.attr_string("/", a));
      else if (a == "blades" || a == "n_snapshots")
        f.set_attr("/", a, src.attr_int("/", a));
      else
        f.set_attr("/", a, src.attr_double("/", a));
    }
    f.write("/grid/r", src.read<double>("/grid/r"));
    f.write("/grid/z", src.read<double>("/grid/z"));
    for (auto n : {"phi", "v_theta", "T", "P", "tau", "gamma_dot", "mu", "I"}) {
      f.write(std::string("/fields/") + n, src.read<double>(std::string("/fields/") + n),
              src.shape(std::string("/fields/") + n));
      f.write(std::string("/stderr/") + n, src.read<double>(std::string("/stderr/") + n),
              src.shape(std::string("/stderr/") + n));
    }
    f.write("/fields/valid", src.read<uint8_t>("/fields/valid"), src.shape("/fields/valid"));
    std::rename(m2.c_str(), miss.c_str());
  }
  r = run_fit("--fields " + miss + " --out " + out);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("/fields/eta"));
  CHECK(!exists(out));
  // Missing input file and missing options: CLI errors (exit 2) / usage errors.
  r = run_fit("--fields /nonexistent.h5 --out " + out);
  CHECK(r.code == 2);
  r = run_fit("--out " + out);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("--fields"));
  // A depth outside the grid.
  const std::string ok = tmpname("ok.h5");
  synth::write_fields(ok, 0, 7, synth::Laws{}, 1);
  r = run_fit("--fields " + ok + " --out " + out + " --depths 20,80");
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("depth 80"));
  r = run_fit("--fields " + ok + " --out " + out + " --closure-set printed");
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("closure set"));
  for (auto p : {txt, wrong, miss, ok}) std::remove(p.c_str());
}

// Benchmark (make bench): 7 speeds of the paper's grid in < 10 s.
TEST_CASE("bench: fit 7 speeds of the paper grid", "[.bench][fit]") {
  const synth::Sweep sweep = synth::write_sweep(tmpname("bench_"), synth::Laws{}, 100);
  const std::string out = tmpname("bench.h5");
  auto t0 = std::chrono::steady_clock::now();
  Run r = run_fit("--fields" + sweep.list + " --out " + out + " --depths 20,25,30");
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  REQUIRE(r.code == 0);
  std::printf("bench fit: 7 speeds x 29 x 19 bins, all fits: %.3f s (target < 10 s)\n", secs);
  CHECK(secs < 10.0);
  for (auto& p : sweep.files) std::remove(p.c_str());
  std::remove(out.c_str());
}
