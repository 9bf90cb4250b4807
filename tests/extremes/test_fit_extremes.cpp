// The fits of docs/DESIGN.md §7 on nearly degenerate data: two distinct x values, all points
// equal, one outlier with a tiny error bar, only I << I0, noise 100 times the signal, phi
// crowding phi_c, NaN standard errors at valid points. The contract: a clear vc::Error whose
// message starts with the fit's name, or a finite result whose standard errors honestly cover
// the truth (or blow up). Which one each case gives is recorded in docs/LIMITS.md.
// (Recovery at normal noise and the simple failure modes are in tests/fit.)
#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "error.hpp"
#include "fit/fits.hpp"
#include "helpers.hpp"
#include "nls.hpp"

using namespace vc::fit;

namespace {

constexpr double kMuS = 0.3659, kDmu = 0.4438, kI0 = 0.55;  // paper: tan 20.1 deg, 0.4438, 0.55

double mu_of(double I) { return kMuS + kDmu * I / (kI0 + I); }

struct Outcome {
  bool threw = false;
  std::string message;
  FitResult r;
};

Outcome attempt(const std::function<FitResult()>& f) {
  Outcome o;
  try {
    o.r = f();
  } catch (const vc::Error& e) {
    o.threw = true;
    o.message = e.what();
  }
  return o;
}

// Either a clean error naming the fit, or finite values and positive finite errors.
void check_contract(const Outcome& o, const std::string& fit) {
  if (o.threw) {
    INFO(o.message);
    CHECK(o.message.rfind(fit + ":", 0) == 0);
    CHECK(o.message.find('\n') == std::string::npos);
    return;
  }
  for (size_t k = 0; k < o.r.value.size(); ++k) {
    INFO(fit << " " << o.r.names[k] << " = " << o.r.value[k] << " +- " << o.r.se[k]);
    CHECK(std::isfinite(o.r.value[k]));
    CHECK(std::isfinite(o.r.se[k]));
    CHECK(o.r.se[k] > 0);
  }
  CHECK(std::isfinite(o.r.chi2));
}

std::string describe(const Outcome& o) {
  if (o.threw) return "error: " + o.message;
  std::string s;
  char b[120];
  for (size_t k = 0; k < o.r.value.size(); ++k) {
    std::snprintf(b, sizeof b, "%s=%.4g+-%.3g ", o.r.names[k].c_str(), o.r.value[k], o.r.se[k]);
    s += b;
  }
  std::snprintf(b, sizeof b, "chi2_red=%.3g", o.r.chi2_red);
  return s + b;
}

// One fit attempted, its outcome printed for docs/LIMITS.md as `what`, and held to the contract.
Outcome checked(const char* what, const std::string& fit, const std::function<FitResult()>& f) {
  const Outcome o = attempt(f);
  VERBOSE("%s: %s\n", what, describe(o).c_str());
  check_contract(o, fit);
  return o;
}

// mu(I) data: n points at I = x(k), mu = law(I) plus Gaussian noise of standard deviation
// sigma (drawn from g in the order of k), each with the error bar sigma.
struct MuIData {
  std::vector<double> I, mu, s;
};
MuIData noisy_mu_I(int n, const std::function<double(int)>& x, double sigma,
                   std::normal_distribution<double>& g, std::mt19937& rng,
                   const std::function<double(double)>& law = mu_of) {
  MuIData d;
  for (int k = 0; k < n; ++k) {
    const double I = x(k);
    d.I.push_back(I);
    d.mu.push_back(law(I) + sigma * g(rng));
    d.s.push_back(sigma);
  }
  return d;
}
Outcome checked_mu_I(const char* what, const MuIData& d) {
  return checked(what, "mu_I", [&] { return fit_mu_I(d.I, d.mu, d.s); });
}

}  // namespace

