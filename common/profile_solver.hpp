// The granular-temperature equation of the paper's section 6.3 (Eq. 45) and its "full"
// phi-dependent extension (Eqs. 21-23, 27, 42-44): solver and L~ fit. It lives in common/ so
// that `fit` (the L~ fit, docs/DESIGN.md §7) and `solve_profile` (§8) share one implementation.
//
// Eq. 45, reconstructed from the paper's text (r~ = r/d_p, L~ = L_DEM/d_p):
//
//     ( r~ d/dr~ (v_theta / r~) )^2  +  (D_T / r~) d/dr~ ( r~ dT/dr~ )  -  T / L~  =  0
//     T(Ri) = T_inner,   dT/dr~ (Ro) = 0.
//
// Derivation and units. Eq. 21 is tau gamma_dot + k lap T - chi = 0 with tau = eta gamma_dot
// (Eq. 13), k = D_T eta (section 6.3) and chi = D beta^2/(A d^2) eta T = eta T/(L d)
// (Eqs. 23, 41). Dividing by eta: gamma_dot^2 + D_T lap T - T/(L d) = 0 (every term 1/s^2).
// With r = d r~, gamma_dot = -r d(v/r)/dr = -(1/d) r~ d/dr~ (v/r~) and
// lap T = (1/d^2)(1/r~) d/dr~ (r~ dT/dr~); multiplying by d^2 gives Eq. 45 exactly, every term
// in m^2/s^2: the first term is (gamma_dot d)^2 with v_theta in m/s, T is in m^2/s^2, D_T and
// L~ are pure numbers. The particle diameter drops out once radii are in units of d: d is
// needed only to report r in metres.
//
// Discretisation (both models): vertex-centred finite volumes on the cylindrical operator,
// node r_0 = Ri ... r_N = Ro from a smooth exponential map of a uniform xi in [0, 1] clustered
// at the inner wall, where the boundary layer of thickness delta = sqrt(D_T L~) sits:
//     r(xi) = Ri + (Ro - Ri) (exp(a xi) - 1)/(exp(a) - 1),  a = ln max(1, (Ro - Ri)/(4 delta)).
// Fluxes r_{i+1/2} (T_{i+1} - T_i)/(r_{i+1} - r_i) on faces midway between nodes, a half control
// volume with zero flux at Ro (Neumann), T_0 = T_inner (Dirichlet). Second order in h (the map
// is smooth, so the scheme is supraconvergent on the stretched grid). The linear matrix is a
// strictly diagonally dominant M-matrix (negative off-diagonals, the T/L~ term on the
// diagonal), so with a non-negative source and T_inner >= 0 the discrete T is >= 0 (discrete
// maximum principle); the Thomas algorithm for it only adds and divides non-negative numbers.
// The discretisation error is estimated by Richardson: the problem is solved again on the
// nested grid of 2N cells (same map) and est_error = (4/3) max |T_2N - T_N| (order 2).
#pragma once
#include <functional>
#include <string>
#include <vector>

