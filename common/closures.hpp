// The closure laws of the paper (sections 3-6), one implementation used by `fit` and by
// `solve_profile`. Every law takes its radial distribution function g0 as an argument, so it
// can be evaluated with any g0 (docs/DESIGN.md §9). Inputs outside a law's domain (phi < 0,
// phi >= phi_c, T <= 0, e outside (0, 1], ...) throw vc::Error naming the closure and the
// offending value; no function here returns NaN or infinity for finite in-domain input.
//
// Two closure sets (docs/DESIGN.md §9, the errata):
//  * paper (default): the formulas as printed in the paper (they produced its fitted numbers):
//      - "Ma-Ahmadi g0" printed under Eq. 14, which is really Ma-Ahmadi's compressibility
//        factor Z = 1 + 4 phi g0;
//      - Eq. 26 with (1 - phi^3) in the denominator;
//      - Eq. 15 / 28 / 31 / 33 with phi f(phi, e) in the collisional viscosity.
//  * literature: the corrected forms everywhere:
//      - Ma-Ahmadi g0 = (1 + 2.5 phi + 4.5904 phi^2 + 4.515439 phi^3)
//                       / (1 - (phi/0.64356)^3)^0.678021;
//      - Eq. 26 with (1 - phi)^3 (Chialvo-Sundaresan);
//      - phi^2 f(phi, e) in the collisional viscosity (gives the Chapman-Enskog dilute limit
//        eta -> 1.016 (5 pi/96) rho_p d sqrt(T/pi) with Eq. 14's f).
// Everything else is common to both sets.
#pragma once

