// Closure laws of the paper; see closures.hpp for the reconstructed equations and the two
// closure sets. Each formula below is written next to its code as reconstructed from the
// paper's text (whose PDF layout is broken).
#include "closures.hpp"

#include <cmath>
#include <cstring>

#include "error.hpp"
#include "format.hpp"

namespace vc::closures {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kPhiMA = 0.64356;  // Ma & Ahmadi's own close-packing fraction

[[noreturn]] void domain_error(const char* closure, const std::string& what) {
  throw Error(std::string("closure ") + closure + ": " + what);
}

/// phi must be finite, >= lo (or > lo if strict) and < phi_c.
void check_phi(const char* closure, double phi, const ClosureParams& p, bool strictly_positive) {
  if (!std::isfinite(phi)) domain_error(closure, "phi = " + num(phi, 10) + " is not finite");
  if (strictly_positive ? !(phi > 0.0) : !(phi >= 0.0))
    domain_error(closure,
                 "phi = " + num(phi, 10) + (strictly_positive ? " must be > 0" : " must be >= 0"));
  if (!(phi < p.phi_c))
    domain_error(closure, "phi = " + num(phi, 10) + " >= phi_c = " + num(p.phi_c, 10) +
                              " (divergence at close packing)");
}

void check_T(const char* closure, double T) {
  if (!(T > 0.0) || !std::isfinite(T))
    domain_error(closure, "granular temperature T = " + num(T, 10) + " must be > 0 and finite");
}

void check_positive(const char* closure, const char* name, double v) {
  if (!(v > 0.0) || !std::isfinite(v))
    domain_error(closure, std::string(name) + " = " + num(v, 10) + " must be > 0 and finite");
}

void check_result(const char* closure, double phi, double v) {
  if (!std::isfinite(v))
    domain_error(closure, "non-finite value at phi = " + num(phi, 10) + " (outside its domain)");
}

double g0_of(const char* closure, G0 g0, double phi, const ClosureParams& p) {
  if (!g0) domain_error(closure, "no radial distribution function given");
  double g = g0(phi, p);
  if (!(g > 0.0) || !std::isfinite(g))
    domain_error(closure, "g0(" + num(phi, 10) + ") = " + num(g, 10) + " must be > 0 and finite");
  return g;
}

// phi checked for `closure` (allow_zero: whether phi = 0 is in its domain), then g0(phi)
double g0_checked(const char* closure, G0 g0, double phi, const ClosureParams& p, bool allow_zero) {
  check_phi(closure, phi, p, allow_zero);
  return g0_of(closure, g0, phi, p);
}

}  // namespace

ClosureSet parse_closure_set(const char* name) {
  if (std::strcmp(name, "paper") == 0) return ClosureSet::paper;
  if (std::strcmp(name, "literature") == 0) return ClosureSet::literature;
  throw Error(std::string("unknown closure set '") + name + "' (paper | literature)");
}

const char* closure_set_name(ClosureSet s) {
  return s == ClosureSet::paper ? "paper" : "literature";
}

void validate(const ClosureParams& p) {
  auto bad = [](const char* n, double v, const char* rule) {
    throw Error(std::string("closure parameter ") + n + " = " + num(v, 10) + " " + rule);
  };
  if (!(p.e > 0.0 && p.e <= 1.0)) bad("e", p.e, "must be in (0, 1]");
  if (!(p.mu_p >= 0.0) || !std::isfinite(p.mu_p)) bad("mu_p", p.mu_p, "must be >= 0");
  if (!(p.phi_c > 0.0 && p.phi_c < 1.0)) bad("phi_c", p.phi_c, "must be in (0, 1)");
  if (!(p.a >= 0.0) || !std::isfinite(p.a)) bad("a", p.a, "must be >= 0");
  if (!std::isfinite(p.b)) bad("b", p.b, "must be finite");
  if (!(p.alpha1 >= 0.0) || !std::isfinite(p.alpha1)) bad("alpha1", p.alpha1, "must be >= 0");
  if (!std::isfinite(p.alpha3)) bad("alpha3", p.alpha3, "must be finite");
  if (!std::isfinite(p.b2)) bad("b2", p.b2, "must be finite");
}

// ---- radial distribution functions -------------------------------------------------------

// Printed under Eq. 14 (it is Ma-Ahmadi's Z = 1 + 4 phi g0, with phi_c for 0.64356):
//   g0 = 1 + 4 phi (1 + 2.5 phi + 4.5904 phi^2 + 4.515439 phi^3) / (1 - (phi/phi_c)^3)^0.67802
double g0_MA_printed(double phi, const ClosureParams& p) {
  check_phi("g0_MA (printed under Eq. 14)", phi, p, false);
  double poly = 1.0 + phi * (2.5 + phi * (4.5904 + phi * 4.515439));
  double den = std::pow(1.0 - std::pow(phi / p.phi_c, 3), 0.67802);
  double g = 1.0 + 4.0 * phi * poly / den;
  check_result("g0_MA (printed under Eq. 14)", phi, g);
  return g;
}

