// Unit tests of common/closures: hand-computed values (arithmetic in the comments), limits
// (dilute phi -> 0, divergence at phi_c, e -> 1), domain errors, both closure sets.
#include <catch2/catch.hpp>
#include <cmath>
#include <string>

#include "closures.hpp"
#include "error.hpp"

using namespace vc::closures;
using Catch::Matchers::Contains;

namespace {
const double kPi = 3.14159265358979323846;
ClosureParams paper() { return ClosureParams{}; }  // e 0.8, mu_p 0.2, phi_c 0.64, a 0.0085, ...
ClosureParams lit() {
  ClosureParams p;
  p.set = ClosureSet::literature;
  return p;
}
/// Local log-slope d ln F / d ln(phi_c - phi) at phi_c - eps.
template <class F>
double log_slope(F f, double phi_c, double eps) {
  double e1 = eps, e2 = eps * 1.01;
  return std::log(f(phi_c - e2) / f(phi_c - e1)) / std::log(e2 / e1);
}
}  // namespace

TEST_CASE("closures at phi = 0.3, paper set, by hand", "[unit][closures]") {
  const auto p = paper();
  const double phi = 0.3;
  // g0_MA (printed): poly = 1 + 2.5*0.3 + 4.5904*0.09 + 4.515439*0.027 = 2.285052853;
  // (0.3/0.64)^3 = 0.1029968262; (1 - 0.1029968262)^0.67802 = 0.9289522140;
  // g0 = 1 + 4*0.3*2.285052853/0.9289522140 = 1 + 2.951780923 = 3.951780923.
  CHECK(g0_MA(phi, p) == Approx(3.951780923).epsilon(1e-9));
  // g0_CS (corrected): 0.85/0.7^3 = 0.85/0.343 = 2.478134111; 0.58*0.09/0.34^1.5 =
  // 0.0522/0.1982524 = 0.2633007690; sum 2.741434880.
  CHECK(g0_CS_corrected(phi, p) == Approx(2.741434880).epsilon(1e-9));
  // g0_CS (printed, 1 - phi^3): 0.85/0.973 = 0.8735868448; + 0.2633007690 = 1.136887614.
  CHECK(g0_CS_printed(phi, p) == Approx(1.136887614).epsilon(1e-9));
  CHECK(g0_CS(phi, p) == Approx(1.136887614).epsilon(1e-9));
  // g0_CSM: 2.478134111 + 0.0522/0.34^3 = 2.478134111 + 0.0522/0.039304 = 2.478134111 +
  // 1.328109098 = 3.806243209.
  CHECK(g0_CSM(phi, p) == Approx(3.806243209).epsilon(1e-9));
  // f (Eq. 14): phi g0 = 1.185534277; A = 1 + 0.8*1.8*1.185534277 = 2.707169359;
  // B = 1 + 1.6*1.185534277 = 2.896854843; 1.016*5 pi/96 = 0.1662426113;
  // first = 0.1662426113*2.707169359*2.896854843/(0.09*3.951780923) = 3.665634352;
  // second = 0.8*3.951780923*1.8 = 5.690564529; f = 9.356198882.
  CHECK(f_gidaspow(phi, p) == Approx(9.356198882).epsilon(1e-9));
  // H (Eq. 25) = 0.3*(1 + 2*1.8*1.185534277) = 0.3*5.267923397 = 1.580377019.
  CHECK(H(phi, p) == Approx(1.580377019).epsilon(1e-9));
  // K (Eq. 38) = 12/sqrt(pi) * 0.09 * 3.951780923 * (1 - 0.64) = 6.770275 * 0.12803770 =
  // 0.8668504526.
  CHECK(K(phi, p) == Approx(0.8668504526).epsilon(1e-9));
  // J (Eq. 28): (1 - 0.3/0.64)^-1.367 = 0.53125^-1.367 = 2.374194775;
  // a H (.) = 0.0085*1.580377019*2.374194775 = 0.03189304432; phi f/sqrt(pi) =
  // 0.3*9.356198882/1.772453851 = 1.583600985; J = 1.615494030.
  CHECK(J(phi, p) == Approx(1.615494030).epsilon(1e-9));
  // muKT_dense = 0.68*0.34^0.233 = 0.68*0.7777402720 = 0.5288633850.
  CHECK(muKT_dense(phi, p) == Approx(0.5288633850).epsilon(1e-9));
  // H_CSM = 0.3*(1 + 3.6*0.3*3.806243209) = 1.533222800; slope = 0.3*9.356198882/(sqrt(pi)*
  // 1.533222800) = 2.806859665/2.717571 = 1.032857707.
  CHECK(H(phi, p, g0_CSM) == Approx(1.533222800).epsilon(1e-9));
  CHECK(muKT_slope(phi, p) == Approx(1.032857707).epsilon(1e-9));
  // Eq. 33 at I = 0.1: 0.5288633850 + 0.1032857707 = 0.6321491557.
  CHECK(muKT_eq33(phi, 0.1, p) == Approx(0.6321491557).epsilon(1e-9));
  // k/eta (Eq. 22): G = 1.185534277, 1/G = 0.8434979; num = 2(1 + pi/4 (0.7114887 + 2.5304937
  // + 2.25)) = 10.627193; den = 1 + pi/8 (0.7114887 + 1.6869958 + 1) = 2.334689; 4.551902554.
  CHECK(k_over_eta(phi, p) == Approx(4.551902554).epsilon(1e-9));
  // Eq. 43: sqrt((0.64 - 0.45)/(0.64 - 0.3)) = sqrt(0.19/0.34) = 0.7475450016.
  CHECK(correlation_length(phi, p) == Approx(0.7475450016).epsilon(1e-9));
  // e_eff = 0.8 - 1.5*0.2*exp(-0.6) = 0.8 - 0.3*0.5488116361 = 0.6353565092.
  CHECK(e_eff(p) == Approx(0.6353565092).epsilon(1e-9));
  // Eq. 1 at I = 0.1 with the paper's parameters: tan(20.1 deg) = 0.3659480332;
  // + 0.4438*0.1/(0.55 + 0.1) = 0.06827692308 -> 0.4342249563.
  CHECK(mu_I(0.1, std::tan(20.1 * kPi / 180), 0.4438, 0.55) == Approx(0.4342249563).epsilon(1e-9));
}

