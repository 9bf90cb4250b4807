// Eq. 45 (and the full phi-dependent model) by vertex-centred finite volumes; see the header
// for the equation, its nondimensionalisation and the scheme.
#include "profile_solver.hpp"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_min.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "error.hpp"
#include "format.hpp"
#include "velocity_profile.hpp"

namespace vc::profile {

namespace {

bool finite(double v) { return std::isfinite(v); }

/// Node positions r~_i, i = 0..N, of the exponential map with parameter a (a = 0: uniform).
std::vector<double> stretched_nodes(double Ri, double Ro, double a, int N) {
  std::vector<double> r(N + 1);
  const double W = Ro - Ri;
  for (int i = 0; i <= N; ++i) {
    const double xi = double(i) / N;
    r[i] = (a < 1e-12) ? Ri + W * xi : Ri + W * std::expm1(a * xi) / std::expm1(a);
  }
  r[0] = Ri;
  r[N] = Ro;
  return r;
}

/// First cell of the map for N cells.
double first_cell(double W, double a, int N) {
  return a < 1e-12 ? W / N : W * std::expm1(a / N) / std::expm1(a);
}

/// Thickness sqrt(diffusivity / sink) of the layer next to the inner wall, / d.
double layer_thickness(const ProfileProblem& p) {
  if (p.model == Model::full) return std::sqrt(p.full.K_T(p.Ri) / p.full.sink(p.Ri));
  return std::sqrt(p.DT * p.L);
}

double auto_stretch(double W, double delta) {
  // Outer cells are at most W/(4 delta) times the inner ones; capped so that neighbouring
  // cells of the coarsest grids stay within a factor e^(12/8) ~ 4.5.
  return std::min(12.0, std::log(std::max(1.0, W / (4.0 * delta))));
}

/// Control-volume geometry of the grid: faces, face spacings, volumes (per radian, / d^2).
struct CV {
  std::vector<double> rf;   // rf[i] = face between node i and i+1 (i = 0..N-1)
  std::vector<double> hf;   // r_{i+1} - r_i
  std::vector<double> vol;  // volume of node i's CV: int r dr (node 0 unused)
};

CV make_cv(const std::vector<double>& r) {
  const int N = int(r.size()) - 1;
  CV c;
  c.rf.resize(N);
  c.hf.resize(N);
  for (int i = 0; i < N; ++i) {
    c.rf[i] = 0.5 * (r[i] + r[i + 1]);
    c.hf[i] = r[i + 1] - r[i];
  }
  c.vol.assign(N + 1, 0.0);
  for (int i = 1; i <= N; ++i) {
    const double lo = c.rf[i - 1];
    const double hi = (i < N) ? c.rf[i] : r[N];  // half cell at Ro: zero flux through r_N
    c.vol[i] = 0.5 * (hi * hi - lo * lo);
  }
  return c;
}

/// General tridiagonal solve (Newton's Jacobian): lo_i x_{i-1} + di_i x_i + up_i x_{i+1} = f_i.
std::vector<double> thomas(const std::vector<double>& lo, const std::vector<double>& di,
                           const std::vector<double>& up, std::vector<double> f) {
  const size_t n = di.size();
  std::vector<double> c(n), x(n);
  double den = di[0];
  if (!(std::fabs(den) > 0)) throw Error("profile solver: singular Newton Jacobian");
  c[0] = up[0] / den;
  f[0] /= den;
  for (size_t i = 1; i < n; ++i) {
    den = di[i] - lo[i] * c[i - 1];
    if (!(std::fabs(den) > 0) || !finite(den))
      throw Error("profile solver: singular Newton Jacobian");
    c[i] = up[i] / den;
    f[i] = (f[i] - lo[i] * f[i - 1]) / den;
  }
  x[n - 1] = f[n - 1];
  for (size_t i = n - 1; i-- > 0;) x[i] = f[i] - c[i] * x[i + 1];
  return x;
}

/// Tridiagonal M-matrix system for the unknowns i = 1..N:
///   -w_i T_{i-1} + b_i T_i - e_i T_{i+1} = f_i, with w, e >= 0, b > w + e, f >= 0.
/// thomas() with the off-diagonals -w and -e: the negations are exact, so every quantity of
/// the elimination is the non-negative one of the M-matrix form and T >= 0 exactly in
/// floating point.
std::vector<double> thomas_m(const std::vector<double>& w, const std::vector<double>& b,
                             const std::vector<double>& e, std::vector<double> f) {
  std::vector<double> lo(w), up(e);
  for (double& v : lo) v = -v;
  for (double& v : up) v = -v;
  return thomas(lo, b, up, std::move(f));
}

/// The linear problem  (1/r) d/dr (r D dT/dr) + S - c T = 0  with nodal D, S, c (D > 0,
/// c > 0, S >= 0), T(Ri) = T0, dT/dr(Ro) = 0. Simple model: D = D_T, c = 1/L~. Full model:
/// Newton's starting guess. Face diffusivity: mean of the nodes.
std::vector<double> solve_linear(const std::vector<double>& r, const CV& cv,
                                 const std::vector<double>& D, const std::vector<double>& S,
                                 const std::vector<double>& c, double T0) {
  const int N = int(r.size()) - 1;
  std::vector<double> w(N), b(N), e(N), f(N);
  for (int i = 1; i <= N; ++i) {
    const int k = i - 1;
    const double gl = 0.5 * (D[i - 1] + D[i]) * cv.rf[i - 1] / cv.hf[i - 1];
    const double gr = (i < N) ? 0.5 * (D[i] + D[i + 1]) * cv.rf[i] / cv.hf[i] : 0.0;
    w[k] = gl;
    e[k] = gr;
    b[k] = gl + gr + c[i] * cv.vol[i];
    f[k] = std::max(0.0, S[i]) * cv.vol[i];
  }
  f[0] += w[0] * T0;
  w[0] = 0.0;
  std::vector<double> x = thomas_m(w, b, e, f);
  std::vector<double> T(N + 1);
  T[0] = T0;
  for (int i = 1; i <= N; ++i) T[i] = x[i - 1];
  return T;
}

struct GridResult {
  std::vector<double> r, T;
  int newton_iterations = 0;
};

/// Full model on one grid: residual
///   F_i = sum over faces of kappa_f r_f (T_nb - T_i)/h_f + vol_i J_i (sqrt(T_i) S_i - sink_i
///   T_i^1.5)
/// with kappa = J K_T sqrt(T) and kappa_f the mean of the two nodes; damped Newton.
GridResult solve_full_grid(const ProfileProblem& p, const SolverOptions& o,
                           const std::vector<double>& r, const CV& cv,
                           const std::vector<double>& S) {
  const int N = int(r.size()) - 1;
  std::vector<double> J(N + 1), K(N + 1), sk(N + 1);
  for (int i = 0; i <= N; ++i) {
    J[i] = p.full.J(r[i]);
    K[i] = p.full.K_T(r[i]);
    sk[i] = p.full.sink(r[i]);
    if (!(finite(J[i]) && J[i] > 0 && finite(K[i]) && K[i] > 0 && finite(sk[i]) && sk[i] > 0))
      throw Error(
          "profile solver (full model): non-positive or non-finite closure at r/d = " + num(r[i]) +
          " (J = " + num(J[i]) + ", k/eta = " + num(K[i]) + ", (1-e_eff)/L = " + num(sk[i]) + ")");
  }
  GridResult g;
  g.r = r;
  // Start: divide the equation by J sqrt(T) and drop the gradient of J sqrt(T): a linear
  // M-matrix problem with positive solution.
  g.T = solve_linear(r, cv, K, S, sk, p.T_inner);
  double Tmax = *std::max_element(g.T.begin(), g.T.end());
  if (!(Tmax > 0)) {
    // No shear and T_inner = 0: T = 0 is the solution.
    return g;
  }
  const double Tfloor = 1e-300;
  auto residual = [&](const std::vector<double>& T, std::vector<double>& F,
                      std::vector<double>* scale) {
    std::vector<double> kap(N + 1);
    for (int i = 0; i <= N; ++i) kap[i] = J[i] * K[i] * std::sqrt(std::max(T[i], 0.0));
    for (int i = 1; i <= N; ++i) {
      const double gl = 0.5 * (kap[i - 1] + kap[i]) * cv.rf[i - 1] / cv.hf[i - 1];
      const double gr = (i < N) ? 0.5 * (kap[i] + kap[i + 1]) * cv.rf[i] / cv.hf[i] : 0.0;
      const double st = std::sqrt(std::max(T[i], 0.0));
      const double src = cv.vol[i] * J[i] * st * S[i];
      const double snk = cv.vol[i] * J[i] * sk[i] * st * T[i];
      double fl = gl * (T[i - 1] - T[i]);
      double fr = (i < N) ? gr * (T[i + 1] - T[i]) : 0.0;
      F[i] = fl + fr + src - snk;
      if (scale) (*scale)[i] = std::fabs(fl) + std::fabs(fr) + src + snk;
    }
  };
  std::vector<double> F(N + 1, 0.0), Fs(N + 1, 0.0), scale(N + 1, 0.0);
  auto norm_scaled = [&](const std::vector<double>& Fv, const std::vector<double>& sc) {
    double m = 0, smax = 0;
    for (int i = 1; i <= N; ++i) smax = std::max(smax, sc[i]);
    for (int i = 1; i <= N; ++i) m = std::max(m, std::fabs(Fv[i]));
    return smax > 0 ? m / smax : m;
  };
  residual(g.T, F, &scale);
  double res = norm_scaled(F, scale);
  std::vector<double> lo(N), di(N), up(N), rhs(N);
  for (int it = 1; it <= o.newton_max_iter; ++it) {
    // Jacobian of F (tridiagonal), d kappa/dT = J K/(2 sqrt T).
    for (int i = 1; i <= N; ++i) {
      const int k = i - 1;
      const double Ti = std::max(g.T[i], Tfloor), st = std::sqrt(Ti);
      const double kap_i = J[i] * K[i] * st, dkap_i = 0.5 * J[i] * K[i] / st;
      const double kap_l = J[i - 1] * K[i - 1] * std::sqrt(std::max(g.T[i - 1], 0.0));
      const double dkap_l =
          (i - 1 == 0) ? 0.0 : 0.5 * J[i - 1] * K[i - 1] / std::sqrt(std::max(g.T[i - 1], Tfloor));
      const double al = cv.rf[i - 1] / cv.hf[i - 1];
      double dii = 0, dlo = 0, dup = 0;
      // left face: 0.5 (kap_l + kap_i) al (T_l - T_i)
      dii += 0.5 * dkap_i * al * (g.T[i - 1] - g.T[i]) - 0.5 * (kap_l + kap_i) * al;
      dlo += 0.5 * dkap_l * al * (g.T[i - 1] - g.T[i]) + 0.5 * (kap_l + kap_i) * al;
      if (i < N) {
        const double kap_r = J[i + 1] * K[i + 1] * std::sqrt(std::max(g.T[i + 1], 0.0));
        const double dkap_r = 0.5 * J[i + 1] * K[i + 1] / std::sqrt(std::max(g.T[i + 1], Tfloor));
        const double ar = cv.rf[i] / cv.hf[i];
        dii += 0.5 * dkap_i * ar * (g.T[i + 1] - g.T[i]) - 0.5 * (kap_i + kap_r) * ar;
        dup += 0.5 * dkap_r * ar * (g.T[i + 1] - g.T[i]) + 0.5 * (kap_i + kap_r) * ar;
      }
      // sources: vol J (S sqrt T - sink T^1.5)
      dii += cv.vol[i] * J[i] * (0.5 * S[i] / st - 1.5 * sk[i] * st);
      lo[k] = (i - 1 == 0) ? 0.0 : dlo;
      di[k] = dii;
      up[k] = dup;
      rhs[k] = -F[i];
    }
    std::vector<double> dx = thomas(lo, di, up, rhs);
    // Damping: keep T > 0 (at most a 90% decrease of any node), then backtrack on the
    // scaled residual.
    double lam = 1.0;
    for (int i = 1; i <= N; ++i)
      if (dx[i - 1] < 0) lam = std::min(lam, 0.9 * g.T[i] / -dx[i - 1]);
    std::vector<double> Tn(N + 1);
    double res_new = 0;
    for (int ls = 0; ls < 40; ++ls) {
      Tn[0] = g.T[0];
      for (int i = 1; i <= N; ++i) Tn[i] = g.T[i] + lam * dx[i - 1];
      residual(Tn, Fs, &scale);
      res_new = norm_scaled(Fs, scale);
      if (finite(res_new) && (res_new < res || res_new < 1e-14)) break;
      lam *= 0.5;
    }
    double step = 0;
    Tmax = 0;
    for (int i = 1; i <= N; ++i) {
      step = std::max(step, std::fabs(Tn[i] - g.T[i]));
      Tmax = std::max(Tmax, Tn[i]);
    }
    g.T = Tn;
    F.swap(Fs);
    res = res_new;
    g.newton_iterations = it;
    if (!finite(res)) break;
    if (step <= o.newton_tol * Tmax && res <= 1e-8) return g;
  }
  throw Error("profile solver (full model): Newton did not converge in " +
              std::to_string(o.newton_max_iter) + " iterations on " + std::to_string(N) +
              " cells (scaled residual " + num(res) + ")");
}

GridResult solve_grid(const ProfileProblem& p, const SolverOptions& o, double a, int N) {
  GridResult g;
  g.r = stretched_nodes(p.Ri, p.Ro, a, N);
  const CV cv = make_cv(g.r);
  std::vector<double> S(N + 1);
  for (int i = 0; i <= N; ++i) {
    S[i] = shear_source(p, g.r[i]);
    if (!finite(S[i]) || S[i] < 0)
      throw Error("profile solver: the shear source (gamma_dot d)^2 is " + num(S[i]) +
                  " at r/d = " + num(g.r[i]));
  }
  if (p.model == Model::full) return solve_full_grid(p, o, g.r, cv, S);
  std::vector<double> D(N + 1, p.DT), c(N + 1, 1.0 / p.L);
  g.T = solve_linear(g.r, cv, D, S, c, p.T_inner);
  return g;
}

double max_abs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::fabs(x));
  return m;
}

}  // namespace

