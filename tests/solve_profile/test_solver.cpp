// Numerical tests of the Eq. 45 solver (common/profile_solver): manufactured solution order,
// the constant-source closed form in modified Bessel functions, extremes, the L~ fit.
#include <gsl/gsl_sf_bessel.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "error.hpp"
#include "profile_solver.hpp"

using namespace vc::profile;

namespace {

// Manufactured T(r~) with T'(Ro) = 0: T = T0 + A cos(pi x) + B (x^2 - 2x^3/3), x = (r-Ri)/W.
struct Manufactured {
  double Ri = 27.5, Ro = 57.5, A = -0.3, B = 0.8, T0 = 1.0;
  double W() const { return Ro - Ri; }
  double T(double r) const {
    const double x = (r - Ri) / W();
    return T0 + A + A * (std::cos(M_PI * x) - 1) + B * (x * x - 2 * x * x * x / 3);
  }
  double dT(double r) const {
    const double x = (r - Ri) / W();
    return (-A * M_PI * std::sin(M_PI * x) + B * (2 * x - 2 * x * x)) / W();
  }
  double d2T(double r) const {
    const double x = (r - Ri) / W();
    return (-A * M_PI * M_PI * std::cos(M_PI * x) + B * (2 - 4 * x)) / (W() * W());
  }
  // source S = T/L - D (T'' + T'/r)
  double S(double r, double D, double L) const { return T(r) / L - D * (d2T(r) + dT(r) / r); }
};

double max_err(const ProfileSolution& s, const std::function<double(double)>& exact) {
  double e = 0;
  for (size_t i = 0; i < s.T.size(); ++i) e = std::max(e, std::fabs(s.T[i] - exact(s.r_over_d[i])));
  return e;
}

// Constant source S0: T = L S0 + A I0(r/lam) + B K0(r/lam), lam = sqrt(D L),
// T(Ri) = T0, T'(Ro) = 0. Exponentially scaled Bessel functions avoid overflow.
struct BesselExact {
  double Ri, Ro, D, L, S0, T0, lam, a,
      b;  // T = L S0 + a I0s(r) e^{(r-Ro)/lam} + b K0s(r) e^{-(r-Ri)/lam}
  BesselExact(double Ri_, double Ro_, double D_, double L_, double S0_, double T0_)
      : Ri(Ri_), Ro(Ro_), D(D_), L(L_), S0(S0_), T0(T0_), lam(std::sqrt(D_ * L_)) {
    // I0(r/lam) = I0s(r/lam) e^{r/lam}; write A I0 = a I0s e^{(r-Ro)/lam}, B K0 = b K0s
    // e^{-(r-Ri)/lam}.
    const double xi = Ri / lam, xo = Ro / lam;
    // T'(Ro) = 0: (a/lam) I1s(xo) - (b/lam) K1s(xo) e^{-(Ro-Ri)/lam} = 0
    // T(Ri) = T0: L S0 + a I0s(xi) e^{-(Ro-Ri)/lam} + b K0s(xi) = T0
    const double E = std::exp(-(Ro - Ri) / lam);
    const double i1o = gsl_sf_bessel_I1_scaled(xo), k1o = gsl_sf_bessel_K1_scaled(xo);
    const double i0i = gsl_sf_bessel_I0_scaled(xi), k0i = gsl_sf_bessel_K0_scaled(xi);
    // a = b k1o E / i1o
    b = (T0 - L * S0) / (k1o * E / i1o * i0i * E + k0i);
    a = b * k1o * E / i1o;
  }
  double operator()(double r) const {
    const double x = r / lam;
    return L * S0 + a * gsl_sf_bessel_I0_scaled(x) * std::exp((r - Ro) / lam) +
           b * gsl_sf_bessel_K0_scaled(x) * std::exp(-(r - Ri) / lam);
  }
};

}  // namespace