TEST_CASE("mu(I) on nearly degenerate data: clear error or honest error bars", "[extremes][fit]") {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 1);
  SECTION("two distinct I values (3 parameters)") {
    const MuIData d = noisy_mu_I(
        20, [](int k) { return k % 2 ? 0.01 : 0.3; }, 0.005, g, rng);
    const Outcome o = checked_mu_I("mu_I two x", d);
    // two x values fix two numbers; three parameters cannot all be determined
    if (!o.threw) CHECK((o.r.se[2] > o.r.value[2] || o.r.se[1] > std::fabs(o.r.value[1])));
  }
  SECTION("all points equal (mu constant, I spread)") {
    std::vector<double> I, mu, s;
    for (int k = 0; k < 20; ++k) {
      I.push_back(0.001 * std::pow(1.4, k));
      mu.push_back(0.4);
      s.push_back(0.01);
    }
    const Outcome o = checked_mu_I("mu_I flat", {I, mu, s});
    if (!o.threw) CHECK(std::fabs(o.r.value[0] - 0.4) < 3 * o.r.se[0] + 1e-6);
  }
  SECTION("all points identical (x and y)") {
    std::vector<double> I(20, 0.1), mu(20, 0.45), s(20, 0.01);
    const Outcome o = attempt([&] { return fit_mu_I(I, mu, s); });
    VERBOSE("mu_I identical: %s\n", describe(o).c_str());
    REQUIRE(o.threw);
    CHECK(o.message.find("no spread") != std::string::npos);
  }
  SECTION("one outlier with a tiny error bar") {
    MuIData d = noisy_mu_I(
        30, [](int k) { return 0.001 * std::pow(1.3, k); }, 0.005, g, rng);
    d.mu[15] += 0.1;
    d.s[15] = 1e-6;
    const Outcome o = checked_mu_I("mu_I outlier", d);
    // the misfit is reported, not hidden: chi2 per degree of freedom far above 1
    if (!o.threw) CHECK(o.r.chi2_red > 10);
  }
  SECTION("only I << I0 (1e-5..1e-4): dmu and I0 enter only as dmu/I0") {
    const MuIData d = noisy_mu_I(
        20, [](int k) { return 1e-5 * std::pow(10.0, k / 19.0); }, 1e-4, g, rng);
    const Outcome o = checked_mu_I("mu_I I<<I0", d);
    if (!o.threw) {
      CHECK(std::fabs(o.r.value[0] - kMuS) < 4 * o.r.se[0]);  // mu_s still found
      CHECK(o.r.se[2] > 0.5 * o.r.value[2]);                  // I0 not determined
    }
  }
  SECTION("noise 100 times the signal") {
    const MuIData d = noisy_mu_I(
        40, [](int k) { return 0.001 * std::pow(1.2, k); }, 40, g, rng);
    const Outcome o = checked_mu_I("mu_I noise x100", d);
    if (!o.threw) CHECK((o.r.se[0] > 1 || o.r.se[1] > 1 || o.r.se[2] > 1));  // honest blow-up
  }
  SECTION("a falling mu(I): the optimum lies outside Eq. 1's domain (dmu < 0), refused") {
    const MuIData d = noisy_mu_I(
        20, [](int k) { return 0.01 * std::pow(1.2, k); }, 0.002, g, rng,
        [](double x) { return 0.6 - 0.2 * x / (0.1 + x); });
    const Outcome o = attempt([&] { return fit_mu_I(d.I, d.mu, d.s); });
    VERBOSE("mu_I falling: %s\n", describe(o).c_str());
    REQUIRE(o.threw);
    CHECK(o.message.find("outside the physical domain of Eq. 1") != std::string::npos);
  }
  SECTION("NaN standard error at a valid point") {
    std::vector<double> I{0.01, 0.02, 0.05, 0.1, 0.2}, mu, s(5, 0.01);
    for (double x : I) mu.push_back(mu_of(x));
    s[2] = NAN;
    const Outcome o = attempt([&] { return fit_mu_I(I, mu, s); });
    REQUIRE(o.threw);
    CHECK(o.message.find("mu_I: standard error of mu is nan at a valid point") == 0);
  }
}