void validate(const ProfileProblem& p) {
  auto bad = [](const std::string& m) { throw Error("Eq. 45: " + m); };
  if (!finite(p.Ri) || !finite(p.Ro) || !(p.Ri > 0)) bad("Ri must be a positive number (in d)");
  if (!(p.Ro > p.Ri)) bad("need Ro > Ri (got Ri = " + num(p.Ri) + ", Ro = " + num(p.Ro) + ")");
  if (!(finite(p.d) && p.d > 0)) bad("the particle diameter d must be positive");
  if (p.model == Model::simple) {
    if (!(finite(p.DT) && p.DT > 0)) bad("D_T must be positive (got " + num(p.DT) + ")");
    if (!(finite(p.L) && p.L > 0)) bad("L~ must be positive (got " + num(p.L) + ")");
  } else if (!p.full.J || !p.full.K_T || !p.full.sink) {
    bad("the full model needs its closure coefficients (J, k/eta, sink)");
  }
  if (!(finite(p.T_inner) && p.T_inner >= 0))
    bad("T_inner must be >= 0 m^2/s^2 (got " + num(p.T_inner) + ")");
  if (!p.source) {
    const auto& v = p.vel;
    if (!(finite(v.c0) && finite(v.c1) && finite(v.c2) && finite(v.vref)))
      bad("velocity coefficients must be finite numbers");
    if (v.vref < 0) bad("vref must be >= 0 m/s");
  }
  if (p.r_dem.size() != p.T_dem.size()) bad("r_dem and T_dem differ in length");
  if (!p.T_dem_err.empty() && p.T_dem_err.size() != p.T_dem.size())
    bad("T_dem_err and T_dem differ in length");
}

