// Every closure of common/closures.hpp at the edges of its domain, both closure sets
// (docs/DESIGN.md §9, §10): phi -> phi_c from below (finite and monotone up to phi_c - 1e-12,
// a vc::Error at phi_c and beyond), phi -> 0, e from 0.05 to 1, mu_p 0 and 1, and `fit curves`
// up to phi_c - 1e-12. (Hand values, divergence exponents and the domain-error messages at
// the defaults are in tests/common/test_closures.cpp.)
#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "closures.hpp"
#include "error.hpp"
#include "helpers.hpp"

using namespace vc::closures;

namespace {

struct Law {
  const char* name;
  std::function<double(double, const ClosureParams&)> f;
  int trend;  // +1 increasing towards phi_c, -1 decreasing, 0 not checked
};

// Each law as a function of phi (T, P, I at fixed values where the law needs them).
std::vector<Law> laws() {
  const double T = 1e-4, P = 100, rho = 2400, d = 1e-3, I = 0.05;
  return {
      {"g0_MA", [](double x, const ClosureParams& p) { return g0_MA(x, p); }, +1},
      {"g0_CS", [](double x, const ClosureParams& p) { return g0_CS(x, p); }, +1},
      {"g0_CSM", [](double x, const ClosureParams& p) { return g0_CSM(x, p); }, +1},
      {"f (Eq. 14)", [](double x, const ClosureParams& p) { return f_gidaspow(x, p); }, 0},
      {"H (Eq. 25)", [](double x, const ClosureParams& p) { return H(x, p); }, +1},
      {"H_CSM", [](double x, const ClosureParams& p) { return H(x, p, g0_CSM); }, +1},
      {"collisional factor",
       [](double x, const ClosureParams& p) { return collisional_factor(x, p); }, 0},
      {"J (Eq. 28)", [](double x, const ClosureParams& p) { return J(x, p); }, +1},
      {"K (Eq. 38)", [](double x, const ClosureParams& p) { return K(x, p); }, +1},
      {"eta Eq. 15",
       [=](double x, const ClosureParams& p) { return viscosity_eq15(x, T, P, rho, d, p); }, 0},
      {"eta Eq. 27",
       [=](double x, const ClosureParams& p) { return viscosity_eq27(x, T, rho, d, p); }, +1},
      {"scaled eta dense",
       [](double x, const ClosureParams& p) { return scaled_viscosity_dense(x, p); }, +1},
      {"muKT_dense", [](double x, const ClosureParams& p) { return muKT_dense(x, p); }, -1},
      {"muKT_slope", [](double x, const ClosureParams& p) { return muKT_slope(x, p); }, -1},
      {"muKT Eq. 33", [=](double x, const ClosureParams& p) { return muKT_eq33(x, I, p); }, -1},
      {"muKT Eq. 31", [=](double x, const ClosureParams& p) { return muKT_eq31(x, 0.5, I, p); }, 0},
      {"k/eta (Eq. 22)", [](double x, const ClosureParams& p) { return k_over_eta(x, p); }, 0},
      {"L/d (Eq. 43)", [](double x, const ClosureParams& p) { return correlation_length(x, p); },
       +1},
      {"chi Eq. 44",
       [=](double x, const ClosureParams& p) { return dissipation_eq44(x, T, rho, d, p); }, 0},
      {"chi Eq. 37",
       [=](double x, const ClosureParams& p) { return dissipation_eq37(x, T, rho, d, p); }, +1},
  };
}

ClosureParams set(ClosureSet s) {
  ClosureParams p;
  p.set = s;
  return p;
}

}  // namespace

TEST_CASE(
    "phi -> phi_c from below: every closure finite and monotone to phi_c - 1e-12; phi_c and beyond "
    "are errors",
    "[extremes][closures]") {
  for (ClosureSet cs : {ClosureSet::paper, ClosureSet::literature}) {
    const ClosureParams p = set(cs);
    for (const Law& law : laws()) {
      INFO(closure_set_name(cs) << " set, " << law.name);
      double prev = NAN;
      int bad_trend = 0;
      double last = NAN;
      for (int k = 1; k <= 12; ++k) {
        const double phi = p.phi_c - std::pow(10.0, -k);
        double v = NAN;
        REQUIRE_NOTHROW(v = law.f(phi, p));
        INFO("phi_c - phi = 1e-" << k << ": " << v);
        REQUIRE(std::isfinite(v));
        if (law.trend != 0 && std::isfinite(prev) && (v - prev) * law.trend < 0) ++bad_trend;
        prev = v;
        last = v;
      }
      CHECK(bad_trend == 0);
      VERBOSE("%s %s at phi_c - 1e-12: %.6g\n", closure_set_name(cs), law.name, last);
      for (double phi : {p.phi_c, p.phi_c + 1e-12, 0.7, 1.0, 2.0, double(INFINITY), double(NAN)}) {
        INFO("phi = " << phi);
        CHECK_THROWS_AS(law.f(phi, p), vc::Error);
      }
    }
  }
}