TEST_CASE("T scaling, viscosity, correlation length with phi crowding phi_c", "[extremes][fit]") {
  const double pc = 0.64;
  std::mt19937 rng(9);
  std::normal_distribution<double> g(0, 1);
  SECTION("phi all within 1e-6 of phi_c, spread over three decades of phi_c - phi") {
    std::vector<double> phi, y, s, yv, sv;
    for (int k = 0; k < 20; ++k) {
      const double w = 1e-9 * std::pow(10.0, 3.0 * k / 19.0);  // 1e-9 .. 1e-6
      phi.push_back(pc - w);
      const double t = 1e-4 * std::pow(w, -3.2) * (1 + 0.02 * g(rng));
      y.push_back(t);
      s.push_back(0.02 * t);
      const double v = 0.0085 * std::pow(w / pc, -1.367) * (1 + 0.02 * g(rng));
      yv.push_back(v);
      sv.push_back(0.02 * v);
    }
    const Outcome o =
        checked("T_scaling near phi_c", "T_scaling", [&] { return fit_T_scaling(phi, y, s, pc); });
    if (!o.threw) CHECK(std::fabs(o.r.value[1] + 3.2) < 4 * o.r.se[1]);
    const Outcome ov = checked("viscosity near phi_c", "viscosity",
                               [&] { return fit_viscosity(phi, yv, sv, pc); });
    if (!ov.threw) CHECK(std::fabs(ov.r.value[1] - 1.367) < 4 * ov.r.se[1]);
  }
  SECTION("phi all at phi_c - 1e-6 exactly: no spread") {
    std::vector<double> phi(10, pc - 1e-6), y(10, 1.0), s(10, 0.1);
    const Outcome o = attempt([&] { return fit_T_scaling(phi, y, s, pc); });
    REQUIRE(o.threw);
    CHECK(o.message.find("T_scaling: no spread in phi") == 0);
  }
  SECTION("two distinct phi values (2 parameters, 2 numbers: exactly determined, zero dof)") {
    std::vector<double> phi, y, s;
    for (int k = 0; k < 10; ++k) {
      const double w = k % 2 ? 0.01 : 0.04;
      phi.push_back(pc - w);
      const double t = 1e-4 * std::pow(w, -3.2) * (1 + 0.02 * g(rng));
      y.push_back(t);
      s.push_back(0.02 * t);
    }
    const Outcome o =
        checked("T_scaling two x", "T_scaling", [&] { return fit_T_scaling(phi, y, s, pc); });
    if (!o.threw) CHECK(std::fabs(o.r.value[1] + 3.2) < 4 * o.r.se[1]);
  }
  SECTION("correlation length and mu_KT with phi at phi_c - 1e-12") {
    vc::closures::ClosureParams cp;
    std::vector<double> phi, L, s, I, mu;
    for (int k = 0; k < 10; ++k) {
      const double w = 1e-12 * std::pow(10.0, k);
      phi.push_back(pc - w);
      const double l = std::sqrt((pc - 0.45) / w);
      L.push_back(l);
      s.push_back(0.02 * l);
      I.push_back(0.01);
      mu.push_back(vc::closures::muKT_eq33(pc - w, 0.01, cp));
    }
    const Outcome o = checked("correlation_length near phi_c", "correlation_length",
                              [&] { return fit_correlation_length(phi, L, s, cp); });
    if (!o.threw) CHECK(std::fabs(o.r.value[1] - 0.5) < 1e-3);
    checked("mu_KT near phi_c", "mu_KT",
            [&] { return fit_muKT(phi, I, mu, std::vector<double>(10, 0.001), cp, false); });
  }
}

TEST_CASE("stress and velocity fits on degenerate profiles", "[extremes][fit]") {
  SECTION("stress: one radius repeated") {
    std::vector<double> r(8, 1.2), y(8, 0.3), s(8, 0.01);
    const Outcome o = attempt([&] { return fit_stress(r, y, s); });
    REQUIRE(o.threw);
    CHECK(o.message.find("stress: no spread") == 0);
  }
  SECTION(
      "velocity: a flat profile (rigid rotation) and a profile spanning 30 decades, 0.1 % noise") {
    std::mt19937 rng(2);
    std::normal_distribution<double> g(0, 1);
    std::vector<double> x, u, s, u2, s2;
    for (int k = 0; k < 12; ++k) {
      x.push_back(k / 11.0);
      u.push_back(0.66 * (1 + 1e-3 * g(rng)));
      s.push_back(0.66e-3);
      const double v = std::exp(-70.0 * k / 11.0) * (1 + 1e-3 * g(rng));  // 1 .. 4e-31
      u2.push_back(v);
      s2.push_back(1e-3 * v);
    }
    const Outcome o = checked("velocity flat", "velocity", [&] { return fit_velocity(x, u, s); });
    if (!o.threw) CHECK(std::fabs(o.r.value[1]) < 4 * o.r.se[1] + 1e-9);
    const Outcome o2 =
        checked("velocity 30 decades", "velocity", [&] { return fit_velocity(x, u2, s2); });
    if (!o2.threw) CHECK(o2.r.value[1] == Approx(-70.0).epsilon(1e-3));
  }
}

// Regression of a fixed bug (common/nls.cpp, solve_nls): data that the model fits EXACTLY
// (noise-free synthetic data, e.g. v = 0.66 exp(-7 x)) were refused, either as "no
// convergence after 1 iterations" (the log-linear start already is the solution, GSL takes no
// step, and the cosine stationarity test fails on rounding-level residuals) or as "singular
// Jacobian" (the workspace Jacobian was stale). Now a start with weighted chi2 at rounding
// level counts as stationary, and the covariance uses a Jacobian evaluated at the solution.
TEST_CASE("exact (noise-free) data are fitted, not refused", "[extremes][fit]") {
  std::vector<double> x, u, s;
  for (int k = 0; k < 12; ++k) {
    x.push_back(k / 11.0);
    u.push_back(0.66 * std::exp(-7.0 * k / 11.0));
    s.push_back(0.01 * u.back());
  }
  const Outcome o = attempt([&] { return fit_velocity(x, u, s); });
  INFO(describe(o));
  REQUIRE_FALSE(o.threw);
  CHECK(o.r.value[1] == Approx(-7.0).epsilon(1e-9));
  std::vector<double> r{1.0, 1.2, 1.5, 1.8, 2.0}, y, sy(5, 0.01);
  for (double v : r) y.push_back(0.45 / (v * v));
  const Outcome os = attempt([&] { return fit_stress(r, y, sy); });  // linear in A: works
  INFO(describe(os));
  CHECK_FALSE(os.threw);
}