double shear_source(const ProfileProblem& p, double r) {
  if (p.source) return p.source(r);
  // v = vref exp(c0 + c1 x + c2 x^2); r~ d/dr~ (v/r~) = dv/dr~ - v/r~
  //   = v [ (c1 + 2 c2 x)/(Ro - Ri) - 1/r~ ].
  const double W = p.Ro - p.Ri, x = (r - p.Ri) / W;
  const double v = p.vel.vref * std::exp(p.vel.c0 + p.vel.c1 * x + p.vel.c2 * x * x);
  const double g = v * ((p.vel.c1 + 2.0 * p.vel.c2 * x) / W - 1.0 / r);
  return g * g;
}

ProfileSolution solve_eq45(const ProfileProblem& p, const SolverOptions& o) {
  validate(p);
  if (o.n < 0 || (o.n > 0 && o.n < 2))
    throw Error("Eq. 45: the grid needs n >= 2 cells (got " + std::to_string(o.n) + ")");
  if (o.n == 0 && !(o.tol >= 1e-13 && o.tol < 1))
    throw Error("Eq. 45: --tol must be in [1e-13, 1) (got " + num(o.tol) + ")");
  const double W = p.Ro - p.Ri;
  const double delta = layer_thickness(p);
  if (!(finite(delta) && delta > 0))
    throw Error("Eq. 45: non-finite boundary-layer thickness (check D_T, L~ or the closures)");
  const double a = o.stretch >= 0 ? o.stretch : auto_stretch(W, delta);

  ProfileSolution s;
  GridResult fine;
  double diff = 0;
  if (o.n > 0) {
    GridResult coarse = solve_grid(p, o, a, o.n);
    fine = solve_grid(p, o, a, 2 * o.n);
    for (int i = 0; i <= o.n; ++i) diff = std::max(diff, std::fabs(fine.T[2 * i] - coarse.T[i]));
    s.n = o.n;
    s.r_over_d = coarse.r;
    if (o.extrapolate) {
      std::vector<double> ex(o.n + 1);
      bool neg = false;
      for (int i = 0; i <= o.n; ++i) {
        ex[i] = (4.0 * fine.T[2 * i] - coarse.T[i]) / 3.0;
        neg = neg || ex[i] < 0;
      }
      if (neg) {
        s.T = coarse.T;
        s.est_error = 4.0 / 3.0 * diff;
        s.warnings.push_back(
            "Richardson extrapolation gave T < 0 (grid too coarse); "
            "returning the unextrapolated solution");
      } else {
        s.T = ex;
        s.est_error = diff / 3.0;  // bound: the error of the 2N solution
      }
    } else {
      s.T = coarse.T;
      s.est_error = 4.0 / 3.0 * diff;
    }
    s.newton_iterations = coarse.newton_iterations;
  } else {
    int N = std::max(2, o.n_start);
    GridResult coarse = solve_grid(p, o, a, N);
    for (;;) {
      if (2 * N > o.n_max)
        throw Error("Eq. 45: --tol " + num(o.tol) + " not reached with " + std::to_string(N) +
                    " cells (estimated relative error " +
                    num(4.0 / 3.0 * diff / std::max(max_abs(coarse.T), 1e-300)) + ")");
      fine = solve_grid(p, o, a, 2 * N);
      diff = 0;
      for (int i = 0; i <= N; ++i) diff = std::max(diff, std::fabs(fine.T[2 * i] - coarse.T[i]));
      const double Tm = max_abs(fine.T);
      // The 2N solution's error is about diff/3 (order 2).
      if (diff / 3.0 <= o.tol * Tm || Tm == 0) break;
      coarse = std::move(fine);
      N *= 2;
    }
    s.n = 2 * N;
    s.r_over_d = fine.r;
    s.T = fine.T;
    s.est_error = diff / 3.0;
    s.newton_iterations = fine.newton_iterations;
  }
  for (double t : s.T)
    if (!finite(t) || t < 0)
      throw Error("Eq. 45: the solver produced T = " + num(t) +
                  " (non-finite or negative); this is a bug, please report the parameters");
  const double Tm = max_abs(s.T);
  s.est_error_rel = Tm > 0 ? s.est_error / Tm : 0.0;
  s.stretch = a;
  s.bl_thickness = delta;
  s.first_cell = s.r_over_d[1] - s.r_over_d[0];
  s.boundary_layer_resolved = s.first_cell <= 0.5 * delta;
  if (!s.boundary_layer_resolved) {
    const double need = 2.0 * first_cell(W, a, 1) / delta;  // h0(N) = h0(1)/N approximately
    s.warnings.push_back("the boundary layer at Ri (thickness sqrt(D_T L~) = " + num(delta) +
                         " d) is not resolved: first cell " + num(s.first_cell) +
                         " d > half of it; use --n >= " + std::to_string(long(std::ceil(need))));
  }
  if (p.model == Model::full && p.T_inner == 0)
    s.warnings.push_back(
        "full model with T_inner = 0: the conductivity J (k/eta) sqrt(T) "
        "vanishes at Ri (degenerate diffusion), the grid convergence there is "
        "below second order");
  if (s.est_error_rel > 1e-2)
    s.warnings.push_back("estimated discretisation error is " + num(100 * s.est_error_rel) +
                         "% of max T; refine the grid (--n or --tol)");
  return s;
}