TEST_CASE("manufactured solution: observed order >= 2", "[unit][physics]") {
  Manufactured m;
  // Uniform, the automatic map of D_T = 4, L~ = 0.522 (a = ln(30/(4*1.445)) = 1.65) and a
  // strongly stretched one (outer cells 400x the inner ones).
  for (double a : {0.0, 1.65, 6.0}) {
    ProfileProblem p;
    p.Ri = m.Ri;
    p.Ro = m.Ro;
    p.DT = 4.0;
    p.L = 0.522;
    p.T_inner = m.T(m.Ri);
    p.source = [&](double r) { return m.S(r, p.DT, p.L); };
    std::vector<double> errs;
    for (int n : {40, 80, 160, 320, 640, 1280}) {
      SolverOptions o;
      o.n = n;
      o.stretch = a;
      ProfileSolution s = solve_eq45(p, o);
      errs.push_back(max_err(s, [&](double r) { return m.T(r); }));
      // The Richardson estimate is a faithful (within a factor 2) estimate of the true error.
      if (n >= 80) {
        CHECK(s.est_error > 0.5 * errs.back());
        CHECK(s.est_error < 2.0 * errs.back());
      }
    }
    // Errors fall monotonically; the observed order approaches 2 from below (pre-asymptotic
    // on the coarsest stretched grids) and is in [1.9, 2.1] over the last three refinements.
    for (size_t k = 1; k < errs.size(); ++k) {
      const double order = std::log2(errs[k - 1] / errs[k]);
      INFO("stretch " << a << " n " << (40 << k) << " error " << errs[k] << " order " << order);
      CHECK(order >= 1.2);
      CHECK(order <= 2.1);
      if (k + 3 >= errs.size()) CHECK(order >= 1.9);
    }
  }
}

TEST_CASE("constant source vs the modified-Bessel closed form to 1e-8", "[unit][physics]") {
  struct Case {
    double D, L, T0;
  };
  for (Case c : {Case{4.0, 0.522, 3e-5}, Case{1.0, 5.0, 0.0}, Case{0.1, 0.05, 1e-4}}) {
    const double S0 = 2e-5;  // m^2/s^2
    ProfileProblem p;
    p.DT = c.D;
    p.L = c.L;
    p.T_inner = c.T0;
    p.source = [&](double) { return S0; };
    BesselExact ex(p.Ri, p.Ro, c.D, c.L, S0, c.T0);
    double Tm = 0;
    for (int i = 0; i <= 100; ++i) Tm = std::max(Tm, std::fabs(ex(p.Ri + 0.3 * i)));
    // (a) plain second-order scheme on a fine grid
    SolverOptions o;
    o.n = 100000;
    ProfileSolution s = solve_eq45(p, o);
    const double e1 = max_err(s, ex) / Tm;
    // (b) Richardson-extrapolated on a modest grid
    SolverOptions oe;
    oe.n = 4000;
    oe.extrapolate = true;
    ProfileSolution se = solve_eq45(p, oe);
    const double e2 = max_err(se, ex) / Tm;
    // (c) automatic refinement to tol 1e-9
    SolverOptions ot;
    ot.tol = 1e-9;
    ProfileSolution st = solve_eq45(p, ot);
    const double e3 = max_err(st, ex) / Tm;
    INFO("D " << c.D << " L " << c.L << " rel errors n=1e5 " << e1 << " extrapolated " << e2
              << " tol " << e3 << " (n " << st.n << ", estimate " << st.est_error_rel << ")");
    CHECK(e1 < 1e-8);
    CHECK(e2 < 1e-8);
    CHECK(e3 < 1e-8);
    CHECK(st.est_error_rel <= 1e-9);
  }
}

TEST_CASE("extremes: no NaN, T >= 0, boundary layer resolved or warned", "[unit][physics]") {
  for (double L : {1e-3, 0.522, 1e3})
    for (double D : {1e-2, 4.0, 1e2})
      for (int n : {8, 100, 100000}) {
        ProfileProblem p;
        p.DT = D;
        p.L = L;
        p.T_inner = 0.0;
        p.vel = {-0.5, -9.054, -38.6, 0.1};  // paper Fig. 3 shape, tip speed 0.1 m/s
        SolverOptions o;
        o.n = n;
        ProfileSolution s = solve_eq45(p, o);
        INFO("L " << L << " D " << D << " n " << n);
        REQUIRE(s.T.size() == size_t(n + 1));
        for (double t : s.T) {
          REQUIRE(std::isfinite(t));
          REQUIRE(t >= 0.0);
        }
        REQUIRE(s.T[0] == 0.0);
        const double delta = std::sqrt(D * L);
        CHECK(s.bl_thickness == Approx(delta));
        if (s.first_cell > 0.5 * delta) {
          CHECK_FALSE(s.boundary_layer_resolved);
          bool warned = false;
          for (auto& w : s.warnings)
            warned = warned || w.find("boundary layer") != std::string::npos;
          CHECK(warned);
        } else {
          CHECK(s.boundary_layer_resolved);
        }
        // Physics: far from the walls and for a thin layer, T -> L~ (gamma_dot d)^2 (local
        // balance of production and dissipation), here at mid-gap.
        if (delta < 0.05 && n == 100000) {
          const double rm = 0.5 * (p.Ri + p.Ro);
          CHECK(interpolate(s, rm) == Approx(L * shear_source(p, rm)).epsilon(1e-2));
        }
      }
}

