// The vane cell from the outside: simulate pack of a tiny wedge cell (packing fraction, bed
// height, overlaps, determinism), a short run from it (torque balance in the monitor), and
// the rejected scenes (Ro <= Ri, wedge_blades not dividing blades, a pack of another cell).
#include <sys/wait.h>
#include <unistd.h>
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "h5.hpp"
#include "layout.hpp"
#include "tests/support/tool_run.hpp"

namespace L = vc::layout::samples;

namespace {
using vc::testing::Result;
std::string tmp(const std::string& name) { return vc::testing::tmp_path("vane", name); }
Result sim(const std::string& args) { return vc::testing::run_tool("simulate", args); }
std::string write(const std::string& name, const std::string& text) {
  return vc::testing::write_file(tmp(name), text);
}
// a tiny cell: 2 of 6 blades (120 degree wedge), gap of 8 d, bed of 6 d
const char* kTiny =
    "[geometry]\nkind = \"vane\"\nRi = 4.0\nRo = 12.0\nheight = 6.0\nHm = 5.0\nblades = 6\n"
    "blade_thickness = 1.0\nshaft_radius = 2.0\nwedge_blades = 2\n[run]\nthreads = 1\n";
constexpr double kPi = 3.14159265358979323846;
}  // namespace

// The checks every vane pack must pass: a dense bulk (random close packing of frictional
// spheres lies between ~0.58 and 0.64), the asked height within d (the cut leaves the centres
// below H; the top layer sticks out by up to a radius), no overlap above 1 % of the smaller
// radius (pairs including the seam images, walls), and at rest: kinetic energy below the
// pack's own tolerance of 1e-5 M g d plus the rigid rotation with the vane of the particles
// inside Ri. Returns the bulk packing fraction.
struct Cell {
  double Ri, Ro, H;  // / d
};
constexpr Cell kTinyCell{4, 12, 6}, kSmallCell{8, 18, 10};

double check_pack(const std::string& pack, const Cell& c) {
  auto f = vc::h5::File::open(pack);
  const double d = 1e-3, alpha = 2 * kPi / 3;
  CHECK(f.attr_double("/", L::attr_Ri) == Approx(c.Ri * d));
  CHECK(f.attr_double("/", L::attr_Ro) == Approx(c.Ro * d));
  CHECK(f.attr_double("/", L::attr_wedge_angle) == Approx(alpha));
  const double phi = f.attr_double("/", "packing_fraction"),
               bed = f.attr_double("/", L::attr_bed_height);
  INFO("bulk packing fraction " << phi << ", bed height " << bed / d << " d");
  CHECK(phi > 0.58);
  CHECK(phi < 0.64);
  CHECK(std::fabs(bed - c.H * d) < d);
  const auto rad = f.read<double>(L::radius);
  const auto pos = f.read<double>(L::position);
  const auto vel = f.read<double>(L::velocity);
  const auto spin = f.read<double>(L::angular_velocity);
  const double omega = f.attr_double("/", L::attr_omega), rho_p = 2400, g = 9.81;
  const size_t n = rad.size();
  double worst = 0, ke = 0, krot = 0, mass = 0;
  for (size_t i = 0; i < n; ++i) {
    const double x = pos[3 * i], y = pos[3 * i + 1], z = pos[3 * i + 2];
    const double m = rho_p * 4.0 / 3.0 * kPi * std::pow(rad[i], 3), I = 0.4 * m * rad[i] * rad[i];
    mass += m;
    for (int k = 0; k < 3; ++k)
      ke += 0.5 * m * vel[3 * i + k] * vel[3 * i + k] + 0.5 * I * spin[3 * i + k] * spin[3 * i + k];
    if (std::hypot(x, y) < c.Ri * d) krot += 0.5 * m * omega * omega * (x * x + y * y);
    worst = std::max(worst, (rad[i] - z) / rad[i]);
    worst = std::max(worst, (std::hypot(x, y) + rad[i] - c.Ro * d) / rad[i]);
    for (size_t j = 0; j < n; ++j)
      for (int k = -1; k <= 1; ++k) {
        if (j == i && k == 0) continue;
        const double c = std::cos(k * alpha), s = std::sin(k * alpha);
        const double xj = c * pos[3 * j] - s * pos[3 * j + 1],
                     yj = s * pos[3 * j] + c * pos[3 * j + 1];
        const double dd =
            std::sqrt((x - xj) * (x - xj) + (y - yj) * (y - yj) + std::pow(z - pos[3 * j + 2], 2));
        worst = std::max(worst, (rad[i] + rad[j] - dd) / std::min(rad[i], rad[j]));
      }
  }
  INFO("worst overlap " << 100 * worst << " % of the smaller radius, " << n << " particles");
  CHECK(worst < 0.01);
  INFO("kinetic energy " << ke << " J, tolerance " << 1e-5 * mass * g * d + krot << " J");
  CHECK(ke < 1e-5 * mass * g * d + krot);
  return phi;
}

