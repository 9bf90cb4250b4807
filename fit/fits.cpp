// The fits of docs/DESIGN.md §7. Each fit is weighted nonlinear least squares on the quantity
// itself (not its logarithm), weights 1/SE^2 from the fields' standard errors; log-linear
// regressions only provide starting values.
#include "fits.hpp"

#include <gsl/gsl_cdf.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>

#include "error.hpp"
#include "format.hpp"
#include "layout.hpp"
#include "nls.hpp"
#include "temperature.hpp"
#include "velocity_profile.hpp"

namespace vc::fit {

namespace C = vc::closures;

namespace {

constexpr double kPi = 3.14159265358979323846;

FitResult from_nls(const std::string& fit, const NlsProblem& pr, const NlsResult& r) {
  FitResult f;
  f.fit = fit;
  f.group = "/" + fit;
  f.names = pr.names;
  f.value = r.p;
  f.se = r.se;
  f.cov = r.cov;
  f.n_points = r.n;
  f.dof = r.dof;
  f.chi2 = r.chi2;
  f.chi2_red = r.chi2_red;
  f.attrs.push_back({"iterations", double(r.iterations)});
  return f;
}

/// sigma of ln y from sigma of y.
std::vector<double> log_sigma(const std::vector<double>& y, const std::vector<double>& s) {
  std::vector<double> o(y.size());
  for (size_t i = 0; i < y.size(); ++i) o[i] = s[i] / y[i];
  return o;
}

/// Starting values of y = A w^k from the weighted regression ln y = ln A + k ln w.
std::pair<double, double> power_start(const std::vector<double>& w, const std::vector<double>& y,
                                      const std::vector<double>& s) {
  std::vector<double> X(2 * w.size()), ly(w.size());
  for (size_t i = 0; i < w.size(); ++i) {
    X[2 * i] = 1.0;
    X[2 * i + 1] = std::log(w[i]);
    ly[i] = std::log(y[i]);
  }
  auto beta = linear_lsq(X, 2, ly, log_sigma(y, s));
  return {std::exp(beta[0]), beta[1]};
}

}  // namespace

// ---- Fig. 2a: tau/Pm = A/r^2 ---------------------------------------------------------------
FitResult fit_stress(const std::vector<double>& r_over_Ri, const std::vector<double>& y,
                     const std::vector<double>& sigma) {
  const std::string fit = "stress";
  require_points(fit, r_over_Ri, 1, "r");
  require_data(fit, y, sigma, "tau/Pm");
  // Start: the model is linear in A, A0 = sum(w y q)/sum(w q^2), q = (Ri/r)^2.
  double sn = 0, sd = 0;
  for (size_t i = 0; i < y.size(); ++i) {
    double q = 1.0 / (r_over_Ri[i] * r_over_Ri[i]), w = 1.0 / (sigma[i] * sigma[i]);
    sn += w * y[i] * q;
    sd += w * q * q;
  }
  NlsProblem pr{
      fit,       {"A_over_Ri2"},
      {sn / sd}, y,
      sigma,     [&](size_t i, const double* p) { return p[0] / (r_over_Ri[i] * r_over_Ri[i]); }};
  FitResult f = from_nls(fit, pr, solve_nls(pr));
  f.points = {{"r_over_Ri", r_over_Ri}, {"tau_over_Pm", y}, {"tau_over_Pm_stderr", sigma}};
  return f;
}

// ---- Fig. 3: velocity profile ----------------------------------------------------------------

namespace {
// The shear-band width: the distance from the vane tip over which the fitted profile falls
// to 1 % of its value at Ri, c1 x + c2 x^2 = ln 0.01 (c0 cancels), in d; gap = (Ro - Ri)/d.
// The paper reads "around 8-12 particle size width" off the same profiles (Fig. 3). Its
// error is the covariance of (c1, c2) through the gradient of the root. Where the profile
// does not fall that far inside the gap (or curves back up first) no width is recorded.
double band_width_x(double c1, double c2) {
  const double L = std::log(0.01), disc = c1 * c1 + 4.0 * c2 * L;
  if (!(disc >= 0)) return NAN;
  const double den = c1 - std::sqrt(disc);  // the positive root, without cancellation
  if (!(den < 0)) return NAN;
  const double x = 2.0 * L / den;
  return x > 0 && x <= 1 ? x : NAN;
}

void add_band_width(FitResult& r, double gap) {
  if (r.value.size() != 3 || r.cov.size() != 9) return;
  const double c1 = r.value[1], c2 = r.value[2], x = band_width_x(c1, c2);
  if (!std::isfinite(x)) return;
  const double h1 = 1e-6 * std::max(1.0, std::fabs(c1)), h2 = 1e-6 * std::max(1.0, std::fabs(c2));
  const double g1 = (band_width_x(c1 + h1, c2) - band_width_x(c1 - h1, c2)) / (2 * h1);
  const double g2 = (band_width_x(c1, c2 + h2) - band_width_x(c1, c2 - h2)) / (2 * h2);
  const double var = g1 * g1 * r.cov[4] + 2 * g1 * g2 * r.cov[5] + g2 * g2 * r.cov[8];
  if (!(var >= 0) || !std::isfinite(var)) return;
  r.derived.push_back({"band_width_d", x * gap, std::sqrt(var) * gap});
  r.attrs.push_back({"band_width_d", x * gap});
}
}  // namespace
FitResult fit_velocity(const std::vector<double>& x, const std::vector<double>& u,
                       const std::vector<double>& sigma) {
  const std::string fit = "velocity";
  // The Gaussian profile: the one fit every tool uses (common/velocity_profile).
  const NlsResult rg = fit_velocity_profile(x, u, sigma, false, fit);
  // The pure exponential (c2 = 0), for the model comparison below.
  const size_t n = x.size();
  auto ls = log_sigma(u, sigma);
  std::vector<double> lu(n), X2(2 * n);
  for (size_t i = 0; i < n; ++i) {
    lu[i] = std::log(u[i]);
    X2[2 * i] = 1;
    X2[2 * i + 1] = x[i];
  }
  auto b2 = linear_lsq(X2, 2, lu, ls);
  NlsProblem pe{fit + " (exponential)", {"c0", "c1"}, b2, u, sigma, [&](size_t i, const double* p) {
                  return std::exp(p[0] + p[1] * x[i]);
                }};
  const NlsResult re = solve_nls(pe);
  const NlsProblem pg{fit, {"c0", "c1", "c2"}, {}, u, sigma, nullptr};  // names for from_nls
  FitResult f = from_nls(fit, pg, rg);
  // Model comparison: nested models, so the F statistic of the extra x^2 term and the AIC
  // difference (AIC = chi2 + 2 k for Gaussian errors of known size).
  double dchi2 = re.chi2 - rg.chi2;
  double F = dchi2 / (rg.chi2 / rg.dof);
  double pF = (F > 0 && std::isfinite(F)) ? gsl_cdf_fdist_Q(F, 1.0, rg.dof) : 1.0;
  double dAIC = dchi2 - 2.0;  // AIC_exp - AIC_gauss: > 0 favours the Gaussian
  double slip = std::exp(rg.p[0]);
  f.derived.push_back({"slip", slip, slip * rg.se[0]});
  f.derived.push_back({"exp_c0", re.p[0], re.se[0]});
  f.derived.push_back({"exp_c1", re.p[1], re.se[1]});
  f.derived.push_back({"chi2_gaussian", rg.chi2, 0, false});
  f.derived.push_back({"chi2_exponential", re.chi2, 0, false});
  f.derived.push_back({"F_statistic", F, 0, false});
  f.derived.push_back({"F_test_p", pF, 0, false});
  f.derived.push_back({"dAIC_exp_minus_gauss", dAIC, 0, false});
  f.derived.push_back({"gaussian_better", dAIC > 0 ? 1.0 : 0.0, 0, false});
  f.attrs.push_back({"chi2_exponential", re.chi2});
  f.attrs.push_back({"chi2_red_exponential", re.chi2_red});
  f.attrs.push_back({"exp_c0", re.p[0]});
  f.attrs.push_back({"exp_c1", re.p[1]});
  f.attrs.push_back({"F_statistic", F});
  f.attrs.push_back({"F_test_p", pF});
  f.attrs.push_back({"dAIC_exp_minus_gauss", dAIC});
  f.attrs.push_back({"slip", slip});
  f.attrs.push_back({"slip_stderr", slip * rg.se[0]});
  f.text_attrs.push_back({"better_model", dAIC > 0 ? "gaussian" : "exponential"});
  f.points = {{"x", x}, {"v_over_OmegaRi", u}, {"v_over_OmegaRi_stderr", sigma}};
  return f;
}

// ---- Eq. 1: mu(I) ------------------------------------------------------------------------------
FitResult fit_mu_I(const std::vector<double>& I, const std::vector<double>& mu,
                   const std::vector<double>& sigma) {
  const std::string fit = "mu_I";
  require_points(fit, I, 3, "I");
  require_data(fit, mu, sigma, "mu");
  for (double v : I)
    if (!(v > 0)) throw Error(fit + ": inertial number I = " + num(v, 6) + " must be > 0");
  // Start: for fixed I0 the model is linear in (mu_s, dmu); scan I0 on a log grid.
  double Imin = *std::min_element(I.begin(), I.end()), Imax = *std::max_element(I.begin(), I.end());
  double best = INFINITY;
  std::vector<double> p0{0.3, 0.4, std::sqrt(Imin * Imax)};
  const size_t n = I.size();
  std::vector<double> X(2 * n);
  for (int k = 0; k <= 40; ++k) {
    double I0 = Imin * 1e-2 * std::pow(Imax / Imin * 1e4, k / 40.0);
    for (size_t i = 0; i < n; ++i) {
      X[2 * i] = 1.0;
      X[2 * i + 1] = I[i] / (I0 + I[i]);
    }
    std::vector<double> b;
    try {
      b = linear_lsq(X, 2, mu, sigma);
    } catch (const Error&) { continue; }
    double c2 = 0;
    for (size_t i = 0; i < n; ++i) {
      double z = (b[0] + b[1] * X[2 * i + 1] - mu[i]) / sigma[i];
      c2 += z * z;
    }
    if (c2 < best) {
      best = c2;
      p0 = {b[0], b[1], I0};
    }
  }
  NlsProblem pr{fit, {"mu_s", "dmu", "I0"}, p0, mu, sigma, [&](size_t i, const double* p) {
                  // Eq. 1: mu = mu_s + dmu/(I0/I + 1)
                  return p[0] + p[1] * I[i] / (p[2] + I[i]);
                }};
  NlsResult r = solve_nls(pr);
  if (!(r.p[2] > 0)) throw Error(fit + ": fitted I0 = " + num(r.p[2], 6) + " is not positive");
  // Eq. 1 is a friction law rising from mu_s >= 0 by dmu >= 0: a least-squares optimum outside
  // that (e.g. mu_s = -128 +- 1e6 on points that span a too narrow range of I) is no fit
  if (r.p[0] < 0 || r.p[1] < 0)
    throw Error(fit + ": fitted mu_s = " + num(r.p[0], 6) + ", dmu = " + num(r.p[1], 6) +
                " lie outside the physical domain of Eq. 1 (mu_s, dmu >= 0): the points (I = " +
                num(Imin, 6) + " .. " + num(Imax, 6) +
                ") do not determine it; add speeds that widen the range of I");
  FitResult f = from_nls(fit, pr, r);
  const double deg = 180.0 / kPi;
  double phi_s = std::atan(r.p[0]) * deg;
  f.derived.push_back({"mu_s_deg", phi_s, r.se[0] / (1 + r.p[0] * r.p[0]) * deg});
  f.derived.push_back(
      {"mu_g", r.p[0] + r.p[1], std::sqrt(std::max(0.0, r.cov[0] + r.cov[4] + 2 * r.cov[1]))});
  f.points = {{"I", I}, {"mu", mu}, {"mu_stderr", sigma}};
  return f;
}

// ---- Fig. 6: T/(gamma_dot d)^2 = c (phi_c - phi)^n --------------------------------------------
FitResult fit_T_scaling(const std::vector<double>& phi, const std::vector<double>& y,
                        const std::vector<double>& sigma, double phi_c) {
  const std::string fit = "T_scaling";
  require_points(fit, phi, 2, "phi");
  require_data(fit, y, sigma, "T/(gamma_dot d)^2");
  require_positive(fit, y, "T/(gamma_dot d)^2");
  std::vector<double> w(phi.size());
  for (size_t i = 0; i < phi.size(); ++i) w[i] = phi_c - phi[i];
  require_positive(fit, w, "phi_c - phi");
  auto [c0, n0] = power_start(w, y, sigma);
  NlsProblem pr{fit,      {"c", "n"},
                {c0, n0}, y,
                sigma,    [&](size_t i, const double* p) { return p[0] * std::pow(w[i], p[1]); }};
  FitResult f = from_nls(fit, pr, solve_nls(pr));
  f.attrs.push_back({"phi_c", phi_c});
  f.points = {{"phi", phi}, {"T_over_gd2", y}, {"T_over_gd2_stderr", sigma}};
  return f;
}

// ---- Fig. 7: eta sqrt(T)/(P d) = a (1 - phi/phi_c)^(-b) -----------------------------------------
FitResult fit_viscosity(const std::vector<double>& phi, const std::vector<double>& y,
                        const std::vector<double>& sigma, double phi_c) {
  const std::string fit = "viscosity";
  require_points(fit, phi, 2, "phi");
  require_data(fit, y, sigma, "eta sqrt(T)/(P d)");
  require_positive(fit, y, "eta sqrt(T)/(P d)");
  std::vector<double> w(phi.size());
  for (size_t i = 0; i < phi.size(); ++i) w[i] = 1.0 - phi[i] / phi_c;
  require_positive(fit, w, "1 - phi/phi_c");
  auto [a0, k0] = power_start(w, y, sigma);
  NlsProblem pr{fit,       {layout::closures::attr_viscosity_a, layout::closures::attr_viscosity_b},
                {a0, -k0}, y,
                sigma,     [&](size_t i, const double* p) { return p[0] * std::pow(w[i], -p[1]); }};
  FitResult f = from_nls(fit, pr, solve_nls(pr));
  f.attrs.push_back({"phi_c", phi_c});
  f.points = {{"phi", phi}, {"scaled_eta", y}, {"scaled_eta_stderr", sigma}};
  return f;
}

// ---- Eq. 33: mu_KT
// ----------------------------------------------------------------------------------
FitResult fit_muKT(const std::vector<double>& phi, const std::vector<double>& I,
                   const std::vector<double>& mu, const std::vector<double>& sigma,
                   const C::ClosureParams& cp, bool fit_alpha1, C::G0 g0_H) {
  const std::string fit = "mu_KT";
  const size_t np = fit_alpha1 ? 3 : 2;
  require_points(fit, phi, np, "phi");
  require_data(fit, mu, sigma, "mu");
  const size_t n = phi.size();
  std::vector<double> w(n), slope(n);
  for (size_t i = 0; i < n; ++i) {
    w[i] = cp.phi_c - phi[i];
    if (!(I[i] >= 0) || !std::isfinite(I[i]))
      throw Error(fit + ": inertial number I = " + num(I[i], 6) + " must be >= 0");
  }
  require_positive(fit, w, "phi_c - phi");
  try {
    for (size_t i = 0; i < n; ++i) slope[i] = C::muKT_slope(phi[i], cp, C::g0_MA, g0_H);
  } catch (const Error& e) { throw Error(fit + ": " + e.what()); }
  // Start from the log-linear fit of mu - slope I = alpha3 (phi_c - phi)^b2 where positive.
  std::vector<double> ws, ys, ss;
  for (size_t i = 0; i < n; ++i) {
    double r = mu[i] - slope[i] * I[i];
    if (r > 0) {
      ws.push_back(w[i]);
      ys.push_back(r);
      ss.push_back(sigma[i]);
    }
  }
  double a30 = cp.alpha3, b20 = cp.b2;
  if (ws.size() >= 3) {
    try {
      auto st = power_start(ws, ys, ss);
      if (std::isfinite(st.first) && std::isfinite(st.second)) {
        a30 = st.first;
        b20 = st.second;
      }
    } catch (const Error&) {}
  }
  NlsProblem pr;
  pr.fit = fit;
  pr.y = mu;
  pr.sigma = sigma;
  if (!fit_alpha1) {
    pr.names = {"alpha3", "b2"};
    pr.p0 = {a30, b20};
    pr.model = [&](size_t i, const double* p) {
      return p[0] * std::pow(w[i], p[1]) + slope[i] * I[i];
    };
  } else {
    pr.names = {"alpha3", "b2", "alpha1"};
    pr.p0 = {a30, b20, cp.alpha1};
    pr.model = [&](size_t i, const double* p) {
      C::ClosureParams q = cp;
      q.alpha1 = p[2];
      if (!(q.alpha1 >= 0)) return double(NAN);
      double s;
      try {
        s = C::muKT_slope(phi[i], q, C::g0_MA, g0_H);
      } catch (const Error&) { return double(NAN); }
      return p[0] * std::pow(w[i], p[1]) + s * I[i];
    };
  }
  FitResult f = from_nls(fit, pr, solve_nls(pr));
  if (!fit_alpha1) f.derived.push_back({"alpha1", cp.alpha1, 0, false});
  // Over the narrow range of phi that one cell spans, alpha3 and b2 trade against each other
  // along a valley of chi2 (correlation ~0.98 on the small cell): realisations of the same
  // physics move them by many standard errors while the curve over the data holds still. The
  // combination the data do determine is the dense term mu_1 = alpha3 w^b2 (w = phi_c - phi)
  // at the pivot w*, where its error is smallest: with L = ln w,
  //   var(ln mu_1) = var(alpha3)/alpha3^2 + 2 L cov(alpha3, b2)/alpha3 + L^2 var(b2),
  // least at L* = -cov/(alpha3 var(b2)), kept inside the data's range of w.
  {
    const size_t P = f.names.size();
    const double a3 = f.value[0], b2 = f.value[1];
    const double vaa = f.cov[0], vab = f.cov[1], vbb = f.cov[P + 1];
    const auto [wlo, whi] = std::minmax_element(w.begin(), w.end());
    double L = vbb > 0 && a3 > 0 ? -vab / (a3 * vbb) : std::log(*wlo * *whi) / 2;
    L = std::clamp(L, std::log(*wlo), std::log(*whi));
    // (mu1^2 var(ln mu1), written without dividing by alpha3: finite for any fitted alpha3)
    const double e = std::exp(b2 * L), mu1 = a3 * e;
    const double var_mu1 = e * e * (vaa + 2 * a3 * L * vab + a3 * a3 * L * L * vbb);
    const double r = vaa > 0 && vbb > 0 ? vab / std::sqrt(vaa * vbb) : 0.0;
    f.derived.push_back({"corr_alpha3_b2", r, 0, false});
    f.derived.push_back({"phi_pivot", cp.phi_c - std::exp(L), 0, false});
    f.derived.push_back({"mu1_pivot", mu1, std::sqrt(std::max(var_mu1, 0.0))});
  }
  f.attrs.push_back({"phi_c", cp.phi_c});
  f.attrs.push_back({"alpha1_fitted", fit_alpha1 ? 1.0 : 0.0});
  f.attrs.push_back({"H_g0_is_MA", g0_H == C::g0_MA ? 1.0 : 0.0});
  if (!fit_alpha1) f.attrs.push_back({"alpha1", cp.alpha1});
  f.points = {{"phi", phi}, {"I", I}, {"mu", mu}, {"mu_stderr", sigma}};
  return f;
}

// ---- Eqs. 41 / 43: correlation length
// ---------------------------------------------------------------
FitResult fit_correlation_length(const std::vector<double>& phi, const std::vector<double>& L,
                                 const std::vector<double>& sigma, const C::ClosureParams& cp) {
  const std::string fit = "correlation_length";
  require_points(fit, phi, 2, "phi");
  require_data(fit, L, sigma, "L/d");
  require_positive(fit, L, "L/d");
  std::vector<double> w(phi.size());
  for (size_t i = 0; i < phi.size(); ++i) w[i] = cp.phi_c - phi[i];
  require_positive(fit, w, "phi_c - phi");
  auto [a0, k0] = power_start(w, L, sigma);
  // L/d = alpha4 (phi_c - phi)^(-m)   (Eq. 41 has m = 1/2; Eq. 43 alpha4 = (phi_c - 0.45)^(1/2))
  NlsProblem pr{fit,       {"alpha4", "m"},
                {a0, -k0}, L,
                sigma,     [&](size_t i, const double* p) { return p[0] * std::pow(w[i], -p[1]); }};
  FitResult f = from_nls(fit, pr, solve_nls(pr));
  double a43 = std::sqrt(cp.phi_c - 0.45);
  // rms relative deviation of the DEM L/d from Eq. 43
  double s2 = 0;
  for (size_t i = 0; i < phi.size(); ++i) {
    double r = L[i] / C::correlation_length(phi[i], cp) - 1.0;
    s2 += r * r;
  }
  double rms43 = std::sqrt(s2 / phi.size());
  f.derived.push_back({"alpha4_eq43", a43, 0, false});
  f.derived.push_back({"e_eff", C::e_eff(cp), 0, false});
  f.derived.push_back({"eq43_rms_rel_dev", rms43, 0, false});
  f.attrs.push_back({"alpha4_eq43", a43});
  f.attrs.push_back({"e_eff", C::e_eff(cp)});
  f.attrs.push_back({"eq43_rms_rel_dev", rms43});
  f.text_attrs.push_back({"berzi_jenkins",
                          "not compared: no implementation of Berzi & Jenkins' "
                          "correlation length in this version"});
  f.points = {{"phi", phi}, {"L_over_d", L}, {"L_over_d_stderr", sigma}};
  return f;
}

// ---- Eq. 22: D_T
// -------------------------------------------------------------------------------------
FitResult diffusion_DT(const std::vector<double>& phi, const C::ClosureParams& cp) {
  const std::string fit = "diffusion";
  if (phi.size() < 2)
    throw Error(fit + ": too few points in the dense range (" + std::to_string(phi.size()) +
                ", need at least 2)");
  std::vector<double> v(phi.size());
  try {
    for (size_t i = 0; i < phi.size(); ++i) v[i] = C::k_over_eta(phi[i], cp);
  } catch (const Error& e) { throw Error(fit + ": " + e.what()); }
  double mean = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  double s2 = 0;
  for (double x : v) s2 += (x - mean) * (x - mean);
  double sd = std::sqrt(s2 / (v.size() - 1));
  FitResult f;
  f.fit = fit;
  f.group = "/diffusion";
  f.names = {"DT"};
  f.value = {mean};
  f.se = {sd / std::sqrt(double(v.size()))};
  f.cov = {f.se[0] * f.se[0]};
  f.n_points = static_cast<int>(v.size());
  f.dof = 0;  // an average, not a fit: no residual
  f.derived.push_back({"DT_sd", sd, 0, false});
  f.derived.push_back({"DT_min", *std::min_element(v.begin(), v.end()), 0, false});
  f.derived.push_back({"DT_max", *std::max_element(v.begin(), v.end()), 0, false});
  f.text_attrs.push_back({"method",
                          "mean of Savage's k/eta (Eq. 22, G = phi g0_MA) over the "
                          "valid points in the dense range"});
  f.points = {{"phi", phi}, {"k_over_eta", v}};
  return f;
}

// ---- the stage
// -----------------------------------------------------------------------------------------

namespace {

struct Runner {
  const FitOptions& opt;
  std::vector<FitResult>& out;
  void operator()(const std::string& fit, const std::string& group, const std::string& suffix,
                  const std::string& context, const std::function<FitResult()>& body) {
    try {
      FitResult r = body();
      r.fit = fit;
      r.group = group;
      r.suffix = suffix;
      out.push_back(std::move(r));
    } catch (const Error& e) {
      std::string msg = e.what();
      if (msg.rfind(fit, 0) != 0) msg = fit + ": " + msg;
      if (!context.empty()) msg += " (" + context + ")";
      if (!opt.skip_failed) throw Error(msg);
      FitResult r;
      r.fit = fit;
      r.group = group;
      r.suffix = suffix;
      r.state = "failed";
      r.message = msg;
      out.push_back(std::move(r));
    }
  }
};

double rel2(double se, double v) { return v != 0 ? (se / v) * (se / v) : INFINITY; }

// Each fit takes the bins where the field groups it reads are valid (docs/DESIGN.md §2,
// §7): the stress and velocity profiles span the gap, sheared or not; the rheology fits need
// a strain rate, which brings the strain criterion of steady shear.
namespace G = layout::fields::group;

// The bins of the depth rows (z indices at the requested depths, per file), every column
// from the tip layer outwards.
struct DepthRows {
  const std::vector<FieldsData>& fields;
  std::vector<std::vector<size_t>> rows;
  DepthRows(const std::vector<FieldsData>& f, const std::vector<double>& depths) : fields(f) {
    rows.resize(f.size());
    for (size_t k = 0; k < f.size(); ++k)
      if (f[k].planar)  // the shear box: every row, every column
        for (size_t j = 0; j < f[k].nz; ++j) rows[k].push_back(j);
      else
        for (double D : depths) rows[k].push_back(f[k].row_at_depth(D));
  }
  /// cb(file, bin) for every bin of the depth rows where the groups `needs` are valid
  /// (skip_tip: from the column after the tip layer).
  void each(bool skip_tip, std::initializer_list<const char*> needs,
            const std::function<void(const FieldsData&, size_t)>& cb) const {
    for (size_t k = 0; k < fields.size(); ++k) {
      const FieldsData& F = fields[k];
      size_t i0 = F.planar ? 0 : F.tip_column() + (skip_tip ? 1 : 0);
      const auto ok = F.valid_in(needs);
      for (size_t j : rows[k])
        for (size_t i = i0; i < F.nr; ++i) {
          size_t id = F.idx(i, j);
          if (ok[id]) cb(F, id);
        }
    }
  }
};

void profile_fits(const DepthRows& D, const std::vector<double>& depths, Runner& run) {
  const auto& fields = D.fields;
  const auto& rows = D.rows;
  // (1) stress A/r^2 and velocity profiles, per speed and depth.
  for (size_t k = 0; k < fields.size(); ++k) {
    const FieldsData& F = fields[k];
    size_t i0 = F.tip_column();
    const auto stress_ok = F.valid_in({G::stress});
    for (size_t q = 0; q < depths.size(); ++q) {
      size_t j = rows[k][q];
      std::string tag = "V" + num(F.speed, 6) + "_depth" + num(depths[q], 6);
      std::string suffix = "[V=" + num(F.speed, 6) + ",depth=" + num(depths[q], 6) + "]";
      std::string ctx = F.path + ", depth " + num(depths[q], 6) + " d";
      run("stress", "/stress/" + tag, suffix, ctx, [&] {
        std::vector<double> x, y, s;
        double Pm = F.Pm();
        for (size_t i = i0; i < F.nr; ++i) {
          size_t id = F.idx(i, j);
          if (!stress_ok[id]) continue;
          x.push_back(F.r[i] / F.Ri);
          y.push_back(F.tau[id] / Pm);
          s.push_back(F.se_tau[id] / Pm);
        }
        FitResult r = fit_stress(x, y, s);
        r.attrs.push_back({"speed", F.speed});
        r.attrs.push_back({"depth", depths[q]});
        r.attrs.push_back({"Pm", Pm});
        return r;
      });
      run("velocity", "/velocity/" + tag, suffix, ctx, [&] {
        if (!(F.omega > 0)) throw Error("velocity: omega = " + num(F.omega, 6) + " must be > 0");
        std::vector<double> x, y, s;
        size_t cut = 0;
        const double vt = F.velocity_profile(j, x, y, s, &cut);
        FitResult r = fit_velocity(x, y, s);
        r.attrs.push_back({"speed", F.speed});
        r.attrs.push_back({"depth", depths[q]});
        r.attrs.push_back({"v_ref", vt});
        // valid bins beyond the first one with v_theta <= 0, left out of the log-space fit
        r.attrs.push_back({"bins_cut", static_cast<double>(cut)});
        add_band_width(r, (F.Ro - F.Ri) / F.d);
        return r;
      });
    }
  }
}

void mu_I_fit(const std::vector<FieldsData>& fields, double zmin, Runner& run) {
  // (2) mu(I) on the first layer next to the vane tip, all speeds, all heights above zmin;
  // of the shear box, every bin (its strain is uniform: no layer is special).
  run("mu_I", "/mu_I", "", "", [&] {
    std::vector<double> x, y, s;
    for (const FieldsData& F : fields) {
      const size_t i0 = F.planar ? 0 : F.tip_column(), i1 = F.planar ? F.nr : i0 + 1;
      const auto ok = F.valid_in({G::rheology});
      for (size_t i = i0; i < i1; ++i)
        for (size_t j = 0; j < F.nz; ++j) {
          size_t id = F.idx(i, j);
          if (!ok[id] || (!F.planar && F.z[j] < zmin * F.d)) continue;
          x.push_back(F.I[id]);
          y.push_back(F.mu[id]);
          s.push_back(F.se_mu[id]);
        }
    }
    return fit_mu_I(x, y, s);
  });
}

void T_scaling_fit(const DepthRows& D, const FitOptions& opt, Runner& run) {
  const C::ClosureParams& cp = opt.cp;
  // (3) T/(gamma_dot d)^2 = c (phi_c - phi)^n for phi_min < phi < phi_c.
  run("T_scaling", "/T_scaling", "", "", [&] {
    std::vector<double> x, y, s;
    int excluded = 0;
    D.each(false, {G::kinetic, G::strain_rate}, [&](const FieldsData& F, size_t id) {
      if (!(F.phi[id] > opt.T_phi_min)) return;
      if (!(F.phi[id] < cp.phi_c)) {
        ++excluded;
        return;
      }
      double gd = F.gamma_dot[id] * F.d;
      double v = F.T[id] / (gd * gd);
      x.push_back(F.phi[id]);
      y.push_back(v);
      s.push_back(std::fabs(v) * std::sqrt(rel2(F.se_T[id], F.T[id]) +
                                           4 * rel2(F.se_gamma_dot[id], F.gamma_dot[id])));
    });
    FitResult r = fit_T_scaling(x, y, s, cp.phi_c);
    r.attrs.push_back({"phi_min", opt.T_phi_min});
    r.attrs.push_back({"excluded_phi_ge_phi_c", double(excluded)});
    return r;
  });
}

void viscosity_fit(const DepthRows& D, const FitOptions& opt, Runner& run) {
  const C::ClosureParams& cp = opt.cp;
  // (4) scaled viscosity a, b in the dense region, and Eq. 15 checked against the DEM eta.
  run("viscosity", layout::closures::viscosity, "", "", [&] {
    std::vector<double> x, y, s;
    int excluded = 0;
    const double phimin = opt.visc_phi_min_frac * cp.phi_c;
    D.each(false, {G::kinetic, G::rheology}, [&](const FieldsData& F, size_t id) {
      if (!(F.phi[id] > phimin)) return;
      if (!(F.phi[id] < cp.phi_c)) {
        ++excluded;
        return;
      }
      double v = F.eta[id] * std::sqrt(F.T[id]) / (F.P[id] * F.d);
      x.push_back(F.phi[id]);
      y.push_back(v);
      s.push_back(std::fabs(v) *
                  std::sqrt(rel2(F.se_eta[id], F.eta[id]) + 0.25 * rel2(F.se_T[id], F.T[id]) +
                            rel2(F.se_P[id], F.P[id])));
    });
    FitResult r = fit_viscosity(x, y, s, cp.phi_c);
    // Eq. 15 with the fitted a, b against every valid DEM point of the depth rows (Fig. 8).
    C::ClosureParams q = cp;
    q.a = r.value[0];
    q.b = r.value[1];
    double s2 = 0;
    int m = 0;
    D.each(false, {G::kinetic, G::rheology}, [&](const FieldsData& F, size_t id) {
      double phi = F.phi[id];
      if (!(phi > 0 && phi < cp.phi_c && F.T[id] > 0 && F.P[id] >= 0 && F.eta[id] > 0)) return;
      double e15 = C::viscosity_eq15(phi, F.T[id], F.P[id], F.rho_p, F.d, q);
      double rr = e15 / F.eta[id] - 1.0;
      s2 += rr * rr;
      ++m;
    });
    if (m > 0) {
      r.derived.push_back({"eq15_rms_rel_dev", std::sqrt(s2 / m), 0, false});
      r.attrs.push_back({"eq15_rms_rel_dev", std::sqrt(s2 / m)});
      r.attrs.push_back({"eq15_n_points", double(m)});
    }
    r.attrs.push_back({"phi_min", phimin});
    r.attrs.push_back({"excluded_phi_ge_phi_c", double(excluded)});
    return r;
  });
}

void mu_KT_fit(const DepthRows& D, const FitOptions& opt, Runner& run) {
  const C::ClosureParams& cp = opt.cp;
  // (5) mu_KT of Eq. 33 away from the tip layer (where mu(I) holds instead).
  // Only the dense region, where its ingredients were fitted: bins near the free surface (phi
  // 0.3-0.55 on the small cell, where a bin is partly above the bed) have a low mu that is no
  // dense term's, and whether a realisation's bed height puts one or two such bins among the
  // points swung alpha3 between 0.3 and 0.86 (docs/results.md, "Results of `make demo`",
  // "The demo's mu_KT fit").
  run("mu_KT", "/mu_KT", "", "", [&] {
    std::vector<double> x, xi, y, s;
    int below = 0;
    const double phimin = opt.muKT_phi_min_frac * cp.phi_c;
    D.each(true, {G::rheology}, [&](const FieldsData& F, size_t id) {
      if (!(F.phi[id] > 0 && F.phi[id] < cp.phi_c)) return;
      if (!(F.phi[id] > phimin)) {
        ++below;
        return;
      }
      x.push_back(F.phi[id]);
      xi.push_back(F.I[id]);
      y.push_back(F.mu[id]);
      s.push_back(F.se_mu[id]);
    });
    FitResult r = fit_muKT(x, xi, y, s, cp, opt.fit_alpha1, opt.muKT_g0_H);
    r.attrs.push_back({"phi_min", phimin});
    r.attrs.push_back({"excluded_phi_le_phi_min", double(below)});
    return r;
  });
}

void correlation_fit(const DepthRows& D, const FitOptions& opt, Runner& run) {
  const C::ClosureParams& cp = opt.cp;
  // (6) correlation length from the local balance tau gamma_dot = chi (Eq. 44 with Eq. 27).
  run("correlation_length", "/correlation_length", "", "", [&] {
    std::vector<double> x, y, s;
    const double one_m_e = 1.0 - C::e_eff(cp);
    D.each(false, {G::kinetic, G::strain_rate}, [&](const FieldsData& F, size_t id) {
      if (!(F.phi[id] > opt.T_phi_min && F.phi[id] < cp.phi_c)) return;
      double gd = F.gamma_dot[id] * F.d;
      double v = one_m_e * F.T[id] / (gd * gd);
      x.push_back(F.phi[id]);
      y.push_back(v);
      s.push_back(std::fabs(v) * std::sqrt(rel2(F.se_T[id], F.T[id]) +
                                           4 * rel2(F.se_gamma_dot[id], F.gamma_dot[id])));
    });
    return fit_correlation_length(x, y, s, cp);
  });
}

void diffusion_fit(const DepthRows& D, const FitOptions& opt, Runner& run) {
  const C::ClosureParams& cp = opt.cp;
  // (7a) D_T from Savage's k/eta over the dense range.
  run("diffusion", "/diffusion", "", "", [&] {
    std::vector<double> x;
    // the phi of the sheared bins, those the closures describe
    const double hi = std::min(opt.DT_phi_max, cp.phi_c);
    D.each(false, {G::strain_rate}, [&](const FieldsData& F, size_t id) {
      if (F.phi[id] >= opt.DT_phi_min && F.phi[id] < hi) x.push_back(F.phi[id]);
    });
    FitResult r = diffusion_DT(x, cp);
    r.attrs.push_back({"phi_min", opt.DT_phi_min});
    r.attrs.push_back({"phi_max", hi});
    return r;
  });
}

}  // namespace

std::vector<FitResult> fits_from_fields(const std::vector<FieldsData>& fields,
                                        const FitOptions& opt) {
  if (fields.empty()) throw Error("no fields files given");
  C::validate(opt.cp);
  const FieldsData& F0 = fields[0];
  std::vector<double> depths = opt.depths.empty() ? F0.scene.analysis.depths : opt.depths;
  if (depths.empty()) throw Error("no depths given (--depths)");
  for (double D : depths)
    if (!(D > 0)) throw Error("depth " + std::to_string(D) + " d must be > 0");
  const double zmin = opt.zmin >= 0 ? opt.zmin : F0.scene.analysis.zmin;

  std::vector<FitResult> out;
  Runner run{opt, out};
  // The homogeneous flows' fields (the shear box's, the chute's) give the local laws of the
  // same definitions from every valid bin; the vane's stress and velocity profiles and L~ of
  // Eq. 45 have no meaning there. Shear boxes and chutes may be fitted together.
  size_t planar = 0;
  for (const FieldsData& F : fields) planar += F.planar;
  if (planar != 0 && planar != fields.size()) {
    auto first = [&](bool p) {
      return *std::find_if(fields.begin(), fields.end(),
                           [&](const FieldsData& F) { return F.planar == p; });
    };
    throw Error("fit: the homogeneous flows' fields and the vane's are fitted apart (" +
                first(true).path + " is a " + first(true).scene.geometry.kind + " cell, " +
                first(false).path + " a vane cell)");
  }
  const DepthRows rows(fields, depths);
  if (!planar) profile_fits(rows, depths, run);  // (1)
  mu_I_fit(fields, zmin, run);                   // (2)
  T_scaling_fit(rows, opt, run);                 // (3)
  viscosity_fit(rows, opt, run);                 // (4)
  mu_KT_fit(rows, opt, run);                     // (5)
  correlation_fit(rows, opt, run);               // (6)
  diffusion_fit(rows, opt, run);                 // (7a)
  if (planar) return out;
  // (7b) best L~ of Eq. 45 for the given D_T, per speed at depth Hm, and their weighted mean.
  fit_temperature(
      fields, opt,
      [&](const std::string& fit, const std::string& group, const std::string& suffix,
          const std::string& ctx,
          const std::function<FitResult()>& body) { run(fit, group, suffix, ctx, body); },
      out);
  return out;
}

}  // namespace vc::fit