double interpolate(const ProfileSolution& s, double r) {
  const auto& x = s.r_over_d;
  if (x.empty()) throw Error("profile: empty solution");
  if (r <= x.front()) return s.T.front();
  if (r >= x.back()) return s.T.back();
  const size_t k = size_t(std::upper_bound(x.begin(), x.end(), r) - x.begin());
  const double t = (r - x[k - 1]) / (x[k] - x[k - 1]);
  return (1 - t) * s.T[k - 1] + t * s.T[k];
}

namespace {

struct FitCtx {
  const ProfileProblem* p;
  SolverOptions o;
  std::vector<double> w;  // weights 1/err
};

double chi2_at(const FitCtx& c, double L, ProfileSolution* out = nullptr) {
  ProfileProblem q = *c.p;
  q.L = L;
  ProfileSolution s = solve_eq45(q, c.o);
  double chi2 = 0;
  for (size_t k = 0; k < q.r_dem.size(); ++k) {
    const double res = (interpolate(s, q.r_dem[k]) - q.T_dem[k]) * c.w[k];
    chi2 += res * res;
  }
  if (out) *out = std::move(s);
  return chi2;
}

double gsl_chi2(double u, void* ctx) { return chi2_at(*static_cast<FitCtx*>(ctx), std::exp(u)); }

}  // namespace

