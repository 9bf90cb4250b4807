// The chute (simulate/cell/chute.*): a layer poured onto a base of fixed grains and let flow
// down a slope; its base stays put, its steady bulk obeys the force balance of an inclined
// layer, it resumes bit for bit, and scenes that cannot make one are refused in one line.
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>

#include "h5.hpp"
#include "tests/support/kill_resume.hpp"
#include "tests/support/tool_run.hpp"

using vc::testing::run_tool;
using vc::testing::tmp_path;

namespace {
// 8 x 8 d, 800 grains: a layer of about 12 d on a base 1.5 d thick.
const char* kScene =
    "[geometry]\nkind = \"chute\"\nbox = [8.0, 8.0, 40.0]\n[particles]\ncount = 800\n"
    "[run]\ngravity = 9.81\nskin = 0.4\nthreads = 2\n[chute]\nangle = 22.0\nbase = 1.5\n";
}  // namespace

TEST_CASE("a chute's base stays put and its steady bulk obeys the force balance",
          "[blackbox][physics][chute]") {
  const std::string scene = tmp_path("chute", "chute.toml");
  std::ofstream(scene) << kScene;
  const std::string pack = tmp_path("chute", "pack.h5");
  REQUIRE(run_tool("simulate", "pack --scene " + scene + " --out " + pack + " --quiet").code == 0);
  auto pf = vc::h5::File::open(pack);
  const size_t nb = static_cast<size_t>(pf.attr_double("/", "fixed_particles"));
  const auto p0 = pf.read<double>("/snapshots/position");
  const size_t n = p0.size() / 3;
  REQUIRE(nb > 0);
  REQUIRE(nb < n);
  // the base is the grains whose centres lie below chute.base, ids first
  for (size_t i = 0; i < n; ++i) CHECK((p0[3 * i + 2] < 1.5e-3) == (i < nb));

  // 3 s of flow at 22 degrees; the second half averaged
  const std::string out = tmp_path("chute", "run.h5"), fields = tmp_path("chute", "fields.h5");
  REQUIRE(run_tool("simulate", "run --scene " + scene + " --init " + pack +
                                   " --steps 640000 --sample-every 6400 --out " + out + " --quiet")
              .code == 0);
  auto f = vc::h5::File::open(out);
  const auto pos = f.read<double>("/snapshots/position");
  const auto vel = f.read<double>("/snapshots/velocity");
  const size_t ns = pos.size() / (3 * n);
  REQUIRE(ns == 100);
  // the base grains never move: every snapshot holds the pack's positions bit for bit
  bool still = true;
  for (size_t k = 0; k < ns; ++k)
    for (size_t i = 0; i < nb; ++i)
      for (int c = 0; c < 3; ++c)
        still = still && pos[(k * n + i) * 3 + c] == p0[3 * i + c] && vel[(k * n + i) * 3 + c] == 0;
  CHECK(still);
  // steady: the flowing grains' mean speed down the slope in the last two quarters of the
  // run; its change over 0.75 s is an acceleration that must stay below 1 % of g sin(theta),
  // the weight that drives the layer (else its inertia enters the force balance below)
  auto mean_vx = [&](size_t k0, size_t k1) {
    double s = 0;
    for (size_t k = k0; k < k1; ++k)
      for (size_t i = nb; i < n; ++i) s += vel[(k * n + i) * 3];
    return s / double((k1 - k0) * (n - nb));
  };
  const double v1 = mean_vx(50, 75), v2 = mean_vx(75, 100);
  INFO("mean speed down the slope " << v1 << " then " << v2 << " m/s");
  CHECK(v1 > 0.05);
  const double t_quarter = 25 * 6400 * f.attr_double("/", "dt");
  CHECK(std::fabs(v2 - v1) / t_quarter < 0.01 * 9.81 * std::sin(22.0 * M_PI / 180));

  REQUIRE(run_tool("average",
                   "--in " + out + " --first 50 --bin 2 --strain-min 0 --quiet --out " + fields)
              .code == 0);
  auto F = vc::h5::File::open(fields);
  const auto sigma = F.read<double>("/fields/sigma");  // [nr,1,3,3], (height, x, y) basis
  const auto valid = F.read<uint8_t>("/fields/valid");
  const auto mu = F.read<double>("/fields/mu"), se_mu = F.read<double>("/stderr/mu");
  const auto v = F.read<double>("/fields/v_theta");
  const double tan_theta = std::tan(22.0 * M_PI / 180);
  size_t used = 0;
  double sxz = 0, szz = 0, rel = 0, v_prev = -1;
  for (size_t i = 0; i < valid.size(); ++i) {
    if (!valid[i]) continue;
    ++used;
    // (sigma > 0 in compression: the shear stress on a plane of constant height points up
    // the slope, against the flow above it)
    sxz += -sigma[9 * i + 1];
    szz += sigma[9 * i + 0];
    rel = std::max(rel, se_mu[i] / mu[i]);
    CHECK(v[i] > v_prev);  // faster with height: sheared by its weight
    v_prev = v[i];
  }
  REQUIRE(used >= 2);
  // In a steady layer on an incline the weight of what lies above a plane is borne by it:
  // sigma_xz / sigma_zz = tan(theta) at every height (kinetic and contact stress together).
  // Its error is taken as that of the same layers' mu = tau / P (the same stresses, their
  // fluctuations correlated alike), three times the largest relative one. The project's mu
  // (the deviator's invariant over the mean stress) differs from it by the normal-stress
  // differences and is not tested against tan(theta).
  const double ratio = sxz / szz;
  INFO("sigma_xz / sigma_zz = " << ratio << " over " << used << " bulk layers; tan(theta) = "
                                << tan_theta << "; relative error of mu " << rel);
  CHECK(std::fabs(ratio - tan_theta) < 3 * rel * tan_theta);
  CHECK(f.read<double>("/monitor/max_overlap").back() < 0.02);
  for (const auto& p : {scene, pack, out, fields}) std::remove(p.c_str());
}