TEST_CASE("dimensional laws are consistent with their parts", "[unit][closures]") {
  const auto p = paper();
  const double phi = 0.5, T = 1e-4, rho = 2400, d = 1e-3;
  const double P = rho * H(phi, p) * T;  // Eq. 24
  // Eq. 15 with P = rho_p H T is Eq. 27.
  CHECK(viscosity_eq15(phi, T, P, rho, d, p) ==
        Approx(viscosity_eq27(phi, T, rho, d, p)).epsilon(1e-12));
  // Eq. 44: rho_p/(d L/d) J (1 - e_eff) T^1.5, and chi/eta = (1 - e_eff) T/(L d).
  double chi = dissipation_eq44(phi, T, rho, d, p);
  double L = correlation_length(phi, p);
  CHECK(chi ==
        Approx(rho / (d * L) * J(phi, p) * (1 - e_eff(p)) * std::pow(T, 1.5)).epsilon(1e-12));
  CHECK(chi / viscosity_eq27(phi, T, rho, d, p) ==
        Approx(dissipation_over_eta(T, d, L, p)).epsilon(1e-12));
  // Eq. 37 with Eq. 38.
  CHECK(dissipation_eq37(phi, T, rho, d, p) ==
        Approx(rho / d * K(phi, p) * std::pow(T, 1.5)).epsilon(1e-12));
  // Eq. 31 with gamma_dot d/sqrt(T) = I sqrt(H) reduces to J/H * gamma_dot d / sqrt(T) (Eq. 30).
  double gd = 0.05, I = gd / std::sqrt(H(phi, p));
  CHECK(muKT_eq31(phi, gd, I, p, g0_MA, g0_MA) ==
        Approx(p.a * std::pow(1 - phi / p.phi_c, -p.b) * gd +
               phi * f_gidaspow(phi, p) / (std::sqrt(kPi) * H(phi, p)) * I));
  CHECK(scaled_viscosity_dense(phi, p) == Approx(0.0085 * std::pow(1 - 0.5 / 0.64, -1.367)));
}