LFit fit_L(const ProfileProblem& p, const SolverOptions& o, double L_min, double L_max) {
  if (p.model != Model::simple) throw Error("L~ fit: only the simple model (Eq. 45) has an L~");
  if (!(L_min > 0 && L_max > L_min)) throw Error("L~ fit: need 0 < L_min < L_max");
  ProfileProblem q = p;
  q.L = std::sqrt(L_min * L_max);
  validate(q);
  const size_t n = p.r_dem.size();
  if (n < 2)
    throw Error("L~ fit: need at least 2 DEM temperature points (got " + std::to_string(n) + ")");
  FitCtx c{&p, o, std::vector<double>(n, 1.0)};
  const bool weighted = !p.T_dem_err.empty();
  for (size_t k = 0; k < n; ++k) {
    if (!finite(p.r_dem[k]) || !finite(p.T_dem[k]) || p.r_dem[k] < p.Ri || p.r_dem[k] > p.Ro)
      throw Error("L~ fit: DEM point " + std::to_string(k) + " (r/d = " + num(p.r_dem[k]) +
                  ") is not finite or outside [Ri, Ro]");
    if (weighted) {
      if (!(finite(p.T_dem_err[k]) && p.T_dem_err[k] > 0))
        throw Error("L~ fit: DEM standard error " + std::to_string(k) + " is not positive");
      c.w[k] = 1.0 / p.T_dem_err[k];
    }
  }
  // One grid for the whole fit, so chi2(L~) is smooth: the stretch and cell count are fixed
  // from a --tol solve at the scan's best L~.
  auto scan = [&](double lo, double hi, int m, double& best_u) {
    double best = INFINITY;
    for (int j = 0; j <= m; ++j) {
      const double u = std::log(lo) + (std::log(hi) - std::log(lo)) * j / m;
      const double v = chi2_at(c, std::exp(u));
      if (v < best) {
        best = v;
        best_u = u;
      }
    }
  };
  double u0 = std::log(q.L);
  {
    FitCtx c0 = c;
    c0.o.n = o.n > 0 ? o.n : 400;
    std::swap(c, c0);
    scan(L_min, L_max, 32, u0);
    std::swap(c, c0);
  }
  {
    ProfileProblem q0 = p;
    q0.L = std::exp(u0);
    const ProfileSolution s0 = solve_eq45(q0, o);
    c.o.n = s0.n;
    c.o.stretch = s0.stretch;
  }
  const double du = (std::log(L_max) - std::log(L_min)) / 32;
  double a = std::max(std::log(L_min), u0 - du), b = std::min(std::log(L_max), u0 + du);
  double fa = gsl_chi2(a, &c), fb = gsl_chi2(b, &c), fm = gsl_chi2(u0, &c);
  if (!(fm < fa && fm < fb)) {
    if (fa <= fm && a <= std::log(L_min) + 1e-12)
      throw Error("L~ fit: the best L~ is at the lower end of the search range (" + num(L_min) +
                  ")");
    if (fb <= fm && b >= std::log(L_max) - 1e-12)
      throw Error("L~ fit: the best L~ is at the upper end of the search range (" + num(L_max) +
                  ")");
    // flat neighbourhood: nudge the guess to the better interior point
    u0 = fa < fb ? 0.5 * (a + u0) : 0.5 * (u0 + b);
    fm = gsl_chi2(u0, &c);
    if (!(fm < fa && fm < fb)) throw Error("L~ fit: chi2(L~) has no interior minimum");
  }
  gsl_function F{&gsl_chi2, &c};
  gsl_set_error_handler_off();
  gsl_min_fminimizer* mz = gsl_min_fminimizer_alloc(gsl_min_fminimizer_brent);
  gsl_min_fminimizer_set_with_values(mz, &F, u0, fm, a, fa, b, fb);
  int status = GSL_CONTINUE;
  // ln L~ to 1e-7 (far below any standard error); chi2 is smooth on the fixed grid.
  for (int it = 0; it < 200 && status == GSL_CONTINUE; ++it) {
    const int st = gsl_min_fminimizer_iterate(mz);
    if (st != GSL_SUCCESS) {
      status = st;
      break;
    }
    status = gsl_min_test_interval(gsl_min_fminimizer_x_lower(mz), gsl_min_fminimizer_x_upper(mz),
                                   1e-7, 0.0);
  }
  const double ubest = gsl_min_fminimizer_x_minimum(mz);
  gsl_min_fminimizer_free(mz);
  if (status != GSL_SUCCESS)
    throw Error(std::string("L~ fit: the Brent minimiser did not converge (") +
                gsl_strerror(status) + ")");

  LFit r;
  r.L = std::exp(ubest);
  r.n_points = int(n);
  r.chi2 = chi2_at(c, r.L, &r.solution);
  r.chi2_red = n > 1 ? r.chi2 / double(n - 1) : 0.0;
  // Standard error: Gauss-Newton, var(L) = 1 / sum (w dT_k/dL)^2, dT/dL by central differences.
  const double eps = 1e-4;
  ProfileProblem qp = p, qm = p;
  qp.L = r.L * (1 + eps);
  qm.L = r.L * (1 - eps);
  const ProfileSolution sp = solve_eq45(qp, c.o), sm = solve_eq45(qm, c.o);
  double info = 0;
  for (size_t k = 0; k < n; ++k) {
    const double g =
        (interpolate(sp, p.r_dem[k]) - interpolate(sm, p.r_dem[k])) / (2 * eps * r.L) * c.w[k];
    info += g * g;
  }
  if (!(info > 0)) throw Error("L~ fit: the DEM points do not constrain L~ (zero sensitivity)");
  double var = 1.0 / info;
  if (!weighted) var *= r.chi2_red;
  r.L_stderr = std::sqrt(var);
  // Report the solution with the user's accuracy setting (automatic grid unless --n).
  ProfileProblem qb = p;
  qb.L = r.L;
  r.solution = solve_eq45(qb, o);
  return r;
}

