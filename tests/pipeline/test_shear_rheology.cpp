// The shear box through simulate and average (docs/shear.md): the planar fields of a sheared
// box (layers across the gradient and the whole box), and the inertial (Bagnold) scaling of
// its stresses between two shear rates at one solid fraction.
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <string>

#include "h5.hpp"
#include "tests/support/tool_run.hpp"

namespace {
using vc::testing::run_tool;
std::string tmp(const std::string& name) { return vc::testing::tmp_path("shear_rheology", name); }

// A 9 x 9 x 9 d box of the paper's material at solid fraction phi (~640 particles at 0.55),
// its scene and its pack written once per phi.
std::string scene_at(double phi) {
  const std::string sc = tmp("box" + std::to_string(phi) + ".toml");
  if (!std::ifstream(sc).good())
    std::ofstream(sc) << "[geometry]\nkind = \"shear\"\nbox = [9.0, 9.0, 9.0]\n"
                         "[run]\ngravity = 0.0\nthreads = 2\n[shear]\nphi = "
                      << phi << "\n";
  return sc;
}
std::string packed_box(double phi = 0.55) {
  const std::string p = tmp("pack" + std::to_string(phi) + ".h5");
  if (!std::ifstream(p).good()) {
    const auto r =
        run_tool("simulate", "pack --scene " + scene_at(phi) + " --out " + p + " --quiet");
    REQUIRE(r.code == 0);
  }
  return p;
}

// Sheared at gamma_dot over a strain of 16 with 400 snapshots (a collisional flow's contact
// stress is impulsive: with tens of snapshots its mean scattered by ~10 %, more than its
// block error said), averaged from a strain of 4 on; `bin` in d.
std::string sheared_fields(double gamma_dot, double bin, double phi = 0.55) {
  const long steps = std::lround(340000 * 10 / gamma_dot);
  const std::string at = std::to_string(int(gamma_dot)) + "_" + std::to_string(phi);
  const std::string tag = at + "_" + std::to_string(int(bin));
  const std::string run = tmp("run" + at + ".h5");
  if (!std::ifstream(run).good()) {
    const auto r =
        run_tool("simulate", "run --scene " + scene_at(phi) + " --shear.gamma_dot " +
                                 std::to_string(gamma_dot) + " --init " + packed_box(phi) +
                                 " --steps " + std::to_string(steps) + " --sample-every " +
                                 std::to_string(steps / 400) + " --out " + run + " --quiet");
    REQUIRE(r.code == 0);
  }
  const std::string f = tmp("fields" + tag + ".h5");
  const auto a = run_tool("average", "--in " + run + " --first 100 --bin " + std::to_string(bin) +
                                         " --strain-min 0 --out " + f + " --quiet");
  INFO(a.err);
  REQUIRE(a.code == 0);
  return f;
}

double field(const std::string& f, const std::string& name, size_t b = 0) {
  return vc::h5::File::open(f).read<double>("/fields/" + name).at(b);
}
double error(const std::string& f, const std::string& name, size_t b = 0) {
  return vc::h5::File::open(f).read<double>("/stderr/" + name).at(b);
}
}  // namespace