namespace vc::profile {

/// Velocity as docs/DESIGN.md §4 defines it: v_theta = vref exp(c0 + c1 x + c2 x^2) m/s,
/// x = (r - Ri)/(Ro - Ri). (fit uses vref = Omega Ri, the tip speed.)
struct VelocityCoeffs {
  double c0 = 0.0, c1 = 0.0, c2 = 0.0;  // -
  double vref = 0.0;                    // m/s
};

enum class Model { simple, full };

/// Coefficients of the full model as functions of r~ (built from DEM phi(r) and the closures
/// of common/closures.hpp by make_full_coefficients, or given directly in tests).
/// Dimensionless form (rho_p and d drop out, see profile_solver.cpp):
///   J sqrt(T) S + (1/r~) d/dr~ ( r~ J K_T sqrt(T) dT/dr~ ) - J sink T^{3/2} = 0,
/// J = Eq. 28, K_T = k/eta of Eq. 22, sink = (1 - e_eff)/L~_DEM(phi) (Eqs. 43, 44).
struct FullCoefficients {
  std::function<double(double)> J;     // -
  std::function<double(double)> K_T;   // -
  std::function<double(double)> sink;  // -
};

struct ProfileProblem {
  double Ri = 27.5;      // inner (vane tip) radius / d
  double Ro = 57.5;      // outer wall radius / d
  double d = 1.0e-3;     // particle diameter, m (only to report r in m)
  double DT = 4.0;       // D_T of Eq. 45, -
  double L = 0.522;      // L~ of Eq. 45, -
  double T_inner = 0.0;  // T(Ri), m^2/s^2
  VelocityCoeffs vel;    // the shear source (gamma_dot d)^2 is computed analytically from it
  /// Optional: the source (gamma_dot d)^2 in m^2/s^2 as a function of r~; replaces vel when set
  /// (manufactured solutions, tabulated velocities).
  std::function<double(double)> source;
  Model model = Model::simple;
  FullCoefficients full;  // used when model == full
  // DEM temperature for fit_L and the output (r~, m^2/s^2); T_dem_err optional (empty: equal
  // weights).
  std::vector<double> r_dem, T_dem, T_dem_err;
};

struct SolverOptions {
  int n = 0;          // cells; 0: refine from n_start until est_error <= tol max|T|
  double tol = 1e-6;  // relative tolerance of the automatic refinement
  int n_start = 32;
  int n_max = 1 << 21;
  bool extrapolate = false;  // return the Richardson-extrapolated (4 T_2N - T_N)/3 on N nodes
  double stretch = -1.0;     // grid map parameter a; < 0: automatic (see above)
  // Newton (full model)
  int newton_max_iter = 100;
  double newton_tol = 1e-10;  // on the scaled residual and the relative step
};

struct ProfileSolution {
  std::vector<double> r_over_d;         // nodes, r / d
  std::vector<double> T;                // m^2/s^2
  double est_error = 0.0;               // Richardson estimate of max |T - T_exact|, m^2/s^2
  double est_error_rel = 0.0;           // est_error / max |T|
  int n = 0;                            // cells
  double stretch = 0.0;                 // grid map parameter a
  double bl_thickness = 0.0;            // sqrt(D_T L~) / d (simple) or its minimum along r (full)
  double first_cell = 0.0;              // r_1 - r_0, / d
  bool boundary_layer_resolved = true;  // first_cell <= bl_thickness / 2
  int newton_iterations = 0;            // full model: iterations of the finest solve
  std::vector<std::string> warnings;    // human-readable, one line each
};

/// Checks a problem (Ro > Ri > 0, DT > 0, L > 0, T_inner >= 0, finite numbers); vc::Error.
void validate(const ProfileProblem& p);

/// The shear source (gamma_dot d)^2 = (r~ d/dr~(v/r~))^2 at r~, m^2/s^2.
double shear_source(const ProfileProblem& p, double r_over_d);

/// Solves Eq. 45 (or the full model) with the discretisation error estimate. Throws vc::Error
/// on invalid input, on Newton non-convergence, or when --tol is not reached by n_max.
ProfileSolution solve_eq45(const ProfileProblem& p, const SolverOptions& o = {});

/// Linear interpolation of a solution at r~ (inside [Ri, Ro]).
double interpolate(const ProfileSolution& s, double r_over_d);

struct LFit {
  double L = 0.0;         // best L~
  double L_stderr = 0.0;  // standard error (Gauss-Newton curvature of chi2; scaled by
                          // chi2_red when no T_dem_err were given)
  double chi2 = 0.0;      // sum of weighted squared residuals at the best L~
  double chi2_red = 0.0;  // chi2 / (n_points - 1)
  int n_points = 0;
  ProfileSolution solution;  // at the best L~
};

/// Finds L~ minimising sum ((T(r_k; L~) - T_dem_k)/err_k)^2 over p.r_dem (simple model), by a
/// GSL Brent minimiser on ln L~ in [L_min, L_max]. vc::Error on too few points or a minimum on
/// the bracket's edge.
LFit fit_L(const ProfileProblem& p, const SolverOptions& o = {}, double L_min = 1e-4,
           double L_max = 1e4);

/// The velocity profile of DEM bins (r~, v_theta m/s [, err m/s]) as Eq. 45's shear source:
/// the one fit of common/velocity_profile on x = (r~ - Ri)/(Ro - Ri), u = v_theta/vref
/// (weights 1/err^2 when given, equal otherwise). Bins with v_theta <= 0 are left out; needs
/// >= 3 bins with v_theta > 0. Returns coefficients with the given vref.
VelocityCoeffs velocity_coeffs_from_dem(const std::vector<double>& r_over_d,
                                        const std::vector<double>& v,
                                        const std::vector<double>& err, double Ri, double Ro,
                                        double vref);

}  // namespace vc::profile
