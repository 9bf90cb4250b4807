// Weighted nonlinear least squares (GSL gsl_multifit_nlinear, Levenberg-Marquardt with a
// finite-difference Jacobian), with the checks every fit of the closures needs: enough
// points, spread in x, finite data, positive standard errors, convergence, finite results.
// Every failure is a vc::Error whose message starts with the fit's name.
#pragma once
#include <functional>
#include <string>
#include <vector>

namespace vc {

struct NlsProblem {
  std::string fit;                 // name used in error messages ("mu_I", ...)
  std::vector<std::string> names;  // parameter names
  std::vector<double> p0;          // initial guess
  std::vector<double> y, sigma;    // data and standard errors (> 0)
  /// Model value at point i for parameters p (p.size() == names.size()).
  std::function<double(size_t i, const double* p)> model;
  int max_iter = 500;
  /// Accept n == p points: the model then interpolates them (dof 0, chi2_red reported as 0).
  /// For a smooth curve through few points (solve_profile's shear source), not for a fit
  /// whose goodness and standard errors are reported.
  bool allow_exact = false;
};

struct NlsResult {
  std::vector<double> p, se;  // best parameters and standard errors sqrt(diag(C))
  std::vector<double> cov;    // covariance (J^T W J)^-1, row-major p x p (absolute: the
                              // weights are the data's own standard errors)
  double chi2 = 0.0;          // sum ((model - y)/sigma)^2
  double chi2_red = 0.0;      // chi2/(n - p); 0 when n == p (allow_exact)
  int n = 0, dof = 0, iterations = 0;
};

NlsResult solve_nls(const NlsProblem& prob);

/// Throws "<fit>: ..." unless x has n > n_params finite values with spread (max - min larger
/// than 1e-9 of their magnitude).
void require_points(const std::string& fit, const std::vector<double>& x, size_t n_params,
                    const char* xname);
/// Throws unless every y is finite and every sigma finite and > 0.
void require_data(const std::string& fit, const std::vector<double>& y,
                  const std::vector<double>& sigma, const char* yname);
/// Throws "<fit>: non-positive value of <what> under a logarithm" unless all v > 0.
void require_positive(const std::string& fit, const std::vector<double>& v, const char* what);

/// Weighted linear least squares y ~ X beta (X row-major n x m), weights 1/sigma^2; used for
/// starting values (log-linear forms). Returns beta.
std::vector<double> linear_lsq(const std::vector<double>& X, size_t m, const std::vector<double>& y,
                               const std::vector<double>& sigma);

}  // namespace vc