TEST_CASE("thin layer: resolved with enough cells, error estimate shrinks", "[unit]") {
  ProfileProblem p;
  p.DT = 1e-2;
  p.L = 1e-3;
  p.T_inner = 0.0;
  p.vel = {-0.5, -9.054, -38.6, 0.1};
  SolverOptions o;
  o.tol = 1e-6;
  ProfileSolution s = solve_eq45(p, o);
  CHECK(s.boundary_layer_resolved);
  CHECK(s.est_error_rel <= 1e-6);
  // the layer: T rises from 0 to about L~ S over a few delta
  const double delta = std::sqrt(p.DT * p.L);
  const double target = p.L * shear_source(p, p.Ri);
  CHECK(interpolate(s, p.Ri + 10 * delta) == Approx(target).epsilon(0.02));
  CHECK(interpolate(s, p.Ri + 0.1 * delta) < 0.2 * target);
}

TEST_CASE("velocity source: analytic shear of v = V exp(c0 + c1 x + c2 x^2)", "[unit]") {
  ProfileProblem p;
  p.vel = {0.1, -3.0, -2.0, 0.2};
  const double W = p.Ro - p.Ri;
  auto v = [&](double r) {
    const double x = (r - p.Ri) / W;
    return p.vel.vref * std::exp(p.vel.c0 + p.vel.c1 * x + p.vel.c2 * x * x);
  };
  for (double r : {27.5, 33.0, 45.0, 57.5}) {
    const double h = 1e-4;
    const double g = r * ((v(r + h) / (r + h) - v(r - h) / (r - h)) / (2 * h));  // r d(v/r)/dr
    CHECK(shear_source(p, r) == Approx(g * g).epsilon(1e-7));
  }
}

TEST_CASE("fit_L recovers a known L~ within its standard error", "[unit][physics]") {
  ProfileProblem p;
  p.DT = 4.0;
  p.vel = {-0.4, -9.054, -38.6, 0.2};
  p.T_inner = 2e-5;
  const double L_true = 0.522;
  ProfileProblem q = p;
  q.L = L_true;
  SolverOptions o;
  o.tol = 1e-8;
  const ProfileSolution truth = solve_eq45(q, o);
  std::mt19937 rng(12345);
  int within1 = 0, within2 = 0;
  const int trials = 12;
  double pull2 = 0;
  for (int t = 0; t < trials; ++t) {
    ProfileProblem d = p;
    for (double r = p.Ri + 1; r <= p.Ri + 20; r += 1.0) {
      const double T = interpolate(truth, r);
      const double err = 0.05 * T + 1e-7;
      std::normal_distribution<double> g(0.0, err);
      d.r_dem.push_back(r);
      d.T_dem.push_back(T + g(rng));
      d.T_dem_err.push_back(err);
    }
    LFit f = fit_L(d, SolverOptions{});
    INFO("trial " << t << " L " << f.L << " +- " << f.L_stderr << " chi2_red " << f.chi2_red);
    REQUIRE(f.L_stderr > 0);
    CHECK(f.L_stderr < 0.1 * L_true);
    CHECK(std::fabs(f.L - L_true) < 3 * f.L_stderr);
    const double pull = (f.L - L_true) / f.L_stderr;
    pull2 += pull * pull;
    within1 += std::fabs(pull) <= 1;
    within2 += std::fabs(pull) <= 2;
  }
  // Standard error calibrated: about 68% within 1 sigma, rms pull about 1.
  INFO("within 1 sigma " << within1 << "/" << trials << ", rms pull " << std::sqrt(pull2 / trials));
  CHECK(within1 >= trials / 3);
  CHECK(within2 >= trials * 3 / 4);
  CHECK(std::sqrt(pull2 / trials) < 1.6);
  CHECK(std::sqrt(pull2 / trials) > 0.5);
  // Noise-free data: exact recovery.
  ProfileProblem d = p;
  for (double r = p.Ri + 1; r <= p.Ri + 20; r += 1.0) {
    d.r_dem.push_back(r);
    d.T_dem.push_back(interpolate(truth, r));
  }
  LFit f = fit_L(d, o);
  CHECK(f.L == Approx(L_true).epsilon(1e-4));
}

