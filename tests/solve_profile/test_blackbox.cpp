// Black-box runs of bin/solve_profile on synthetic fields files (docs/DESIGN.md §2 layout) and on
// the no-DEM form; bad input must give one clean error line and no output file.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>

#include "h5.hpp"
#include "layout.hpp"
#include "profile_solver.hpp"
#include "provenance.hpp"
#include "scene.hpp"
#include "tests/support/tool_run.hpp"

namespace L = vc::layout;
using namespace vc::profile;

namespace {

using Run = vc::testing::Result;
using vc::testing::exists;
std::string tmp(const std::string& name) { return vc::testing::tmp_path("sp", name); }
Run run(const std::string& args) { return vc::testing::run_tool("solve_profile", args); }
long lines(const std::string& s) { return vc::testing::count_lines(s); }

// The synthetic cell: paper geometry, d = 1 mm, bins 2 d, velocity of Fig. 3's shape.
struct Synthetic {
  double d = 1e-3, Ri = 27.5, Ro = 57.5, H = 38.0, omega = 4.0;
  VelocityCoeffs vel{-0.45, -9.054, -38.6, 0.0};
  double L_true = 0.522, DT = 4.0, T_inner = 0.0, noise = 0.03;
  double profile_zmin = -1, profile_zmax = -1;  // scene analysis.profile_zmin/zmax / d
  std::vector<double> r, z;                     // / d
  ProfileSolution truth;
  Synthetic() {
    vel.vref = omega * Ri * d;
    for (double x = Ri + 1; x < Ro; x += 2) r.push_back(x);
    for (double x = 1; x < H; x += 2) z.push_back(x);
    ProfileProblem p;
    p.vel = vel;
    p.DT = DT;
    p.L = L_true;
    // T_inner: the model's own value at Ri + d, so the DEM layer at Ri + d is consistent
    p.T_inner = 0.0;
    SolverOptions o;
    o.tol = 1e-9;
    ProfileSolution s0 = solve_eq45(p, o);
    T_inner = interpolate(s0, Ri + 1);
    p.T_inner = T_inner;
    truth = solve_eq45(p, o);
    // one fixed point: T(Ri) = T_dem(Ri + d); iterate a few times
    for (int k = 0; k < 20; ++k) {
      p.T_inner = interpolate(truth, Ri + 1);
      truth = solve_eq45(p, o);
    }
    T_inner = p.T_inner;
  }
  // Writes a fields file; skip names a dataset to leave out.
  void write(const std::string& path, const std::string& skip = "", unsigned seed = 7) const {
    auto f = vc::h5::File::create(path);
    vc::Scene sc;
    sc.geometry.Ri = Ri;
    sc.geometry.Ro = Ro;
    sc.geometry.height = H;
    sc.analysis.profile_zmin = profile_zmin;
    sc.analysis.profile_zmax = profile_zmax;
    vc::write_provenance(f, L::fields::schema, "test", vc::to_toml(sc));
    f.set_attr("/", L::samples::attr_d_mean, d);
    f.set_attr("/", L::samples::attr_Ri, Ri * d);
    f.set_attr("/", L::samples::attr_Ro, Ro * d);
    f.set_attr("/", L::samples::attr_omega, omega);
    f.set_attr("/", L::samples::attr_bed_height, H * d);
    f.set_attr("/", L::fields::attr_bin, 2 * d);
    const size_t nr = r.size(), nz = z.size();
    std::vector<double> rm(nr), zm(nz);
    for (size_t i = 0; i < nr; ++i) rm[i] = r[i] * d;
    for (size_t j = 0; j < nz; ++j) zm[j] = z[j] * d;
    f.write(L::fields::grid_r, rm);
    f.write(L::fields::grid_z, zm);
    std::mt19937 rng(seed);
    std::vector<double> v(nr * nz), T(nr * nz), phi(nr * nz, 0.6), vse(nr * nz), Tse(nr * nz);
    std::vector<uint8_t> valid(nr * nz, 1);
    for (size_t i = 0; i < nr; ++i)
      for (size_t j = 0; j < nz; ++j) {
        const size_t k = i * nz + j;
        const double x = (r[i] - Ri) / (Ro - Ri);
        v[k] = vel.vref * std::exp(vel.c0 + vel.c1 * x + vel.c2 * x * x);
        vse[k] = 0.01 * v[k] + 1e-9;
        const double Tt = interpolate(truth, r[i]);
        Tse[k] = noise * Tt + 1e-12;
        std::normal_distribution<double> g(0.0, Tse[k]);
        T[k] = (j == 6 && i > 0) ? Tt + g(rng) : Tt;  // noise on the analysed row only
        if (i == nr - 1 && j == 6) {
          valid[k] = 0;
          T[k] = NAN;
          v[k] = NAN;
        }  // an empty bin
      }
    const vc::h5::Shape sh{nr, nz};
    if (skip != "v_theta") f.write(std::string(L::fields::fields_group) + "v_theta", v, sh);
    if (skip != "T") f.write(std::string(L::fields::fields_group) + "T", T, sh);
    if (skip != "phi") f.write(std::string(L::fields::fields_group) + "phi", phi, sh);
    if (skip != "valid") f.write(L::fields::valid, valid, sh);
    if (skip != "valid")
      for (const char* g : L::fields::group_names)
        f.write(std::string(L::fields::valid_group) + g, valid, sh);
    f.write(std::string(L::fields::stderr_group) + "v_theta", vse, sh);
    f.write(std::string(L::fields::stderr_group) + "T", Tse, sh);
  }
};

const std::string kNoDem =
    "--velocity-coeffs -0.5,-9.054,-38.6 --vref 0.11 --Ri 27.5 --Ro 57.5 --d 1e-3 ";

}  // namespace