namespace vc::closures {

enum class ClosureSet { paper, literature };

/// "paper" / "literature" -> ClosureSet; anything else is a vc::Error.
ClosureSet parse_closure_set(const char* name);
const char* closure_set_name(ClosureSet s);

/// Material and model constants of the closures (the paper's values). All dimensionless.
struct ClosureParams {
  double e = 0.8;        // normal coefficient of restitution, (0, 1]
  double mu_p = 0.2;     // particle sliding friction coefficient, >= 0
  double phi_c = 0.64;   // critical (random close packing) solid fraction, (0, 1)
  double a = 0.0085;     // Eq. 15 amplitude of the dense viscosity
  double b = 1.367;      // Eq. 15 divergence exponent of the dense viscosity
  double alpha1 = 0.58;  // Eqs. 26 / 34 amplitude of the dense g0 correction
  double alpha3 = 0.68;  // Eq. 33 amplitude of the rate-independent friction
  double b2 = 0.233;     // Eq. 33 exponent of the rate-independent friction
  ClosureSet set = ClosureSet::paper;
};

/// Checks e, mu_p, phi_c, b, ... for sanity; throws vc::Error naming the parameter.
void validate(const ClosureParams& p);

/// A radial distribution function g0(phi).
using G0 = double (*)(double phi, const ClosureParams& p);

// ---- radial distribution functions -------------------------------------------------------
/// Ma-Ahmadi g0 of the active set (paper: printed form; literature: true g0).
double g0_MA(double phi, const ClosureParams& p);
/// As printed under Eq. 14: 1 + 4 phi (1 + 2.5 phi + 4.5904 phi^2 + 4.515439 phi^3)
///                          / (1 - (phi/phi_c)^3)^0.67802.
double g0_MA_printed(double phi, const ClosureParams& p);
/// Ma & Ahmadi (1986): (1 + 2.5 phi + 4.5904 phi^2 + 4.515439 phi^3)
///                     / (1 - (phi/0.64356)^3)^0.678021 (domain phi < min(phi_c, 0.64356)).
double g0_MA_literature(double phi, const ClosureParams& p);
/// Eq. 26 (Chialvo-Sundaresan) of the active set.
double g0_CS(double phi, const ClosureParams& p);
/// Eq. 26 as printed: (1 - phi/2)/(1 - phi^3) + alpha1 phi^2/(phi_c - phi)^(3/2).
double g0_CS_printed(double phi, const ClosureParams& p);
/// Eq. 26 corrected: (1 - phi/2)/(1 - phi)^3 + alpha1 phi^2/(phi_c - phi)^(3/2)
/// (this is the `fit curves` column g0_CS).
double g0_CS_corrected(double phi, const ClosureParams& p);
/// Eq. 34 (refitted): (1 - phi/2)/(1 - phi)^3 + alpha1 phi^2/(phi_c - phi)^3 (both sets).
double g0_CSM(double phi, const ClosureParams& p);

// ---- kinetic-theory functions --------------------------------------------------------------
/// Eq. 14 (Gidaspow): f = 1.016 (5 pi/96) (1 + 4/5 (1+e) phi g0)(1 + 8/5 phi g0)/(phi^2 g0)
///                        + 4/5 g0 (1+e).   Domain 0 < phi < phi_c.
double f_gidaspow(double phi, const ClosureParams& p, G0 g0 = g0_MA);
/// Eq. 25: H = phi [1 + 2 (1+e) phi g0] (equation of state P = rho_p H T, Eq. 24).
double H(double phi, const ClosureParams& p, G0 g0 = g0_MA);
/// Collisional-viscosity factor of the active set: phi f (paper) or phi^2 f (literature);
/// eta_2 = rho_p d sqrt(T/pi) * collisional_factor.
double collisional_factor(double phi, const ClosureParams& p, G0 g0 = g0_MA);
/// Eq. 28: J = a H (1 - phi/phi_c)^(-b) + collisional_factor/sqrt(pi);
/// g0_f feeds f, g0_H feeds H.
double J(double phi, const ClosureParams& p, G0 g0_f = g0_MA, G0 g0_H = g0_MA);
/// Eq. 38: K = (12/sqrt(pi)) phi^2 g0 (1 - e^2).
double K(double phi, const ClosureParams& p, G0 g0 = g0_MA);

// ---- viscosity (Pa s) -----------------------------------------------------------------------
/// Eq. 15: eta = a P d/sqrt(T) (1 - phi/phi_c)^(-b) + rho_p d sqrt(T/pi) collisional_factor.
/// T in m2/s2, P in Pa, rho_p in kg/m3, d in m.
double viscosity_eq15(double phi, double T, double P, double rho_p, double d,
                      const ClosureParams& p, G0 g0 = g0_MA);
/// Eq. 27: eta = rho_p d J sqrt(T) (Eq. 15 with P = rho_p H T; g0 for both f and H).
double viscosity_eq27(double phi, double T, double rho_p, double d, const ClosureParams& p,
                      G0 g0 = g0_MA);
/// Dimensionless dense viscosity eta sqrt(T)/(P d) = a (1 - phi/phi_c)^(-b) (Fig. 7).
double scaled_viscosity_dense(double phi, const ClosureParams& p);

// ---- effective friction ----------------------------------------------------------------------
/// Eq. 1 (Jop et al.): mu = mu_s + (mu_g - mu_s)/(I0/I + 1), dmu = mu_g - mu_s. I >= 0.
double mu_I(double I, double mu_s, double dmu, double I0);
/// Eq. 31: mu_KT = a (1 - phi/phi_c)^(-b) (gamma_dot d/sqrt(T))
///                 + collisional_factor/(sqrt(pi) H) I.   g0_f feeds f, g0_H feeds H.
double muKT_eq31(double phi, double gd_over_sqrtT, double I, const ClosureParams& p,
                 G0 g0_f = g0_MA, G0 g0_H = g0_MA);
/// First term of Eq. 33: alpha3 (phi_c - phi)^b2.
double muKT_dense(double phi, const ClosureParams& p);
/// Coefficient of I in Eq. 33: collisional_factor(g0_f)/(sqrt(pi) H(g0_H))
/// (paper set: phi f/(sqrt(pi) H); the `fit curves` column muKT_slope uses g0_f = g0_MA,
/// g0_H = g0_CSM).
double muKT_slope(double phi, const ClosureParams& p, G0 g0_f = g0_MA, G0 g0_H = g0_CSM);
/// Eq. 33: mu_KT = alpha3 (phi_c - phi)^b2 + muKT_slope I.
double muKT_eq33(double phi, double I, const ClosureParams& p, G0 g0_f = g0_MA, G0 g0_H = g0_CSM);

// ---- energy equation ---------------------------------------------------------------------------
/// Eq. 22 (Savage): k/eta = 2 [1 + (pi/4)(G^-2 + 3 G^-1 + 9/4)] / [1 + (pi/8)(G^-2 + 2 G^-1 + 1)],
/// G = phi g0. This is D_T of Eq. 45 (k = D_T eta). Domain 0 < phi < phi_c.
double k_over_eta(double phi, const ClosureParams& p, G0 g0 = g0_MA);
/// Eq. 43: L_DEM/d = ((phi_c - 0.45)/(phi_c - phi))^(1/2).
double correlation_length(double phi, const ClosureParams& p);
/// Chialvo-Sundaresan effective restitution (under Eq. 44): e - (3/2) mu_p exp(-3 mu_p).
double e_eff(const ClosureParams& p);
/// Eq. 44: chi = rho_p/L J (1 - e_eff) T^(3/2), L = d * correlation_length(phi) (W/m3).
double dissipation_eq44(double phi, double T, double rho_p, double d, const ClosureParams& p,
                        G0 g0 = g0_MA);
/// chi/eta of Eq. 44 with Eq. 27 (the sink of Eq. 21 divided by eta, 1/s^2):
/// (1 - e_eff) T/(L d), L = d * L_over_d. Passing L_over_d explicitly lets Eq. 45 use a
/// constant L~ instead of Eq. 43.
double dissipation_over_eta(double T, double d, double L_over_d, const ClosureParams& p);
/// Eq. 37 with Eq. 38: chi = rho_p/d K T^(3/2) (dilute kinetic theory, W/m3).
double dissipation_eq37(double phi, double T, double rho_p, double d, const ClosureParams& p,
                        G0 g0 = g0_MA);

}  // namespace vc::closures