TEST_CASE(
    "vane pack: dense bed of the asked height, no overlaps, deterministic; run balances torques",
    "[blackbox][vane]") {
  const auto scene = write("tiny.toml", kTiny);
  const auto pack = tmp("pack.h5"), pack2 = tmp("pack2.h5");
  Result r = sim("pack --scene " + scene + " --out " + pack);
  INFO(r.err);
  REQUIRE(r.code == 0);
  check_pack(pack, kTinyCell);
  const auto pos = vc::h5::File::open(pack).read<double>(L::position);
  // same seed, same packing
  r = sim("pack --scene " + scene + " --out " + pack2 + " --quiet");
  REQUIRE(r.code == 0);
  CHECK(vc::h5::File::open(pack2).read<double>(L::position) == pos);
  // a run from it: torque on the vane balances the torques on outer wall and bottom
  const auto out = tmp("run.h5");
  r = sim("run --scene " + scene + " --init " + pack +
          " --speed 0.02 --steps 30000 --sample-every 10000 --monitor-every 100 --out " + out +
          " --quiet");
  REQUIRE(r.code == 0);
  auto g = vc::h5::File::open(out);
  CHECK(g.attr_double("/", L::attr_omega) == Approx(0.02 * std::sqrt(9.81 * 5e-3) / 1e-3));
  const auto vt = g.read<double>(L::monitor_vane_torque);
  const auto wt = g.read<double>(L::monitor_wall_torque);
  const auto names = g.read_strings(L::wall_name);
  const size_t K = names.size(), M = vt.size();
  // second half of the run: means of vane and (outer + bottom), block standard error
  double sv = 0, so = 0;
  std::vector<double> blocks;
  const size_t m0 = M / 2, nb = 10, bl = (M - m0) / nb;
  for (size_t b = 0; b < nb; ++b) {
    double s = 0;
    for (size_t m = m0 + b * bl; m < m0 + (b + 1) * bl; ++m) {
      double o = 0;
      for (size_t k = 0; k < K; ++k)
        if (names[k] == "outer" || names[k] == "bottom") o += wt[m * K + k];
      sv += vt[m];
      so += o;
      s += vt[m] + o;
    }
    blocks.push_back(s / bl);
  }
  double mean = 0, var = 0;
  for (double b : blocks) mean += b / nb;
  for (double b : blocks) var += (b - mean) * (b - mean) / (nb - 1);
  const double se = std::sqrt(var / nb);
  sv /= (nb * bl);
  so /= (nb * bl);
  INFO("vane torque " << sv << " N m, outer + bottom " << so << " N m, sum " << mean << " +- "
                      << se);
  CHECK(sv < 0);  // the bed resists the vane: torque on it opposes Omega > 0
  CHECK(std::fabs(mean) < 3 * se + 0.05 * std::fabs(sv));
  for (const auto& p : {pack, pack2, out}) std::remove(p.c_str());
}