TEST_CASE("chute scenes that cannot run are refused in one line", "[blackbox][chute]") {
  const std::string g = "[geometry]\nkind = \"chute\"\nbox = [8.0, 8.0, 40.0]\n";
  const std::string rest = "[particles]\ncount = 500\n[run]\ngravity = 9.81\n";
  struct Bad {
    const char* what;
    std::string toml;
    const char* says;
  };
  const Bad bad[] = {
      {"a flat chute", g + rest + "[chute]\nangle = 0.0\n", "chute.angle"},
      {"a negative angle", g + rest + "[chute]\nangle = -10.0\n", "chute.angle"},
      {"a vertical chute", g + rest + "[chute]\nangle = 90.0\n", "chute.angle"},
      {"a chute without a base", g + rest + "[chute]\nbase = 0.0\n", "rough base"},
      {"no gravity", g + "[particles]\ncount = 500\n[run]\ngravity = 0.0\n", "run.gravity"},
      {"a vane-only key",
       "[geometry]\nkind = \"chute\"\nbox = [8.0, 8.0, 40.0]\nRo = 55.0\n" + rest, "geometry.Ro"},
      {"a shear-box key", g + rest + "[shear]\ngamma_dot = 10.0\n", "shear.gamma_dot"},
      {"a chute narrower than two cut-offs across the slope",
       "[geometry]\nkind = \"chute\"\nbox = [8.0, 2.5, 40.0]\n" + rest, "two cut-offs"},
  };
  for (const auto& b : bad) {
    INFO(b.what);
    const std::string scene = tmp_path("chute", "bad.toml");
    std::ofstream(scene) << b.toml;
    const std::string out = tmp_path("chute", "bad.h5");
    std::remove(out.c_str());
    const auto r = run_tool("simulate", "pack --scene " + scene + " --out " + out + " --quiet");
    CHECK(r.code != 0);
    CHECK(vc::testing::count_lines(r.err) == 1);
    CHECK(r.err.find(b.says) != std::string::npos);
    CHECK(!std::ifstream(out).good());  // nothing written
  }
  // an initial state without a fixed base (a table of particles) cannot start a chute
  const std::string scene = tmp_path("chute", "nobase.toml");
  std::ofstream(scene) << g + rest;
  const std::string table = vc::testing::write_file(tmp_path("chute", "nobase.txt"),
                                                    "0.002 0.002 0.002 0 0 0 0 0 0 0.0005\n"
                                                    "0.004 0.004 0.002 0 0 0 0 0 0 0.0005\n");
  const std::string out = tmp_path("chute", "nobase.h5");
  std::remove(out.c_str());
  const auto r =
      run_tool("simulate", "run --scene " + scene + " --init " + table +
                               " --steps 10 --sample-every 10 --out " + out + " --quiet");
  CHECK(r.code != 0);
  CHECK(vc::testing::count_lines(r.err) == 1);
  CHECK(r.err.find("no fixed base") != std::string::npos);
  CHECK(!std::ifstream(out).good());
}

TEST_CASE("a chute killed mid-run resumes bit for bit", "[blackbox][checkpoint][chute]") {
  // the base's fixed grains are fixed through the checkpoint (their zero inverse masses)
  const auto k = vc::testing::kill_and_resume("chute", kScene);
  vc::testing::check_same_bits(
      k.ref, k.out,
      {"/snapshots/position", "/snapshots/velocity", "/snapshots/angular_velocity",
       "/contacts/force", "/monitor/kinetic_energy"});
  CHECK(vc::h5::File::open(k.out).attr_double("/", "fixed_particles") ==
        vc::h5::File::open(k.ref).attr_double("/", "fixed_particles"));
  vc::testing::remove_kill_resume(k);
}