TEST_CASE("phi -> 0: finite down to 1e-12, and phi = 0 is finite or a clean error",
          "[extremes][closures]") {
  for (ClosureSet cs : {ClosureSet::paper, ClosureSet::literature}) {
    const ClosureParams p = set(cs);
    for (const Law& law : laws()) {
      INFO(closure_set_name(cs) << " set, " << law.name);
      for (int k = 1; k <= 12; ++k) {
        double v = NAN;
        REQUIRE_NOTHROW(v = law.f(std::pow(10.0, -k), p));
        REQUIRE(std::isfinite(v));
      }
      // phi = 0: f of Eq. 14 diverges (1/phi^2) -> an error; the rest is finite
      double v0 = 0;
      std::string msg;
      try {
        v0 = law.f(0.0, p);
      } catch (const vc::Error& e) { msg = e.what(); }
      CHECK(std::isfinite(v0));
      if (!msg.empty()) CHECK(msg.find("phi = 0 must be > 0") != std::string::npos);
      CHECK_THROWS_AS(law.f(-1e-12, p), vc::Error);
    }
  }
}

TEST_CASE("restitution 0.05..1 and friction 0..1: every closure finite in the dense range",
          "[extremes][closures]") {
  for (ClosureSet cs : {ClosureSet::paper, ClosureSet::literature})
    for (double e : {0.05, 0.2, 0.5, 0.8, 0.99, 1.0})
      for (double mu : {0.0, 0.2, 1.0}) {
        ClosureParams p = set(cs);
        p.e = e;
        p.mu_p = mu;
        REQUIRE_NOTHROW(validate(p));
        for (const Law& law : laws())
          for (double phi : {0.3, 0.55, 0.63, 0.6399}) {
            INFO(closure_set_name(cs)
                 << " e " << e << " mu_p " << mu << " " << law.name << " phi " << phi);
            CHECK(std::isfinite(law.f(phi, p)));
          }
        // Eq. 44's e_eff = e - 1.5 mu_p exp(-3 mu_p) goes negative for e < 0.184 (its minimum
        // over mu_p is at 1/3): returned as is, and the sink (1 - e_eff) stays >= 0.
        const double ee = e_eff(p);
        CHECK(ee == Approx(e - 1.5 * mu * std::exp(-3 * mu)));
        CHECK(1 - ee >= 0);
        CHECK(dissipation_over_eta(1e-4, 1e-3, 1.0, p) >= 0);
        if (e == 1.0 && mu == 0.0) CHECK(dissipation_over_eta(1e-4, 1e-3, 1.0, p) == 0.0);
      }
  ClosureParams p;
  p.e = 0.05;
  p.mu_p = 1.0 / 3.0;
  CHECK(e_eff(p) < 0);
  for (double e : {0.0, -0.1, 1.0000001}) {
    p.e = e;
    CHECK_THROWS_WITH(validate(p), Catch::Contains("e = "));
  }
  p = ClosureParams{};
  p.mu_p = -0.01;
  CHECK_THROWS_WITH(validate(p), Catch::Contains("mu_p"));
}

TEST_CASE("fit curves at the edges: phi_c - 1e-12 finite, phi_c and beyond a one-line error",
          "[extremes][closures][blackbox]") {
  using vc::extremes::run_tool;
  for (const char* set : {"paper", "literature"}) {
    auto r = run_tool(
        "fit", std::string("curves --phi-min 1e-9 --phi-max 0.639999999999 --n 40 --closure-set ") +
                   set + " --e 0.05 --mu_p 1");
    INFO(set << ": " << r.err);
    REQUIRE(r.code == 0);
    CHECK(vc::extremes::count_lines(r.out) == 41);
    for (const char* bad : {"nan", "inf", "NaN", "Inf"})
      CHECK(r.out.find(bad) == std::string::npos);
    // every number parses and is finite
    std::istringstream in(r.out);
    std::string line;
    std::getline(in, line);
    long cells = 0;
    while (std::getline(in, line)) {
      std::istringstream ls(line);
      for (std::string c; std::getline(ls, c, '\t');) {
        const double v = std::stod(c);
        CHECK(std::isfinite(v));
        ++cells;
      }
    }
    CHECK(cells == 40 * 14);
  }
  for (const std::string args :
       {"--phi-max 0.64", "--phi-max 0.65", "--phi-max 0.9 --phi_c 0.9 --closure-set literature",
        "--phi-min 0", "--phi-max 0.6 --phi_c 1.0", "--phi-max 0.6 --e 0"}) {
    auto r = run_tool("fit", "curves --phi-min 0.1 --n 5 " + args);
    INFO(args << ": " << r.err);
    CHECK(r.code != 0);
    CHECK(vc::extremes::count_lines(r.err) == 1);
    CHECK(r.err.find("fit: error:") == 0);
    CHECK(r.out.find("nan") == std::string::npos);
  }
}