VelocityCoeffs velocity_coeffs_from_dem(const std::vector<double>& r, const std::vector<double>& v,
                                        const std::vector<double>& err, double Ri, double Ro,
                                        double vref) {
  if (r.size() != v.size() || (!err.empty() && err.size() != v.size()))
    throw Error("velocity fit: inconsistent input lengths");
  if (!(Ro > Ri) || !(vref > 0)) throw Error("velocity fit: need Ro > Ri and vref > 0");
  const double W = Ro - Ri;
  // A bin whose mean v_theta is not positive lies beyond the shear band, where the noise is
  // larger than the flow: the model is positive everywhere and cannot use it.
  std::vector<double> x, u, s;
  for (size_t k = 0; k < r.size(); ++k) {
    if (!(v[k] > 0) || !finite(v[k])) continue;
    x.push_back((r[k] - Ri) / W);
    u.push_back(v[k] / vref);
    s.push_back(err.empty() ? 1.0 : err[k] / vref);  // no errors: equal weights in v
  }
  // A smooth shear source through as few as 3 bins (the small cell's band) is still usable.
  const NlsResult f = fit_velocity_profile(x, u, s, true, "velocity fit");
  return VelocityCoeffs{f.p[0], f.p[1], f.p[2], vref};
}

}  // namespace vc::profile