TEST_CASE("the shear box's planar fields: the whole box and its layers", "[pipeline][shear]") {
  const std::string whole = sheared_fields(10, 100), layers = sheared_fields(10, 3);
  auto w = vc::h5::File::open(whole), l = vc::h5::File::open(layers);
  // a bin larger than the box is the whole box; 3 d gives three layers across the gradient
  CHECK(w.read<double>("/grid/r_edges").size() == 2);
  REQUIRE(l.read<double>("/grid/r_edges").size() == 4);
  CHECK(l.read<double>("/grid/r_edges").back() == Approx(9e-3).epsilon(1e-12));
  // the sphere volume is split exactly between layers (periodic: a sphere across y = 0
  // counts in both layers at the boundary), so the whole box's phi is the pack's
  double vol = 0;
  for (double r : vc::h5::File::open(packed_box()).read<double>("/particles/radius"))
    vol += 4.0 / 3.0 * M_PI * r * r * r;
  CHECK(field(whole, "phi") == Approx(vol / (9e-3 * 9e-3 * 9e-3)).epsilon(1e-9));
  double mean_phi = 0;
  for (size_t b = 0; b < 3; ++b) mean_phi += field(layers, "phi", b) / 3;
  CHECK(mean_phi == Approx(field(whole, "phi")).epsilon(1e-9));
  // the strain rate of Eq. 8 and of the mean profile is the imposed one (the pair estimator
  // within 3 of its errors, at least 1 %)
  for (const char* g : {"gamma_dot", "gamma_dot_v"}) {
    INFO(g << " = " << field(whole, g) << " +- " << error(whole, g));
    CHECK(std::fabs(field(whole, g) - 10.0) < std::max(3 * error(whole, g), 0.1));
  }
  // homogeneous: every layer's P and tau within 3 combined errors of the whole box's, its phi
  // within 1 % (a layer of 3 d holds ~210 spheres: 1 % is two of them; a layer's density
  // relaxes over strains longer than the blocks, so their error understates its scatter)
  for (size_t b = 0; b < 3; ++b) {
    for (const char* q : {"P", "tau"}) {
      const double se = std::hypot(error(layers, q, b), error(whole, q));
      INFO(q << " in layer " << b << ": " << field(layers, q, b) << " against " << field(whole, q)
             << " +- " << se);
      CHECK(std::fabs(field(layers, q, b) - field(whole, q)) < 3 * se);
    }
    CHECK(field(layers, "phi", b) == Approx(field(whole, "phi")).epsilon(0.01));
  }
  CHECK(vc::h5::File::open(whole).read<uint8_t>("/fields/valid").at(0) == 1);
}

TEST_CASE("the shear box's stresses scale as gamma_dot squared at phi 0.55 (Bagnold)",
          "[pipeline][physics][shear]") {
  // Well below jamming the flow is collisional: every stress is an impulse m gamma_dot d per
  // collision times a rate ~ gamma_dot, so P and tau go as gamma_dot^2 and mu, which the
  // inertial number fixes, stays (the particles' stiffness enters as gamma_dot t_c ~ 1e-3)
  const std::string a = sheared_fields(10, 100), b = sheared_fields(20, 100);
  for (const char* q : {"P", "tau"}) {
    const double ratio = field(b, q) / field(a, q);
    INFO(q << ": " << field(a, q) << " +- " << error(a, q) << " Pa at 10 s-1, " << field(b, q)
           << " +- " << error(b, q) << " Pa at 20 s-1, ratio " << ratio);
    CHECK(std::fabs(ratio / 4 - 1) < 0.05);
  }
  const double se = std::hypot(error(a, "mu"), error(b, "mu"));
  CHECK(std::fabs(field(a, "mu") - field(b, "mu")) < 3 * se);
  CHECK(field(a, "I") == Approx(field(b, "I")).epsilon(0.05));
}

TEST_CASE("fit takes the shear box's bins as points of the local rheology", "[pipeline][shear]") {
  // Five solid fractions at 10 s-1, one whole-box point each: I from ~0.7 down to ~0.007, the
  // dense end near jamming (at phi 0.62 P is ~5 kPa, mu near its plateau)
  const double phis[5] = {0.50, 0.55, 0.58, 0.60, 0.62};
  std::string f[5], list;
  for (int k = 0; k < 5; ++k) list += " " + (f[k] = sheared_fields(10, 100, phis[k]));
  const std::string out = tmp("closures.h5");
  const auto r = run_tool("fit", "--fields" + list + " --out " + out + " --skip-failed");
  INFO(r.err);
  REQUIRE(r.code == 0);
  auto c = vc::h5::File::open(out);
  // mu(I) of every bin of every file (no tip layer, no depth): five points; Eq. 1 through
  // each within 5 % (chi2 is no measure here: the whole-box errors are 0.2-2 %, and Eq. 1 is
  // a three-parameter law), mu_s below every point and mu falling with I
  REQUIRE(c.attr_string("/mu_I", "state") == "ok");
  CHECK(c.attr_double("/mu_I", "n_points") == 5);
  const auto v = c.attr_doubles("/mu_I", "values");  // mu_s, dmu, I0
  for (int k = 0; k < 5; ++k) {
    const double I = field(f[k], "I"), mu = field(f[k], "mu");
    INFO("phi " << phis[k] << ": I = " << I << ", mu = " << mu);
    CHECK(v.at(0) + v.at(1) / (1 + v.at(2) / I) == Approx(mu).epsilon(0.05));
    CHECK(v.at(0) < mu);
    if (k > 0) CHECK(mu < field(f[k - 1], "mu"));
  }
  // the vane's depth-row fits do not apply: no stress, velocity or L~ groups
  CHECK(!c.exists("/stress"));
  CHECK(!c.exists("/temperature"));
  // fitted apart from a vane cell's fields, in one line naming both
  const std::string vane = std::string(VANECELL_ROOT) + "/data/results/paper-wedge/V0.04/fields.h5";
  const auto m = run_tool("fit", "--fields " + f[0] + " " + vane + " --out " + tmp("mixed.h5"));
  CHECK(m.code != 0);
  CHECK(vc::testing::count_lines(m.err) == 1);
  CHECK(m.err.find("fitted apart") != std::string::npos);
  CHECK(!std::ifstream(tmp("mixed.h5")).good());
}

