// The Eq. 45 solver (common/profile_solver) and bin/solve_profile at the edges (docs/DESIGN.md §8):
// L~ over six decades (1e-3..1e3) times D_T over six decades (1e-2..1e4), grids of 8 to
// 100,000 cells, T_inner = 0 and huge, a velocity profile steep enough to put the whole shear
// into a sliver at the tip, and the automatic refinement at the corners. Always: no NaN,
// T >= 0, and a warning whenever the boundary layer sqrt(D_T L~) is under-resolved.
// (Order of accuracy, Bessel closed form, the 3x3x3 corner grid and fit_L are in
// tests/solve_profile.)
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "error.hpp"
#include "h5.hpp"
#include "helpers.hpp"
#include "profile_solver.hpp"

using namespace vc::profile;

namespace {
bool warned(const ProfileSolution& s, const char* what) {
  for (const auto& w : s.warnings)
    if (w.find(what) != std::string::npos) return true;
  return false;
}
void check_sound(const ProfileSolution& s, double T_inner) {
  REQUIRE(!s.T.empty());
  for (double t : s.T) {
    REQUIRE(std::isfinite(t));
    REQUIRE(t >= 0.0);
  }
  CHECK(s.T[0] == T_inner);
  CHECK(std::isfinite(s.est_error));
  if (!s.boundary_layer_resolved)
    CHECK(warned(s, "boundary layer"));
  else
    CHECK(s.first_cell <= 0.5 * s.bl_thickness * (1 + 1e-12));
}
}  // namespace

TEST_CASE(
    "L~ 1e-3..1e3 x D_T 1e-2..1e4, grids 8 and 1000: finite, T >= 0, unresolved layers warned",
    "[extremes][profile]") {
  int unresolved = 0, total = 0;
  for (int i = -3; i <= 3; ++i)
    for (int j = -2; j <= 4; ++j)
      for (int n : {8, 1000}) {
        ProfileProblem p;
        p.L = std::pow(10.0, i);
        p.DT = std::pow(10.0, j);
        p.T_inner = 1e-5;
        p.vel = {-0.5, -9.054, -38.6, 0.1};
        SolverOptions o;
        o.n = n;
        INFO("L~ " << p.L << " D_T " << p.DT << " n " << n);
        const ProfileSolution s = solve_eq45(p, o);
        check_sound(s, p.T_inner);
        unresolved += !s.boundary_layer_resolved;
        ++total;
        // the two limits of Eq. 45 (maximum principle): T never exceeds
        // max(T_inner, L~ max (gamma_dot d)^2) by more than the discretisation error
        const double smax = shear_source(p, p.Ri);
        const double tmax = *std::max_element(s.T.begin(), s.T.end());
        CHECK(tmax <= std::max(p.T_inner, p.L * smax) * (1 + 1e-9) + s.est_error);
      }
  VERBOSE("L x DT sweep: %d of %d solves with an unresolved boundary layer (warned)\n", unresolved,
          total);
  CHECK(unresolved > 0);
}

TEST_CASE("corners on 100,000 cells and with automatic refinement", "[extremes][profile]") {
  for (double L : {1e-3, 1e3})
    for (double D : {1e-2, 1e4}) {
      ProfileProblem p;
      p.L = L;
      p.DT = D;
      p.T_inner = 0.0;
      p.vel = {-0.5, -9.054, -38.6, 0.1};
      SolverOptions o;
      o.n = 100000;
      INFO("L~ " << L << " D_T " << D);
      const ProfileSolution s = solve_eq45(p, o);
      check_sound(s, 0.0);
      CHECK(s.boundary_layer_resolved);  // 1e5 cells resolve even sqrt(1e-5) = 0.003 d
      // automatic refinement to 1e-6 either reaches it or says it did not
      SolverOptions a;
      a.tol = 1e-6;
      try {
        const ProfileSolution r = solve_eq45(p, a);
        check_sound(r, 0.0);
        CHECK(r.est_error_rel <= 1e-6);
        VERBOSE("auto L=%g DT=%g: n=%d est_rel=%.2g\n", L, D, r.n, r.est_error_rel);
      } catch (const vc::Error& e) {
        VERBOSE("auto L=%g DT=%g: %s\n", L, D, e.what());
        CHECK(std::string(e.what()).find("not reached") != std::string::npos);
      }
    }
}

