// The fits of docs/DESIGN.md §7 (paper sections 3-6). Each point-level fit takes plain arrays
// (x, y, standard error) and returns a FitResult; fits_from_fields() selects the points of
// every fit from the fields files of all speeds (valid = 1 only) and runs them.
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "closures.hpp"
#include "fields_input.hpp"

namespace vc::fit {

/// One extra line of the table (derived quantities: slip, model comparison, ...).
struct Row {
  std::string parameter;
  double value = 0.0;
  double stderr_ = 0.0;
  bool has_stderr = true;  // false: the stderr column is left empty
};

struct FitResult {
  std::string fit;           // table name, e.g. "mu_I"
  std::string group;         // HDF5 group, e.g. "/mu_I" or "/velocity/V0.005_depth25"
  std::string suffix;        // appended to parameter names in the table, e.g. "[V=0.005,depth=25]"
  std::string state = "ok";  // ok | failed | pending
  std::string message;       // why failed / pending
  std::vector<std::string> names;
  std::vector<double> value, se, cov;  // cov row-major names.size()^2
  int n_points = 0, dof = 0;
  double chi2 = 0.0, chi2_red = 0.0;
  std::vector<Row> derived;
  std::vector<std::pair<std::string, double>> attrs;  // extra numeric attributes
  std::vector<std::pair<std::string, std::string>> text_attrs;
  std::vector<std::pair<std::string, std::vector<double>>> points;  // datasets of points used
};

// ---- point-level fits (all throw vc::Error "<fit>: why" on failure) -----------------------
/// Fig. 2a / Eq. 10: tau/Pm = A/r^2 with A in units of Ri^2: y = A_over_Ri2 (Ri/r)^2.
FitResult fit_stress(const std::vector<double>& r_over_Ri, const std::vector<double>& y,
                     const std::vector<double>& sigma);
/// Fig. 3: u = v_theta/(Omega Ri) = exp(c0 + c1 x + c2 x^2) ("Gaussian") against
/// exp(c0 + c1 x); slip u(x = 0) = exp(c0); F-test and AIC difference of the two.
FitResult fit_velocity(const std::vector<double>& x, const std::vector<double>& u,
                       const std::vector<double>& sigma);
/// Eq. 1: mu = mu_s + dmu/(I0/I + 1).
FitResult fit_mu_I(const std::vector<double>& I, const std::vector<double>& mu,
                   const std::vector<double>& sigma);
/// Fig. 6: y = T/(gamma_dot d)^2 = c (phi_c - phi)^n.
FitResult fit_T_scaling(const std::vector<double>& phi, const std::vector<double>& y,
                        const std::vector<double>& sigma, double phi_c);
/// Fig. 7: y = eta sqrt(T)/(P d) = a (1 - phi/phi_c)^(-b).
FitResult fit_viscosity(const std::vector<double>& phi, const std::vector<double>& y,
                        const std::vector<double>& sigma, double phi_c);
/// Eq. 33: mu = alpha3 (phi_c - phi)^b2 + phi f(g0_MA)/(sqrt(pi) H(g0_CSM(alpha1))) I;
/// alpha1 fixed at cp.alpha1 unless fit_alpha1.
FitResult fit_muKT(const std::vector<double>& phi, const std::vector<double>& I,
                   const std::vector<double>& mu, const std::vector<double>& sigma,
                   const closures::ClosureParams& cp, bool fit_alpha1,
                   closures::G0 g0_H = closures::g0_CSM);
/// Eqs. 41, 43: L/d = alpha4 (phi_c - phi)^(-m), compared with Eq. 43's
/// alpha4 = (phi_c - 0.45)^(1/2), m = 1/2. The DEM L/d comes from the local energy balance
/// tau gamma_dot = chi of Eq. 44 with Eq. 27: L/d = (1 - e_eff) T/(gamma_dot d)^2.
FitResult fit_correlation_length(const std::vector<double>& phi, const std::vector<double>& L,
                                 const std::vector<double>& sigma,
                                 const closures::ClosureParams& cp);
/// D_T = k/eta of Eq. 22 (Savage, G = phi g0_MA) averaged over the given phi values.
FitResult diffusion_DT(const std::vector<double>& phi, const closures::ClosureParams& cp);

// ---- the whole stage --------------------------------------------------------------------------
struct FitOptions {
  std::vector<double> depths;  // depths below the free surface / d; empty: scene's
  closures::ClosureParams cp;  // closure set and constants
  double DT = 4.0;             // D_T of Eq. 45 for the L~ fit, -
  bool skip_failed = false;    // record a failed fit and go on
  bool fit_alpha1 = false;     // fit alpha1 of Eq. 34 together with alpha3, b2
  // the g0 of H in the I coefficient of Eq. 33: the paper's text says Eq. 34 (g0_CSM); its
  // quoted alpha3, b2 and Fig. 9 follow from g0_MA (docs/dense-regime.md)
  closures::G0 muKT_g0_H = closures::g0_CSM;
  double T_phi_min = 0.59;         // T scaling uses phi > this (paper section 5.1)
  double visc_phi_min_frac = 0.9;  // viscosity uses phi > this * phi_c (dense region, Fig. 7)
  double DT_phi_min = 0.49, DT_phi_max = 0.636;  // dense range of Eq. 22's average (sec. 6.3)
  // mu_KT (Eq. 33) uses phi > this * phi_c: Eq. 33 is Eq. 30 with the viscosity of Eq. 28 and
  // the scaling of Fig. 6, so its domain is theirs (the dense region of Fig. 7)
  double muKT_phi_min_frac = 0.9;
  double zmin = -1.0;  // lowest height / d; < 0: the scene's analysis.zmin
};

/// Runs every fit on the fields of all speeds. A failing fit throws unless skip_failed, in
/// which case its FitResult has state "failed" and the message.
std::vector<FitResult> fits_from_fields(const std::vector<FieldsData>& fields,
                                        const FitOptions& opt);

}  // namespace vc::fit