TEST_CASE("no-DEM form: profile.h5 and TSV as in docs/DESIGN.md §2", "[blackbox]") {
  const std::string out = tmp("nodem.h5"), tsv = tmp("nodem.tsv");
  Run r = run(kNoDem + "--T-inner 1e-4 --n 400 --out " + out + " --tsv " + tsv);
  INFO(r.err);
  REQUIRE(r.code == 0);
  auto f = vc::h5::File::open(out);
  vc::require_schema(f, L::profile::schema);
  const auto rr = f.read<double>(L::profile::r), T = f.read<double>(L::profile::T);
  REQUIRE(rr.size() == 401);
  CHECK(rr.front() == Approx(27.5e-3));
  CHECK(rr.back() == Approx(57.5e-3));
  CHECK(T.front() == Approx(1e-4));
  CHECK_FALSE(f.exists(L::profile::T_dem));
  CHECK(f.attr_double("/", "DT") == 4.0);
  CHECK(f.attr_double("/", "L_tilde") == 0.522);
  CHECK(f.attr_double("/", "est_error_rel") < 1e-3);
  // The same problem through the library gives the same numbers.
  ProfileProblem p;
  p.vel = {-0.5, -9.054, -38.6, 0.11};
  p.T_inner = 1e-4;
  SolverOptions o;
  o.n = 400;
  ProfileSolution s = solve_eq45(p, o);
  for (size_t i = 0; i < T.size(); i += 50) CHECK(T[i] == Approx(s.T[i]).epsilon(1e-12));
  std::ifstream t(tsv);
  std::string head;
  std::getline(t, head);
  CHECK(head == "r_over_d\tT\tT_dem");
  int rows = 0;
  for (std::string line; std::getline(t, line);) {
    ++rows;
    CHECK(line.back() == '\t');  // T_dem empty
  }
  CHECK(rows == 401);
  std::remove(out.c_str());
  std::remove(tsv.c_str());
}

TEST_CASE("the rows of T(r) default to the scene's analysis.profile_zmin..profile_zmax",
          "[blackbox]") {
  Synthetic syn;
  const std::string in = tmp("fields_rows.h5"), out = tmp("prof_rows.h5");
  auto rows = [&](const std::string& args) {
    Run r = run("--fields " + in + " --out " + out + " " + args);
    INFO(r.err);
    REQUIRE(r.code == 0);
    return vc::h5::File::open(out).attr_doubles("/", "z_rows");
  };
  syn.write(in);  // no scene rows: the row at depth Hm (25 d below a 38 d bed: z = 13 d)
  CHECK(rows("") == std::vector<double>{13.0});
  syn.profile_zmin = 4;
  syn.profile_zmax = 9;
  syn.write(in);
  CHECK(rows("") == std::vector<double>{5.0, 7.0, 9.0});
  CHECK(rows("--depth 25") == std::vector<double>{13.0});  // an explicit choice wins
  CHECK(rows("--zmin 10 --zmax 12") == std::vector<double>{11.0});
  std::remove(in.c_str());
  std::remove(out.c_str());
}