TEST_CASE("the fast pack (fcc fill, soft pour, drag) pours the small cell's bed in fewer steps",
          "[blackbox][vane]") {
  // the paper wedge's method (data/scenes/paper-wedge.toml [pack]) on the small cell of the
  // demo: the same checks as the default pour's bed, and the same material state to within
  // the spread of packings. Measured over seeds 1-4 (2 threads, 2026-12-22): the default
  // pour's bulk phi 0.616-0.631, the fast pack's 0.614-0.628, their difference per seed
  // -0.012 to +0.017 (spread ~0.009); the bound 0.025 is ~3 of it, and far inside the range
  // from random loose, ~0.58, to random close packing, ~0.64. (It was 0.015, from a spread
  // of 0.004 that more seeds did not bear out: seed 1 of a build that only reorders the rows
  // in memory gave a difference of 0.017.)
  const std::string scene = std::string(VANECELL_ROOT) + "/data/scenes/small.toml";
  const auto slow = tmp("small_default.h5"), fast = tmp("small_fast.h5");
  Result r = sim("pack --scene " + scene + " --out " + slow + " --quiet");
  REQUIRE(r.code == 0);
  r = sim("pack --scene " + scene + " --out " + fast +
          " --pack.fill fcc --pack.soften 10 --pack.damping 30 --pack.quench 300");
  INFO(r.err);
  REQUIRE(r.code == 0);
  auto fs = vc::h5::File::open(slow), ff = vc::h5::File::open(fast);
  // every phase of the method ran: the soft pour, the stiffening, the cut, the free relaxation
  for (const char* phase : {"steps_pour", "steps_stiffen", "steps_after_cut", "steps_without_drag"})
    CHECK(ff.attr_double("/", phase) > 0);
  // the soft pour takes larger steps, as many per collision as the real material: soften 10
  // makes the Hertz collision time 10^0.4 = 2.5 x longer
  CHECK(ff.attr_double("/", "dt_pour") ==
        Approx(ff.attr_double("/", "dt") * std::pow(10, 0.4)).epsilon(1e-3));
  // The pour is where the method saves steps: a third of the fall from the fcc fill, 2.5 x
  // longer steps. Measured over five seeds (2 threads): the default pour 41,500-51,000 steps,
  // the soft pour with its stiffening 20,500-24,000 (ratio <= 0.58). The whole preparation
  // is no test on this shallow cell: the relaxation after the cut dominates it, and the
  // totals of single realisations overlap (default 51,500-65,000, fast 47,000-58,500); the
  // deep paper wedge is where the whole method pays (commit bd6b1e2: the default had not
  // settled after 43 min).
  const double pour_slow = fs.attr_double("/", "steps_pour"),
               pour_fast = ff.attr_double("/", "steps_pour") + ff.attr_double("/", "steps_stiffen");
  INFO("pour steps: default " << pour_slow << ", fast (with the stiffening) " << pour_fast);
  CHECK(pour_fast < 0.7 * pour_slow);
  const double phi_slow = check_pack(slow, kSmallCell);
  const double phi_fast = check_pack(fast, kSmallCell);
  INFO("phi: default " << phi_slow << ", fast " << phi_fast);
  CHECK(std::fabs(phi_fast - phi_slow) < 0.025);
  // the method is stored with the pack (provenance), so a run knows how its bed was made
  const auto toml = ff.attr_string("/", "scene");
  CHECK(toml.find("fill = \"fcc\"") != std::string::npos);
  for (const auto& p : {slow, fast}) std::remove(p.c_str());
}

