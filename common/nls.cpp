#include "nls.hpp"

#include <gsl/gsl_blas.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_multifit_nlinear.h>
#include <gsl/gsl_vector.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "error.hpp"
#include "format.hpp"

namespace vc {

namespace {

struct GslOff {
  // GSL's default handler aborts the process; we check every status ourselves.
  GslOff() { gsl_set_error_handler_off(); }
};
const GslOff gsl_off;

[[noreturn]] void fail(const std::string& fit, const std::string& why) {
  throw Error(fit + ": " + why);
}

struct Ctx {
  const NlsProblem* prob;
  bool bad = false;
};

int residual_f(const gsl_vector* x, void* data, gsl_vector* f) {
  auto* c = static_cast<Ctx*>(data);
  const NlsProblem& pr = *c->prob;
  for (size_t i = 0; i < pr.y.size(); ++i) {
    double m = pr.model(i, x->data);
    if (!std::isfinite(m)) {
      // Outside the model's domain: a large finite residual steers the trust region back.
      c->bad = true;
      m = pr.y[i] + 1e30 * pr.sigma[i];
    }
    gsl_vector_set(f, i, m - pr.y[i]);
  }
  return GSL_SUCCESS;
}

}  // namespace

void require_points(const std::string& fit, const std::vector<double>& x, size_t n_params,
                    const char* xname) {
  if (x.size() <= n_params)
    fail(fit, "too few points (" + std::to_string(x.size()) + " for " + std::to_string(n_params) +
                  " parameters; need at least " + std::to_string(n_params + 1) + ")");
  double lo = x[0], hi = x[0];
  for (double v : x) {
    if (!std::isfinite(v)) fail(fit, std::string("non-finite ") + xname + " in the data");
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  double scale = std::max({std::fabs(lo), std::fabs(hi), 1e-300});
  if (!(hi - lo > 1e-9 * scale))
    fail(fit, std::string("no spread in ") + xname + " (all points at " + num(lo, 6) + ")");
}

void require_data(const std::string& fit, const std::vector<double>& y,
                  const std::vector<double>& sigma, const char* yname) {
  if (y.size() != sigma.size()) fail(fit, "internal: data and errors differ in size");
  for (size_t i = 0; i < y.size(); ++i) {
    if (!std::isfinite(y[i])) fail(fit, std::string("non-finite ") + yname + " in the data");
    if (!std::isfinite(sigma[i]) || !(sigma[i] > 0.0))
      fail(fit, std::string("standard error of ") + yname + " is " + num(sigma[i], 6) +
                    " at a valid point (must be finite and > 0)");
  }
}

void require_positive(const std::string& fit, const std::vector<double>& v, const char* what) {
  for (double x : v)
    if (!(x > 0.0))
      fail(fit,
           std::string("non-positive value of ") + what + " (" + num(x, 6) + ") under a logarithm");
}

std::vector<double> linear_lsq(const std::vector<double>& X, size_t m, const std::vector<double>& y,
                               const std::vector<double>& sigma) {
  const size_t n = y.size();
  // Normal equations with weights; m <= 3 here, so conditioning is not an issue after
  // centring is done by the caller where it matters.
  std::vector<double> A(m * m, 0.0), rhs(m, 0.0);
  for (size_t i = 0; i < n; ++i) {
    double w = 1.0 / (sigma[i] * sigma[i]);
    for (size_t a = 0; a < m; ++a) {
      rhs[a] += w * X[i * m + a] * y[i];
      for (size_t b = 0; b < m; ++b) A[a * m + b] += w * X[i * m + a] * X[i * m + b];
    }
  }
  gsl_matrix_view Av = gsl_matrix_view_array(A.data(), m, m);
  gsl_vector_view bv = gsl_vector_view_array(rhs.data(), m);
  std::vector<double> beta(m, 0.0);
  gsl_vector_view xv = gsl_vector_view_array(beta.data(), m);
  gsl_vector* tau = gsl_vector_alloc(m);
  int st = gsl_linalg_QR_decomp(&Av.matrix, tau);
  if (st == GSL_SUCCESS) st = gsl_linalg_QR_solve(&Av.matrix, tau, &bv.vector, &xv.vector);
  gsl_vector_free(tau);
  if (st != GSL_SUCCESS) throw Error("linear least squares failed (singular design)");
  return beta;
}

NlsResult solve_nls(const NlsProblem& pr) {
  const size_t n = pr.y.size(), p = pr.p0.size();
  if (p == 0 || pr.names.size() != p) fail(pr.fit, "internal: parameter list mismatch");
  if (n < p || (n == p && !pr.allow_exact))
    fail(pr.fit,
         "too few points (" + std::to_string(n) + " for " + std::to_string(p) + " parameters)");
  require_data(pr.fit, pr.y, pr.sigma, "y");
  for (double v : pr.p0)
    if (!std::isfinite(v)) fail(pr.fit, "non-finite starting value");

  Ctx ctx{&pr};
  gsl_multifit_nlinear_fdf fdf;
  fdf.f = residual_f;
  fdf.df = nullptr;  // finite-difference Jacobian
  fdf.fvv = nullptr;
  fdf.n = n;
  fdf.p = p;
  fdf.params = &ctx;

  gsl_multifit_nlinear_parameters params = gsl_multifit_nlinear_default_parameters();
  params.trs = gsl_multifit_nlinear_trs_lm;
  params.scale = gsl_multifit_nlinear_scale_more;
  params.fdtype = GSL_MULTIFIT_NLINEAR_CTRDIFF;
  std::unique_ptr<gsl_multifit_nlinear_workspace, void (*)(gsl_multifit_nlinear_workspace*)> w(
      gsl_multifit_nlinear_alloc(gsl_multifit_nlinear_trust, &params, n, p),
      gsl_multifit_nlinear_free);
  if (!w) fail(pr.fit, "cannot allocate the GSL workspace");

  std::vector<double> x0 = pr.p0, wts(n);
  for (size_t i = 0; i < n; ++i) wts[i] = 1.0 / (pr.sigma[i] * pr.sigma[i]);
  gsl_vector_view x0v = gsl_vector_view_array(x0.data(), p);
  gsl_vector_view wv = gsl_vector_view_array(wts.data(), n);
  int st = gsl_multifit_nlinear_winit(&x0v.vector, &wv.vector, &fdf, w.get());
  if (st != GSL_SUCCESS) fail(pr.fit, std::string("GSL init failed: ") + gsl_strerror(st));

  int info = 0;
  st = gsl_multifit_nlinear_driver(pr.max_iter, 1e-12, 1e-12, 1e-14, nullptr, nullptr, &info,
                                   w.get());
  NlsResult r;
  r.n = static_cast<int>(n);
  r.dof = static_cast<int>(n - p);
  r.iterations = static_cast<int>(gsl_multifit_nlinear_niter(w.get()));
  if (st != GSL_SUCCESS && r.iterations <= 1) {
    // GSL's driver reports "max iterations" when not a single trial step lowers the cost:
    // that happens when the start already is the minimum (e.g. linear models started at the
    // exact linear solution). Accept it only if the scaled gradient J^T W r vanishes there.
    gsl_matrix* J0 = gsl_multifit_nlinear_jac(w.get());
    gsl_vector* f0 = gsl_multifit_nlinear_residual(w.get());
    double c0 = 0;
    gsl_blas_ddot(f0, f0, &c0);
    // Orthogonality test: the cosine between r and every Jacobian column is ~0.
    bool stationary = true;
    for (size_t k = 0; k < p; ++k) {
      double gk = 0, jk = 0;
      for (size_t i = 0; i < n; ++i) {
        gk += gsl_matrix_get(J0, i, k) * gsl_vector_get(f0, i);
        jk += gsl_matrix_get(J0, i, k) * gsl_matrix_get(J0, i, k);
      }
      if (std::fabs(gk) > 1e-7 * std::sqrt(jk * c0) + 1e-300) stationary = false;
    }
    // Exact data: the weighted residuals are at rounding level, the start is the minimum.
    if (c0 <= 1e-24 * static_cast<double>(n)) stationary = true;
    if (stationary) st = GSL_SUCCESS;
  }
  if (st != GSL_SUCCESS)
    fail(pr.fit, std::string("no convergence after ") + std::to_string(r.iterations) +
                     " iterations (" + gsl_strerror(st) + ")");

  gsl_vector* xb = gsl_multifit_nlinear_position(w.get());
  r.p.assign(xb->data, xb->data + p);
  for (size_t k = 0; k < p; ++k)
    if (!std::isfinite(r.p[k])) fail(pr.fit, "parameter " + pr.names[k] + " is not finite");

  // Residual at the solution, recomputed from the model (not the workspace's penalised f).
  double chi2 = 0.0;
  for (size_t i = 0; i < n; ++i) {
    double m = pr.model(i, r.p.data());
    if (!std::isfinite(m))
      fail(pr.fit, "the model is not finite at the solution (outside its domain)");
    double z = (m - pr.y[i]) / pr.sigma[i];
    chi2 += z * z;
  }
  r.chi2 = chi2;
  r.chi2_red = r.dof > 0 ? chi2 / r.dof : 0.0;

  // Covariance from the weighted Jacobian evaluated afresh at the solution (central
  // differences): the workspace's Jacobian belongs to the last trial step, which for a start
  // that already is the minimum (exact data) may never have been formed.
  gsl_matrix* J = gsl_matrix_alloc(n, p);
  {
    std::vector<double> q = r.p;
    for (size_t k = 0; k < p; ++k) {
      const double h = 1e-6 * std::max(std::fabs(r.p[k]), 1e-6);
      q[k] = r.p[k] + h;
      std::vector<double> up(n);
      for (size_t i = 0; i < n; ++i) up[i] = pr.model(i, q.data());
      q[k] = r.p[k] - h;
      for (size_t i = 0; i < n; ++i)
        gsl_matrix_set(J, i, k, (up[i] - pr.model(i, q.data())) / (2 * h * pr.sigma[i]));
      q[k] = r.p[k];
    }
  }
  gsl_matrix* C = gsl_matrix_alloc(p, p);
  st = gsl_multifit_nlinear_covar(J, 1e-12, C);
  gsl_matrix_free(J);
  r.cov.assign(p * p, 0.0);
  r.se.assign(p, 0.0);
  bool ok = (st == GSL_SUCCESS);
  for (size_t a = 0; a < p && ok; ++a)
    for (size_t b = 0; b < p; ++b) r.cov[a * p + b] = gsl_matrix_get(C, a, b);
  gsl_matrix_free(C);
  for (size_t k = 0; k < p && ok; ++k) {
    double v = r.cov[k * p + k];
    if (!(v > 0.0) || !std::isfinite(v))
      ok = false;
    else
      r.se[k] = std::sqrt(v);
  }
  if (!ok)
    fail(pr.fit, "parameters are not determined by the data (singular Jacobian at the solution)");
  return r;
}

}  // namespace vc