TEST_CASE("dilute limit phi -> 0", "[unit][closures][limits]") {
  for (auto p : {paper(), lit()}) {
    const double phi = 1e-7;
    CHECK(g0_MA(phi, p) == Approx(1.0).epsilon(1e-5));
    CHECK(g0_CSM(phi, p) == Approx(1.0).epsilon(1e-5));
    CHECK(g0_CS(phi, p) == Approx(1.0).epsilon(1e-5));
    CHECK(H(phi, p) / phi == Approx(1.0).epsilon(1e-5));  // ideal gas P = rho phi T
    CHECK(K(phi, p) / (phi * phi) == Approx(12 / std::sqrt(kPi) * (1 - 0.64)).epsilon(1e-5));
    // Chapman-Enskog: phi^2 f -> 1.016 (5 pi/96).
    CHECK(phi * phi * f_gidaspow(phi, p) == Approx(1.016 * 5 * kPi / 96).epsilon(1e-5));
    CHECK(k_over_eta(phi, p) == Approx(4.0).epsilon(1e-5));  // G -> 0: 2 (pi/4)/(pi/8)
  }
  // Literature set: eta -> 1.016 (5 pi/96) rho d sqrt(T/pi), independent of phi (no pressure).
  const double T = 1e-3, rho = 2400, d = 1e-3;
  double eta0 = 1.016 * 5 * kPi / 96 * rho * d * std::sqrt(T / kPi);
  CHECK(viscosity_eq15(1e-7, T, 0.0, rho, d, lit()) == Approx(eta0).epsilon(1e-5));
  // Paper set (phi f as printed): eta_2 grows like 1/phi -- the erratum the literature set fixes.
  CHECK(viscosity_eq15(1e-7, T, 0.0, rho, d, paper()) == Approx(eta0 / 1e-7).epsilon(1e-5));
}

TEST_CASE("divergences as phi -> phi_c", "[unit][closures][limits]") {
  const auto p = paper();
  const double pc = p.phi_c;
  // (1 - (phi/phi_c)^3)^-0.67802 ~ (3 (phi_c - phi)/phi_c)^-0.67802
  CHECK(log_slope([&](double x) { return g0_MA(x, p); }, pc, 1e-7) ==
        Approx(-0.67802).epsilon(1e-4));
  CHECK(log_slope([&](double x) { return g0_CSM(x, p); }, pc, 1e-7) == Approx(-3.0).epsilon(1e-4));
  CHECK(log_slope([&](double x) { return g0_CS_corrected(x, p); }, pc, 1e-8) ==
        Approx(-1.5).epsilon(1e-4));
  CHECK(log_slope([&](double x) { return scaled_viscosity_dense(x, p); }, pc, 1e-6) ==
        Approx(-p.b).epsilon(1e-6));
  CHECK(log_slope([&](double x) { return correlation_length(x, p); }, pc, 1e-6) ==
        Approx(-0.5).epsilon(1e-6));
  // J ~ a H (.)^-b with H ~ g0: exponent -(b + 0.67802)
  CHECK(log_slope([&](double x) { return J(x, p); }, pc, 1e-9) ==
        Approx(-(p.b + 0.67802)).epsilon(1e-3));
  // mu_KT dense term vanishes like (phi_c - phi)^b2; its I-slope vanishes (H_CSM diverges).
  CHECK(muKT_dense(pc - 1e-12, p) < 0.68 * std::pow(1e-12, 0.233) * 1.0001);
  CHECK(muKT_slope(pc - 1e-6, p) < 1e-6);
  // k/eta -> 2 (1 + 9 pi/16)/(1 + pi/8) = 3.973788601 (G -> infinity).
  CHECK(k_over_eta(pc - 1e-12, p) == Approx(3.973788601).epsilon(1e-6));
  // The literature g0 diverges at Ma-Ahmadi's 0.64356: with phi_c = 0.65 it is still an error
  // there.
  auto q = lit();
  q.phi_c = 0.65;
  CHECK_THROWS_WITH(g0_MA(0.644, q), Contains("0.64356"));
  CHECK(std::isfinite(g0_MA(0.6435, q)));
}

TEST_CASE("elastic limit e -> 1", "[unit][closures][limits]") {
  auto p = paper();
  p.e = 1.0;
  CHECK(K(0.5, p) == 0.0);  // no collisional dissipation
  p.mu_p = 0.0;
  CHECK(e_eff(p) == 1.0);
  CHECK(dissipation_eq44(0.5, 1e-4, 2400, 1e-3, p) == 0.0);
  // f and H at e = 1: H = phi (1 + 4 phi g0)
  double g = g0_MA(0.5, p);
  CHECK(H(0.5, p) == Approx(0.5 * (1 + 4 * 0.5 * g)));
}