TEST_CASE("T_inner 0 and huge; a source concentrated at the tip; coarsest grids",
          "[extremes][profile]") {
  for (double T0 : {0.0, 1e-12, 1e3, 1e12}) {
    ProfileProblem p;
    p.T_inner = T0;
    p.vel = {-0.5, -9.054, -38.6, 0.1};
    for (int n : {2, 3, 8, 100}) {
      SolverOptions o;
      o.n = n;
      INFO("T_inner " << T0 << " n " << n);
      const ProfileSolution s = solve_eq45(p, o);
      check_sound(s, T0);
      // a huge T_inner only decays away from the wall: T <= T_inner everywhere
      if (T0 >= 1e3) CHECK(*std::max_element(s.T.begin(), s.T.end()) <= T0 * (1 + 1e-12));
    }
  }
  // Steep profile: v = 0.1 exp(-300 x) m/s puts the shear in the first 1/300 of the gap
  // (0.1 d); with L~ = 1e-3, D_T = 1e-2 the layer is 0.003 d thick.
  for (double c1 : {-30.0, -300.0, -700.0}) {
    ProfileProblem p;
    p.L = 1e-3;
    p.DT = 1e-2;
    p.vel = {0.0, c1, 0.0, 0.1};
    for (int n : {8, 1000, 100000}) {
      SolverOptions o;
      o.n = n;
      INFO("c1 " << c1 << " n " << n);
      const ProfileSolution s = solve_eq45(p, o);
      check_sound(s, 0.0);
      VERBOSE("steep c1=%g n=%d: max T %.3g, est_rel %.2g, resolved %d, warnings %zu\n", c1, n,
              *std::max_element(s.T.begin(), s.T.end()), s.est_error_rel,
              int(s.boundary_layer_resolved), s.warnings.size());
      if (s.est_error_rel > 0.01) CHECK(warned(s, "discretisation error"));
    }
  }
  // n = 1 cell is refused
  ProfileProblem p;
  p.vel = {-0.5, -9.054, -38.6, 0.1};
  SolverOptions o;
  o.n = 1;
  CHECK_THROWS_WITH(solve_eq45(p, o), Catch::Contains("n >= 2"));
}

TEST_CASE("solve_profile (black box) at the corners: a file, no NaN, warnings on stderr",
          "[extremes][profile][blackbox]") {
  using vc::extremes::run_tool;
  const std::string out = vc::extremes::tmp("prof.h5"), tsv = vc::extremes::tmp("prof.tsv");
  // the paper's velocity profile in the paper's cell, T_inner = 0 unless args set it
  auto profile_args = [](const std::string& args) {
    return std::string(
               "--velocity-coeffs=-0.5,-9.054,-38.6 --vref 0.1 --Ri 27.5 --Ro 57.5 --d 1e-3 ") +
           (args.find("T-inner") == std::string::npos ? "--T-inner 0 " : "") + args;
  };
  for (const char* args :
       {"--L 1e-3 --DT 1e-2 --n 8", "--L 1e3 --DT 1e4 --n 8", "--L 1e-3 --DT 1e4",
        "--L 1e3 --DT 1e-2 --n 100000", "--L 0.522 --DT 4 --T-inner 1e6 --n 50"}) {
    auto r = run_tool("solve_profile", profile_args(args) + " --out " + out + " --tsv " + tsv);
    INFO(args << ": " << r.err);
    REQUIRE(r.code == 0);
    auto f = vc::h5::File::open(out);
    const auto T = f.read<double>("/T");
    for (double t : T) {
      CHECK(std::isfinite(t));
      CHECK(t >= 0);
    }
    const std::string text = vc::extremes::slurp(tsv);
    CHECK(text.find("nan") == std::string::npos);
    CHECK(text.find("inf") == std::string::npos);
    if (std::string(args) == "--L 1e-3 --DT 1e-2 --n 8")
      CHECK(r.err.find("boundary layer") != std::string::npos);
    std::remove(out.c_str());
    std::remove(tsv.c_str());
  }
  for (const char* args : {"--L 0 --DT 4", "--L 1 --DT 0", "--L 1 --DT 4 --T-inner -1",
                           "--L 1 --DT 4 --n 1", "--L nan --DT 4"}) {
    auto r = run_tool("solve_profile", profile_args(args) + " --out " + out);
    INFO(args << ": " << r.err);
    CHECK(r.code != 0);
    CHECK(vc::extremes::count_lines(r.err) == 1);
    CHECK_FALSE(vc::extremes::exists(out));
    CHECK_FALSE(vc::extremes::exists(out + ".tmp"));
  }
}