TEST_CASE("the committed local rheology is what fit gives today, and draws without simulation",
          "[results][shear]") {
  const std::string dir = std::string(VANECELL_ROOT) + "/data/results/local";
  std::string list;
  for (const char* c : {"phi0.50_g10", "phi0.54_g10", "phi0.55_g10", "phi0.55_g20", "phi0.57_g10",
                        "phi0.59_g10", "phi0.60_g10", "phi0.61_g10", "phi0.61_g2.5", "phi0.62_g10",
                        "phi0.62_g2.5", "phi0.625_g10"}) {
    const std::string f = dir + "/" + c + "/whole.h5";
    REQUIRE(std::ifstream(f).good());
    // written by clean builds (a writer's version without "-dirty")
    CHECK(vc::h5::File::open(f).attr_string("/", "writer").find("dirty") == std::string::npos);
    list += " " + f;
  }
  const std::string out = tmp("local_closures.h5");
  const auto r = run_tool("fit", "--fields" + list + " --out " + out + " --skip-failed");
  REQUIRE(r.code == 0);
  auto now = vc::h5::File::open(out), kept = vc::h5::File::open(dir + "/closures.h5");
  for (const char* g : {"/mu_I", "/T_scaling", "/viscosity", "/mu_KT", "/diffusion"}) {
    INFO(g);
    const auto a = now.attr_doubles(g, "values"), b = kept.attr_doubles(g, "values");
    REQUIRE(a.size() == b.size());
    for (size_t k = 0; k < a.size(); ++k) CHECK(a[k] == Approx(b[k]).epsilon(1e-9));
  }
  // the chutes' bulk layers likewise, written by clean builds, fitted together
  std::string chutes;
  for (const char* a : {"20", "22", "24", "26"}) {
    const std::string f = dir + "/chute_a" + a + "/layers.h5";
    REQUIRE(std::ifstream(f).good());
    CHECK(vc::h5::File::open(f).attr_string("/", "writer").find("dirty") == std::string::npos);
    // each steady over its window (scripts/chute_steady.py, kept beside it)
    CHECK(vc::testing::slurp(dir + "/chute_a" + a + "/steady.txt").find("not steady") ==
          std::string::npos);
    chutes += " " + f;
  }
  const std::string cout_ = tmp("local_chute_closures.h5");
  REQUIRE(run_tool("fit", "--fields" + chutes + " --out " + cout_ + " --skip-failed").code == 0);
  auto cnow = vc::h5::File::open(cout_), ckept = vc::h5::File::open(dir + "/closures_chute.h5");
  for (const char* g : {"/mu_I", "/viscosity", "/mu_KT", "/diffusion"}) {
    INFO(g);
    const auto a = cnow.attr_doubles(g, "values"), b = ckept.attr_doubles(g, "values");
    REQUIRE(a.size() == b.size());
    for (size_t k = 0; k < a.size(); ++k) CHECK(a[k] == Approx(b[k]).epsilon(1e-9));
  }
  const std::string figs = tmp("local_figures");
  const auto fr = vc::testing::run_command(
      "/usr/bin/python3 " + std::string(VANECELL_ROOT) + "/scripts/local_figures.py --local " +
      dir + " --vane " + std::string(VANECELL_ROOT) + "/data/results/paper-wedge --out " + figs);
  INFO(fr.err);
  REQUIRE(fr.code == 0);
  for (const char* p : {"local_mu_I.png", "local_figD1.png", "local_T.png", "local_phic.png"})
    CHECK(std::ifstream(figs + "/" + p).good());
}