TEST_CASE("invalid problems are clean errors", "[unit]") {
  ProfileProblem p;
  p.vel = {0, -5, 0, 0.1};
  auto bad = [&](ProfileProblem q) { CHECK_THROWS_AS(solve_eq45(q, SolverOptions{}), vc::Error); };
  ProfileProblem q = p;
  q.Ro = q.Ri;
  bad(q);
  q = p;
  q.DT = -1;
  bad(q);
  q = p;
  q.L = 0;
  bad(q);
  q = p;
  q.T_inner = -1;
  bad(q);
  q = p;
  q.L = NAN;
  bad(q);
  SolverOptions o;
  o.n = 1;
  CHECK_THROWS_AS(solve_eq45(p, o), vc::Error);
  o.n = 0;
  o.tol = 1e-10;
  o.n_max = 64;
  CHECK_THROWS_AS(solve_eq45(p, o), vc::Error);
}

TEST_CASE("full model: Newton converges, manufactured solution of order 2", "[unit][physics]") {
  // Variable coefficients J(r), K_T(r), sink(r); manufactured T(r) > 0 with T'(Ro) = 0; the
  // source S follows from J sqrt(T) S + (1/r)(r J K sqrt(T) T')' - J sink T^1.5 = 0.
  Manufactured m;
  auto J = [](double r) { return 1.0 + 0.01 * (r - 27.5); };
  auto dJ = [](double) { return 0.01; };
  auto K = [](double r) { return 3.0 + 0.02 * (r - 27.5); };
  auto dK = [](double) { return 0.02; };
  auto sink = [](double r) { return 0.5 + 0.001 * r; };
  ProfileProblem p;
  p.model = Model::full;
  p.full = {J, K, sink};
  p.T_inner = m.T(m.Ri);
  p.source = [&](double r) {
    const double T = m.T(r), dT = m.dT(r), d2T = m.d2T(r), st = std::sqrt(T);
    const double kap = J(r) * K(r) * st;
    const double dkap = (dJ(r) * K(r) + J(r) * dK(r)) * st + J(r) * K(r) * 0.5 / st * dT;
    const double div = kap * (d2T + dT / r) + dkap * dT;
    return (J(r) * sink(r) * T * st - div) / (J(r) * st);
  };
  std::vector<double> errs;
  for (int n : {40, 80, 160, 320, 640}) {
    SolverOptions o;
    o.n = n;
    ProfileSolution s = solve_eq45(p, o);
    CHECK(s.newton_iterations > 0);
    CHECK(s.newton_iterations < 30);
    errs.push_back(max_err(s, [&](double r) { return m.T(r); }));
  }
  for (size_t k = 1; k < errs.size(); ++k) {
    const double order = std::log2(errs[k - 1] / errs[k]);
    INFO("full model n " << (40 << k) << " error " << errs[k] << " order " << order);
    CHECK(order >= 1.8);
    CHECK(order <= 2.2);
  }
  // Newton that is not allowed to converge says so.
  SolverOptions o;
  o.n = 100;
  o.newton_max_iter = 1;
  CHECK_THROWS_WITH(solve_eq45(p, o), Catch::Contains("did not converge"));
  // constant coefficients: with the velocity source, the full model is positive at the
  // extremes of the layer thickness too, and T_inner = 0 works
  for (double snk : {1e-3, 1e3}) {
    ProfileProblem q;
    q.model = Model::full;
    q.full = {[](double) { return 2.0; }, [](double) { return 4.0; },
              [snk](double) { return snk; }};
    q.vel = {-0.5, -9.054, -38.6, 0.1};
    q.T_inner = 0.0;
    SolverOptions oq;
    oq.n = 2000;
    ProfileSolution s = solve_eq45(q, oq);
    for (double t : s.T) REQUIRE((std::isfinite(t) && t >= 0));
    const double rm = 0.5 * (q.Ri + q.Ro);
    INFO("sink " << snk << " T(mid) " << interpolate(s, 42.5) << " S/sink "
                 << shear_source(q, 42.5) / snk);
    // thin layer (delta = sqrt(K/sink) = 0.063 d): local balance S = sink T, up to the
    // diffusive correction delta^2 S''/S ~ 0.004 * 10 (S falls by e^-3.2 per d at mid-gap)
    if (snk == 1e3) CHECK(interpolate(s, rm) == Approx(shear_source(q, rm) / snk).epsilon(0.1));
  }
}