TEST_CASE("domain errors name the closure, never NaN", "[unit][closures][errors]") {
  const auto p = paper();
  CHECK_THROWS_AS(g0_MA(0.64, p), vc::Error);
  CHECK_THROWS_WITH(g0_MA(0.64, p), Contains("g0_MA") && Contains("phi_c"));
  CHECK_THROWS_WITH(g0_CSM(0.7, p), Contains("g0_CSM (Eq. 34)"));
  CHECK_THROWS_WITH(g0_CS(0.64, p), Contains("Eq. 26"));
  CHECK_THROWS_WITH(f_gidaspow(0.0, p), Contains("f (Eq. 14)") && Contains("> 0"));
  CHECK_THROWS_WITH(H(-0.1, p), Contains("H (Eq. 25)"));
  CHECK_THROWS_WITH(J(0.65, p), Contains("Eq. 28"));
  CHECK_THROWS_WITH(K(NAN, p), Contains("K (Eq. 38)") && Contains("not finite"));
  CHECK_THROWS_WITH(k_over_eta(0.64, p), Contains("k/eta (Eq. 22)"));
  CHECK_THROWS_WITH(correlation_length(0.64, p), Contains("Eq. 43"));
  CHECK_THROWS_WITH(muKT_dense(0.641, p), Contains("Eq. 33"));
  CHECK_THROWS_WITH(muKT_eq33(0.5, -1.0, p), Contains("Eq. 33"));
  CHECK_THROWS_WITH(viscosity_eq15(0.5, 0.0, 1.0, 2400, 1e-3, p),
                    Contains("Eq. 15") && Contains("T"));
  CHECK_THROWS_WITH(viscosity_eq27(0.64, 1e-4, 2400, 1e-3, p), Contains("Eq. 2"));
  CHECK_THROWS_WITH(dissipation_eq44(0.5, -1, 2400, 1e-3, p), Contains("Eq. 44"));
  CHECK_THROWS_WITH(mu_I(-0.1, 0.3, 0.4, 0.5), Contains("Eq. 1"));
  CHECK_THROWS_WITH(mu_I(0.1, 0.3, 0.4, 0.0), Contains("I0"));
  auto q = p;
  q.e = 1.2;
  CHECK_THROWS_WITH(validate(q), Contains("e = 1.2"));
  q = p;
  q.phi_c = 1.0;
  CHECK_THROWS_WITH(validate(q), Contains("phi_c"));
  CHECK_THROWS_WITH(parse_closure_set("printed"), Contains("paper | literature"));
  CHECK(parse_closure_set("literature") == ClosureSet::literature);
  // Just below phi_c every closure is finite.
  for (double phi : {0.639, 0.6399999}) {
    CHECK(std::isfinite(J(phi, p)));
    CHECK(std::isfinite(muKT_eq33(phi, 0.1, p)));
    CHECK(std::isfinite(k_over_eta(phi, p)));
  }
}

TEST_CASE("literature set: corrected forms", "[unit][closures]") {
  const auto p = lit();
  const double phi = 0.3;
  // Ma-Ahmadi g0 = 2.285052853/(1 - (0.3/0.64356)^3)^0.678021; (0.3/0.64356)^3 = 0.1012970120;
  // 0.8987029880^0.678021 = 0.9301378; g0 = 2.456662236. Z = 1 + 4 phi g0 ~ printed form.
  CHECK(g0_MA(phi, p) == Approx(2.456662236).epsilon(1e-9));
  CHECK(g0_CS(phi, p) == Approx(2.741434880).epsilon(1e-9));  // (1 - phi)^3
  CHECK(g0_CSM(phi, p) == Approx(g0_CSM(phi, paper())));      // same in both sets
  // Collisional factor phi^2 f in J and the mu_KT slope.
  double f = f_gidaspow(phi, p);
  CHECK(J(phi, p) == Approx(p.a * H(phi, p) * std::pow(1 - phi / 0.64, -1.367) +
                            phi * phi * f / std::sqrt(kPi)));
  CHECK(muKT_slope(phi, p) == Approx(phi * phi * f / (std::sqrt(kPi) * H(phi, p, g0_CSM))));
}