// Ma & Ahmadi (1986): g0 = (1 + 2.5 phi + 4.5904 phi^2 + 4.515439 phi^3)
//                          / (1 - (phi/0.64356)^3)^0.678021
double g0_MA_literature(double phi, const ClosureParams& p) {
  check_phi("g0_MA (Ma-Ahmadi 1986)", phi, p, false);
  if (!(phi < kPhiMA))
    domain_error("g0_MA (Ma-Ahmadi 1986)",
                 "phi = " + num(phi, 10) + " >= 0.64356 (Ma-Ahmadi close packing)");
  double poly = 1.0 + phi * (2.5 + phi * (4.5904 + phi * 4.515439));
  double g = poly / std::pow(1.0 - std::pow(phi / kPhiMA, 3), 0.678021);
  check_result("g0_MA (Ma-Ahmadi 1986)", phi, g);
  return g;
}

double g0_MA(double phi, const ClosureParams& p) {
  return p.set == ClosureSet::paper ? g0_MA_printed(phi, p) : g0_MA_literature(phi, p);
}

// The forms of Eqs. 26 and 34: g0 = (1 - phi/2)/den + alpha1 phi^2/(phi_c - phi)^k, the
// dilute Carnahan-Starling-like part over den and the divergence at phi_c with exponent k.
double g0_cs_form(const char* what, double phi, const ClosureParams& p, double den, double k) {
  check_phi(what, phi, p, false);
  double g = (1.0 - 0.5 * phi) / den + p.alpha1 * phi * phi / std::pow(p.phi_c - phi, k);
  check_result(what, phi, g);
  return g;
}

// Eq. 26 as printed: den = 1 - phi^3, k = 3/2
double g0_CS_printed(double phi, const ClosureParams& p) {
  return g0_cs_form("g0_CS (Eq. 26, printed)", phi, p, 1.0 - phi * phi * phi, 1.5);
}

// Eq. 26 as Chialvo-Sundaresan: den = (1 - phi)^3, k = 3/2
double g0_CS_corrected(double phi, const ClosureParams& p) {
  return g0_cs_form("g0_CS (Eq. 26)", phi, p, std::pow(1.0 - phi, 3), 1.5);
}

double g0_CS(double phi, const ClosureParams& p) {
  return p.set == ClosureSet::paper ? g0_CS_printed(phi, p) : g0_CS_corrected(phi, p);
}

// Eq. 34: g0_CSM, den = (1 - phi)^3, k = 3
double g0_CSM(double phi, const ClosureParams& p) {
  return g0_cs_form("g0_CSM (Eq. 34)", phi, p, std::pow(1.0 - phi, 3), 3.0);
}

// ---- kinetic-theory functions --------------------------------------------------------------

// Eq. 14 (Gidaspow):
//   f(phi, e) = 1.016 (5 pi/96) (1 + (4/5)(1+e) phi g0)(1 + (8/5) phi g0) / (phi^2 g0)
//               + (4/5) g0 (1+e)
double f_gidaspow(double phi, const ClosureParams& p, G0 g0) {
  const char* name = "f (Eq. 14)";
  const double g = g0_checked(name, g0, phi, p, true);
  double first = 1.016 * (5.0 * kPi / 96.0) * (1.0 + 0.8 * (1.0 + p.e) * phi * g) *
                 (1.0 + 1.6 * phi * g) / (phi * phi * g);
  double f = first + 0.8 * g * (1.0 + p.e);
  check_result(name, phi, f);
  return f;
}

// Eq. 25: H(phi, e) = phi [1 + 2 (1+e) phi g0]
double H(double phi, const ClosureParams& p, G0 g0) {
  const char* name = "H (Eq. 25)";
  const double g = g0_checked(name, g0, phi, p, false);
  return phi * (1.0 + 2.0 * (1.0 + p.e) * phi * g);
}

// eta_2 = rho_p d phi sqrt(T/pi) f (Eq. 15 as printed) or rho_p d phi^2 sqrt(T/pi) f
// (literature: the right dilute limit with Eq. 14's 1/phi^2).
double collisional_factor(double phi, const ClosureParams& p, G0 g0) {
  double f = f_gidaspow(phi, p, g0);
  return (p.set == ClosureSet::paper ? phi : phi * phi) * f;
}