TEST_CASE("bad vane scenes and a pack of another cell fail cleanly", "[blackbox][vane]") {
  const auto scene = write("tiny2.toml", kTiny);
  for (const std::string bad : {"--geometry.Ro 4", "--geometry.Ro 3", "--geometry.wedge_blades 4",
                                "--geometry.shaft_radius 5", "--geometry.shaft_radius 0.5",
                                "--geometry.blade_thickness 0", "--geometry.blade_thickness 5"}) {
    const auto out = tmp("bad.h5");
    const Result r = sim("pack --scene " + scene + " " + bad + " --out " + out);
    INFO(bad << ": " << r.err);
    CHECK(r.code == 1);
    CHECK(vc::testing::count_lines(r.err) == 1);
    CHECK(r.err.find("error") != std::string::npos);
    CHECK(!std::ifstream(out).good());
  }
  // a pack file of the small cell given to a run of the tiny cell
  const std::string small = std::string(VANECELL_ROOT) + "/data/scenes/small.toml";
  const auto pack = tmp("small_like.h5");
  // a quick stand-in pack: a table of one particle run briefly in the small cell
  const auto table = write("one.tsv", "0.012 0.005 0.0006 0 0 0 0 0 0 0.0005\n");
  Result r = sim("run --scene " + small + " --init " + table +
                 " --speed 0.01 --steps 10 --sample-every 10 --out " + pack + " --quiet");
  INFO(r.err);
  REQUIRE(r.code == 0);
  const auto out = tmp("other.h5");
  r = sim("run --scene " + scene + " --init " + pack +
          " --speed 0.01 --steps 10 --sample-every 10 --out " + out);
  INFO(r.err);
  CHECK(r.code == 1);
  CHECK(vc::testing::count_lines(r.err) == 1);
  CHECK(r.err.find("another scene") != std::string::npos);
  CHECK(!std::ifstream(out).good());
  std::remove(pack.c_str());
}

TEST_CASE("a whole cell without a shaft packs with its blades where geometry.blade_phase puts them",
          "[blackbox][vane]") {
  // the tiny cell whole (6 blades of 0.5 d), no shaft, blade 0 at 0 degrees (LIGGGHTS' vane)
  const std::string scene = write(
      "phase0.toml",
      "[geometry]\nkind = \"vane\"\nRi = 4.0\nRo = 12.0\nheight = 6.0\nHm = 5.0\nblades = 6\n"
      "blade_thickness = 0.5\nshaft_radius = 0.0\nwedge_blades = 6\nblade_phase = 0.0\n[run]\n"
      "threads = 1\n");
  const std::string pack = tmp("phase0_pack.h5");
  Result r = sim("pack --scene " + scene + " --out " + pack + " --quiet");
  INFO(r.err);
  REQUIRE(r.code == 0);
  // inside Ri, no centre comes nearer a blade's mid-plane than a blade's half-thickness plus
  // the smallest radius (0.25 d + 0.4 d, less 1 % of a radius of overlap allowed); the
  // midway lines (30 + 60 k degrees) are where the particles between blades sit
  auto f = vc::h5::File::open(pack);
  const auto pos = f.read<double>(L::position);
  const double d = 1e-3;
  double nearest_blade = 1e9, nearest_midway = 1e9;
  for (size_t i = 0; 3 * i < pos.size(); ++i) {
    const double x = pos[3 * i], y = pos[3 * i + 1], rho = std::hypot(x, y);
    if (rho > 3.5 * d || rho < 1.0 * d) continue;
    for (int k = 0; k < 6; ++k) {
      for (double a : {k * kPi / 3, k * kPi / 3 + kPi / 6}) {
        const double along = x * std::cos(a) + y * std::sin(a);
        if (along <= 0) continue;
        const double across = std::fabs(-x * std::sin(a) + y * std::cos(a));
        (a == k * kPi / 3 ? nearest_blade : nearest_midway) =
            std::min(a == k * kPi / 3 ? nearest_blade : nearest_midway, across);
      }
    }
  }
  INFO("nearest centre to a blade plane " << nearest_blade / d << " d, to a midway line "
                                          << nearest_midway / d << " d");
  CHECK(nearest_blade > (0.25 + 0.4 * 0.99) * d);
  CHECK(nearest_midway < 0.25 * d);
  // and it runs (the walls of the run stand where the pack's did)
  r = sim("run --scene " + scene + " --init " + pack + " --speed 0.1 --steps 500 --out " +
          tmp("phase0_run.h5") + " --quiet");
  INFO(r.err);
  CHECK(r.code == 0);
  for (const auto& p : {pack, tmp("phase0_run.h5"), tmp("phase0_run.xdmf")}) std::remove(p.c_str());
}