TEST_CASE("fields file: velocity fit, T_inner at Ri + d, --fit-L recovers L~",
          "[blackbox][physics]") {
  Synthetic syn;
  const std::string in = tmp("fields.h5"), out = tmp("prof.h5"), tsv = tmp("prof.tsv");
  syn.write(in);
  // depth 25 d below the free surface of a 38 d bed: the row at z = 13 d (index 6)
  Run r = run("--fields " + in + " --depth 25 --fit-L --out " + out + " --tsv " + tsv);
  INFO(r.err);
  REQUIRE(r.code == 0);
  auto f = vc::h5::File::open(out);
  const auto c = f.attr_doubles("/", "velocity_coeffs");
  CHECK(c[0] == Approx(syn.vel.c0).margin(1e-6));
  CHECK(c[1] == Approx(syn.vel.c1).margin(1e-5));
  CHECK(c[2] == Approx(syn.vel.c2).margin(1e-4));
  CHECK(f.attr_double("/", "vref") == Approx(syn.omega * syn.Ri * syn.d));
  const auto zr = f.attr_doubles("/", "z_rows");
  REQUIRE(zr.size() == 1);
  CHECK(zr[0] == Approx(13.0));
  // T_inner: the DEM bin centred at Ri + d (noise-free first bin)
  CHECK(f.attr_double("/", "T_inner") == Approx(syn.T_inner).epsilon(1e-6));
  const double L = f.attr_double("/", "L_tilde"), se = f.attr_double("/", "L_tilde_stderr");
  INFO("L~ = " << L << " +- " << se);
  CHECK(se > 0);
  CHECK(se < 0.05 * syn.L_true);
  CHECK(std::fabs(L - syn.L_true) < 3 * se);
  const auto Td = f.read<double>(L::profile::T_dem);
  CHECK(Td.size() == syn.r.size() - 1);  // the invalid last bin is dropped
  CHECK(f.read<double>(L::profile::r_dem).size() == Td.size());
  CHECK(f.attr_double("/", "L_fit_chi2_red") < 3.0);
  // TSV has DEM rows with T_dem filled
  std::ifstream t(tsv);
  int dem_rows = 0;
  for (std::string line; std::getline(t, line);)
    if (!line.empty() && line.back() != '\t' && line[0] != 'r') ++dem_rows;
  CHECK(dem_rows == int(Td.size()));
  std::remove(out.c_str());
  std::remove(tsv.c_str());

  // --model full on the same file: converges, T > 0
  r = run("--fields " + in + " --depth 25 --model full --n 300 --out " + out);
  INFO(r.err);
  REQUIRE(r.code == 0);
  auto g = vc::h5::File::open(out);
  const auto T = g.read<double>(L::profile::T);
  for (double x : T) {
    REQUIRE(std::isfinite(x));
    REQUIRE(x > 0);
  }
  CHECK(g.attr_int("/", "newton_iterations") > 0);
  std::remove(out.c_str());
  std::remove(in.c_str());
}

TEST_CASE("bad input: one-line errors, no output", "[blackbox]") {
  const std::string out = tmp("bad.h5");
  auto bad = [&](const std::string& args, const std::string& needle) {
    Run r = run(args + " --out " + out);
    INFO(args << " -> " << r.err);
    CHECK(r.code != 0);
    CHECK(lines(r.err) == 1);
    CHECK(r.err.find("solve_profile: error:") == 0);
    CHECK(r.err.find(needle) != std::string::npos);
    CHECK_FALSE(exists(out));
    CHECK_FALSE(exists(out + ".tmp"));
  };
  bad("--velocity-coeffs -0.5,-9,-38 --vref 0.1 --Ri 57.5 --Ro 27.5 --d 1e-3 --T-inner 0",
      "Ro > Ri");
  bad("--velocity-coeffs -0.5,-9,-38 --vref 0.1 --Ri 27.5 --Ro 27.5 --d 1e-3 --T-inner 0",
      "Ro > Ri");
  bad(kNoDem + "--T-inner 0 --DT -1", "DT");
  bad(kNoDem + "--T-inner 0 --L -0.5", "L");
  bad(kNoDem + "--T-inner -1", "T-inner");
  bad(kNoDem, "T-inner");
  bad(kNoDem + "--T-inner 0 --model full", "--phi");
  bad(kNoDem + "--T-inner 0 --model full --phi 0.7", "phi");  // beyond phi_c: domain error
  bad("--fields /nonexistent/f.h5", "nonexistent");
  Synthetic syn;
  for (const std::string ds : {"T", "v_theta", "valid"}) {
    const std::string in = tmp("fields_no_" + ds + ".h5");
    syn.write(in, ds);
    bad("--fields " + in, ds);
    std::remove(in.c_str());
  }
  {
    const std::string in = tmp("fields_no_phi.h5");
    syn.write(in, "phi");
    bad("--fields " + in + " --model full", "phi");
    std::remove(in.c_str());
  }
  {
    const std::string in = tmp("fields_depth.h5");
    syn.write(in);
    bad("--fields " + in + " --depth 60", "depth");
    // a profile file is not a fields file
    Run ok = run(kNoDem + "--T-inner 0 --n 20 --out " + in + ".p.h5");
    REQUIRE(ok.code == 0);
    bad("--fields " + in + ".p.h5", "schema");
    std::remove((in + ".p.h5").c_str());
    std::remove(in.c_str());
  }
}