// Eq. 28: J(phi, e) = a H (1 - phi/phi_c)^(-b) + phi f/sqrt(pi)   [literature: phi^2 f]
double J(double phi, const ClosureParams& p, G0 g0_f, G0 g0_H) {
  const char* name = "J (Eq. 28)";
  check_phi(name, phi, p, true);
  double j = p.a * H(phi, p, g0_H) * std::pow(1.0 - phi / p.phi_c, -p.b) +
             collisional_factor(phi, p, g0_f) / std::sqrt(kPi);
  check_result(name, phi, j);
  return j;
}

// Eq. 38: K(phi, e) = (12/sqrt(pi)) phi^2 g0 (1 - e^2)
double K(double phi, const ClosureParams& p, G0 g0) {
  const char* name = "K (Eq. 38)";
  const double g = g0_checked(name, g0, phi, p, false);
  return 12.0 / std::sqrt(kPi) * phi * phi * g * (1.0 - p.e * p.e);
}

// ---- viscosity -----------------------------------------------------------------------------

// Eq. 15: eta = a P d/sqrt(T) (1 - phi/phi_c)^(-b) + rho_p d phi sqrt(T/pi) f(phi, e)
double viscosity_eq15(double phi, double T, double P, double rho_p, double d,
                      const ClosureParams& p, G0 g0) {
  const char* name = "viscosity (Eq. 15)";
  check_phi(name, phi, p, true);
  check_T(name, T);
  if (!(P >= 0.0) || !std::isfinite(P))
    domain_error(name, "pressure P = " + num(P, 10) + " must be >= 0");
  check_positive(name, "rho_p", rho_p);
  check_positive(name, "d", d);
  double eta1 = p.a * P * d / std::sqrt(T) * std::pow(1.0 - phi / p.phi_c, -p.b);
  double eta2 = rho_p * d * std::sqrt(T / kPi) * collisional_factor(phi, p, g0);
  double eta = eta1 + eta2;
  check_result(name, phi, eta);
  return eta;
}

// Eq. 27: eta = rho_p d J(phi, e) T^(1/2)
double viscosity_eq27(double phi, double T, double rho_p, double d, const ClosureParams& p, G0 g0) {
  const char* name = "viscosity (Eq. 27)";
  check_T(name, T);
  check_positive(name, "rho_p", rho_p);
  check_positive(name, "d", d);
  return rho_p * d * J(phi, p, g0, g0) * std::sqrt(T);
}

// Fig. 7: eta sqrt(T)/(P d) = a (1 - phi/phi_c)^(-b)
double scaled_viscosity_dense(double phi, const ClosureParams& p) {
  const char* name = "scaled viscosity (Eq. 15, first term)";
  check_phi(name, phi, p, false);
  return p.a * std::pow(1.0 - phi / p.phi_c, -p.b);
}

// ---- effective friction ----------------------------------------------------------------------

// Eq. 1: mu(I) = mu_s + (mu_g - mu_s)/(I0/I + 1) = mu_s + dmu I/(I0 + I)
double mu_I(double I, double mu_s, double dmu, double I0) {
  const char* name = "mu(I) (Eq. 1)";
  if (!(I >= 0.0) || !std::isfinite(I))
    domain_error(name, "inertial number I = " + num(I, 10) + " must be >= 0");
  if (!(I0 > 0.0) || !std::isfinite(I0)) domain_error(name, "I0 = " + num(I0, 10) + " must be > 0");
  return mu_s + dmu * I / (I0 + I);
}

// Eq. 31: mu_KT = a (1 - phi/phi_c)^(-b) gamma_dot d/sqrt(T) + phi f/(sqrt(pi) H) I
double muKT_eq31(double phi, double gd_over_sqrtT, double I, const ClosureParams& p, G0 g0_f,
                 G0 g0_H) {
  const char* name = "mu_KT (Eq. 31)";
  check_phi(name, phi, p, true);
  if (!(gd_over_sqrtT >= 0.0) || !std::isfinite(gd_over_sqrtT))
    domain_error(name, "gamma_dot d/sqrt(T) = " + num(gd_over_sqrtT, 10) + " must be >= 0");
  if (!(I >= 0.0) || !std::isfinite(I)) domain_error(name, "I = " + num(I, 10) + " must be >= 0");
  return p.a * std::pow(1.0 - phi / p.phi_c, -p.b) * gd_over_sqrtT +
         muKT_slope(phi, p, g0_f, g0_H) * I;
}

// Eq. 33, first term: alpha3 (phi_c - phi)^b2
double muKT_dense(double phi, const ClosureParams& p) {
  const char* name = "mu_KT dense term (Eq. 33)";
  check_phi(name, phi, p, false);
  return p.alpha3 * std::pow(p.phi_c - phi, p.b2);
}

// Eq. 33, coefficient of I: phi f(phi, e)/(sqrt(pi) H(phi, e))   [literature: phi^2 f]
double muKT_slope(double phi, const ClosureParams& p, G0 g0_f, G0 g0_H) {
  const char* name = "mu_KT slope (Eq. 33)";
  check_phi(name, phi, p, true);
  double s = collisional_factor(phi, p, g0_f) / (std::sqrt(kPi) * H(phi, p, g0_H));
  check_result(name, phi, s);
  return s;
}

// Eq. 33: mu_KT = alpha3 (phi_c - phi)^b2 + phi f/(sqrt(pi) H) I
double muKT_eq33(double phi, double I, const ClosureParams& p, G0 g0_f, G0 g0_H) {
  const char* name = "mu_KT (Eq. 33)";
  if (!(I >= 0.0) || !std::isfinite(I)) domain_error(name, "I = " + num(I, 10) + " must be >= 0");
  return muKT_dense(phi, p) + muKT_slope(phi, p, g0_f, g0_H) * I;
}

// ---- energy equation ---------------------------------------------------------------------------

// Eq. 22 (Savage): k/eta = 2 [1 + (pi/4)(G^-2 + 3 G^-1 + 9/4)] / [1 + (pi/8)(G^-2 + 2 G^-1 + 1)],
// G = phi g0. Limits: 4 as G -> 0, 2 (1 + 9 pi/16)/(1 + pi/8) = 3.9738 as G -> infinity.
double k_over_eta(double phi, const ClosureParams& p, G0 g0) {
  const char* name = "k/eta (Eq. 22)";
  double G = phi * g0_checked(name, g0, phi, p, true);
  double gi = 1.0 / G;
  double num_ = 2.0 * (1.0 + 0.25 * kPi * (gi * gi + 3.0 * gi + 2.25));
  double den = 1.0 + 0.125 * kPi * (gi * gi + 2.0 * gi + 1.0);
  double r = num_ / den;
  check_result(name, phi, r);
  return r;
}

// Eq. 43: L_DEM/d = ((phi_c - 0.45)/(phi_c - phi))^(1/2)
double correlation_length(double phi, const ClosureParams& p) {
  const char* name = "correlation length (Eq. 43)";
  check_phi(name, phi, p, false);
  if (!(p.phi_c > 0.45))
    domain_error(name, "phi_c = " + num(p.phi_c, 10) + " must exceed 0.45 for Eq. 43");
  return std::sqrt((p.phi_c - 0.45) / (p.phi_c - phi));
}

// Under Eq. 44 (Chialvo-Sundaresan): e_eff = e - (3/2) mu_p exp(-3 mu_p)
double e_eff(const ClosureParams& p) {
  if (!(p.e > 0.0 && p.e <= 1.0))
    domain_error("e_eff (Eq. 44)", "e = " + num(p.e, 10) + " must be in (0, 1]");
  if (!(p.mu_p >= 0.0) || !std::isfinite(p.mu_p))
    domain_error("e_eff (Eq. 44)", "mu_p = " + num(p.mu_p, 10) + " must be >= 0");
  return p.e - 1.5 * p.mu_p * std::exp(-3.0 * p.mu_p);
}

// Eq. 44: chi = rho_p/L_DEM J(phi, e) (1 - e_eff) T^(3/2), L_DEM = d (Eq. 43)
double dissipation_eq44(double phi, double T, double rho_p, double d, const ClosureParams& p,
                        G0 g0) {
  const char* name = "dissipation (Eq. 44)";
  check_T(name, T);
  check_positive(name, "rho_p", rho_p);
  check_positive(name, "d", d);
  double L = d * correlation_length(phi, p);
  return rho_p / L * J(phi, p, g0, g0) * (1.0 - e_eff(p)) * T * std::sqrt(T);
}

// chi/eta with Eq. 27: (rho_p J (1-e_eff) T^1.5 / L) / (rho_p d J sqrt(T)) = (1-e_eff) T/(L d)
double dissipation_over_eta(double T, double d, double L_over_d, const ClosureParams& p) {
  const char* name = "dissipation/eta (Eq. 44 / Eq. 27)";
  if (!(T >= 0.0) || !std::isfinite(T)) domain_error(name, "T = " + num(T, 10) + " must be >= 0");
  check_positive(name, "d", d);
  check_positive(name, "L/d", L_over_d);
  return (1.0 - e_eff(p)) * T / (L_over_d * d * d);
}

// Eq. 37: chi = rho_p/d K(phi, e) T^(3/2)
double dissipation_eq37(double phi, double T, double rho_p, double d, const ClosureParams& p,
                        G0 g0) {
  const char* name = "dissipation (Eq. 37)";
  check_T(name, T);
  check_positive(name, "rho_p", rho_p);
  check_positive(name, "d", d);
  return rho_p / d * K(phi, p, g0) * T * std::sqrt(T);
}

}  // namespace vc::closures
