// bin/simulate from the outside: a working run and pack, the particle file layout, and every
// rejected input of docs/DESIGN.md §10 that applies here (one-line error, non-zero exit, no file).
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
#include "simulate/run/xdmf.hpp"
#include "tests/support/tool_run.hpp"

namespace L = vc::layout::samples;

namespace {
using vc::testing::exists;
using vc::testing::Result;
std::string tmp(const std::string& name) { return vc::testing::tmp_path("sim", name); }
Result sim(const std::string& args) { return vc::testing::run_tool("simulate", args); }
long lines(const std::string& s) { return vc::testing::count_lines(s); }
std::string write(const std::string& name, const std::string& text) {
  return vc::testing::write_file(tmp(name), text);
}

const char* kNoneScene = "[geometry]\nkind = \"none\"\n[run]\ngravity = 0.0\nthreads = 1\n";
// two spheres of d = 1 mm approaching head-on at 0.04 m/s, one spinning
const char* kPairTable =
    "# x y z vx vy vz wx wy wz radius\n"
    "-0.0006 0 0  0.02 0 0  0 0 5  0.0005\n"
    " 0.0006 0.0001 0 -0.02 0 0  0 0 0  0.0005  # comment\n";
// 150 spheres on a 4 x 4 lattice of columns in the 6 d box of the determinism tests, as a
// table: a table of falling spheres (moving: with small horizontal velocities)
std::string lattice_table(const std::string& name, bool moving) {
  std::ostringstream t;
  for (int k = 0; k < 150; ++k)
    t << 0.8e-3 + 1.1e-3 * (k % 4) << " " << 0.8e-3 + 1.1e-3 * ((k / 4) % 4) << " "
      << 1e-3 + 1.2e-3 * (k / 16) << " " << (moving ? 0.01 * ((k * 7) % 5 - 2) : 0.0)
      << " 0 0 0 0 0 " << 0.45e-3 + 0.01e-3 * (k % 10) << "\n";
  return write(name, t.str());
}
}  // namespace

TEST_CASE("simulate run writes the particle file (docs/DESIGN.md §2)", "[blackbox]") {
  const auto scene = write("none.toml", kNoneScene);
  const auto table = write("pair.tsv", kPairTable);
  const auto out = tmp("pair.h5");
  const Result r = sim("run --scene " + scene + " --init " + table +
                       " --steps 2000 --sample-every 100 --out " + out + " --quiet");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK(r.err.empty());  // --quiet
  CHECK(!exists(out + ".tmp"));
  auto f = vc::h5::File::open(out);
  CHECK(f.attr_string("/", "schema") == L::schema);
  for (const char* a :
       {L::attr_speed, L::attr_omega, L::attr_d_mean, L::attr_rho_p, L::attr_gravity, L::attr_Ri,
        L::attr_Ro, L::attr_bed_height, L::attr_wedge_angle, L::attr_dt})
    CHECK(f.has_attr("/", a));
  CHECK(f.has_attr("/", L::attr_blades));
  CHECK(f.has_attr("/", "writer"));
  CHECK(f.has_attr("/", "scene"));
  const double dt = f.attr_double("/", L::attr_dt);
  CHECK(dt == Approx(0.2 * 3.14159265358979 * 0.4e-3 * std::sqrt(2400 / (2e7 / 2.44)) /
                     (0.1631 * 0.22 + 0.8766)));
  CHECK(f.shape(L::time) == vc::h5::Shape{20});
  CHECK(f.shape(L::position) == vc::h5::Shape{20, 2, 3});
  const auto off = f.read<uint64_t>(L::contact_offset);
  REQUIRE(off.size() == 21);
  const auto ci = f.read<int64_t>(L::contact_i), cj = f.read<int64_t>(L::contact_j);
  CHECK(off.back() == ci.size());
  CHECK(off.back() > 0);  // the spheres touch during some snapshots
  for (size_t k = 0; k < ci.size(); ++k) CHECK((ci[k] == 0 && cj[k] == 1));
  // the pair conserves momentum exactly up to rounding
  const auto v = f.read_rows<double>(L::velocity, 19, 1);
  CHECK(std::fabs(v[0] + v[3]) < 1e-15);
  std::remove(out.c_str());
}

TEST_CASE("simulate pack pours a box bed, and run continues from it", "[blackbox]") {
  const auto scene =
      write("box.toml",
            "[geometry]\nkind = \"box\"\nbox = [6.0, 6.0, 12.0]\n[particles]\ncount = 80\n"
            "[run]\nthreads = 2\nskin = 0.5\n");
  const auto pack = tmp("pack.h5");
  Result r = sim("pack --scene " + scene + " --out " + pack + " --quiet");
  INFO(r.err);
  REQUIRE(r.code == 0);
  auto f = vc::h5::File::open(pack);
  CHECK(f.shape(L::position) == vc::h5::Shape{1, 80, 3});
  const double bed = f.attr_double("/", L::attr_bed_height);
  CHECK(bed > 2e-3);
  CHECK(bed < 5e-3);
  const auto names = f.read_strings(L::wall_name);
  REQUIRE(names.size() == 6);
  CHECK(names[4] == "bottom");
  // the bed rests on the bottom: its wall contacts carry the weight
  const auto j = f.read<int64_t>(L::contact_j);
  long bottom = 0;
  for (auto x : j) bottom += x == -5;
  CHECK(bottom > 10);
  const auto out = tmp("fromPack.h5");
  r = sim("run --scene " + scene + " --init " + pack + " --steps 200 --sample-every 100 --out " +
          out + " --quiet");
  CHECK(r.code == 0);
  CHECK(exists(out));
  std::remove(out.c_str());
  std::remove(pack.c_str());
}

TEST_CASE("two runs with the same threads and seed give bit-identical files",
          "[blackbox][determinism]") {
  const auto scene =
      write("det.toml",
            "[geometry]\nkind = \"box\"\nbox = [6.0, 6.0, 20.0]\n[particles]\ncount = 150\n"
            "[run]\nthreads = 2\n");
  // start from a generated lattice: a table of falling spheres
  const auto table = lattice_table("det.tsv", true);
  const auto a = tmp("detA.h5"), b = tmp("detB.h5");
  REQUIRE(sim("run --scene " + scene + " --init " + table +
              " --steps 3000 --sample-every 1000 --out " + a + " --quiet")
              .code == 0);
  REQUIRE(sim("run --scene " + scene + " --init " + table +
              " --steps 3000 --sample-every 1000 --out " + b + " --quiet")
              .code == 0);
  auto fa = vc::h5::File::open(a), fb = vc::h5::File::open(b);
  for (const char* d :
       {L::position, L::velocity, L::angular_velocity, L::contact_force, L::contact_point})
    CHECK(fa.read<double>(d) == fb.read<double>(d));
  CHECK(fa.read<int64_t>(L::contact_j) == fb.read<int64_t>(L::contact_j));
  std::remove(a.c_str());
  std::remove(b.c_str());
}

TEST_CASE("a thread limit below run.threads: that many threads, a warning, no hang",
          "[blackbox][threads]") {
  // The force pass's threads wait for each other by count; a team smaller than asked for
  // (OMP_THREAD_LIMIT) had waited forever. Now the run takes the limit, says so, and gives
  // what a run asked for one thread gives, bit for bit.
  const auto scene = write(
      "lim.toml", "[geometry]\nkind = \"box\"\nbox = [6.0, 6.0, 20.0]\n[particles]\ncount = 150\n");
  const auto table = lattice_table("lim.tsv", false);
  const auto a = tmp("limA.h5"), b = tmp("limB.h5");
  const std::string args =
      "run --scene " + scene + " --init " + table + " --steps 600 --sample-every 300 --out ";
  const Result limited = vc::testing::run_command("timeout 120 env OMP_THREAD_LIMIT=1 " +
                                                  std::string(VANECELL_BIN_DIR) + "/simulate " +
                                                  args + a + " --run.threads 2 --quiet");
  REQUIRE(limited.code == 0);
  CHECK(vc::testing::lines_with(limited.err, "warning:") == 1);
  CHECK(limited.err.find("OMP_THREAD_LIMIT = 1") != std::string::npos);
  REQUIRE(sim(args + b + " --run.threads 1 --quiet").code == 0);
  auto fa = vc::h5::File::open(a), fb = vc::h5::File::open(b);
  for (const char* d : {L::position, L::velocity, L::angular_velocity, L::contact_force})
    CHECK(fa.read<double>(d) == fb.read<double>(d));
  std::remove(a.c_str());
  std::remove(b.c_str());
}

TEST_CASE("rejected inputs: one-line error, non-zero exit, no output file", "[blackbox][errors]") {
  const auto scene = write("none2.toml", kNoneScene);
  const auto table = write("pair2.tsv", kPairTable);
  const auto out = tmp("bad.h5");
  const std::string run = "run --steps 100 --sample-every 10 --out " + out;
  struct Case {
    std::string args, expect;
  };
  const auto bad_cols = write("badcols.tsv", "0 0 0 0 0 0 0 0 0.0005\n");
  const auto bad_num = write("badnum.tsv", "0 0 0 0 0 0 0 0 0 abc\n");
  const auto empty = write("empty.tsv", "# nothing\n");
  const auto corrupt = write("corrupt.h5", "this is not HDF5 at all");
  const auto vane = write("vane.toml", "[geometry]\nkind = \"vane\"\n");
  const auto unknown = write("unknown.toml", "[geometry]\nkind = \"none\"\nRix = 3.0\n");
  const auto outside = write("outside.toml", "[geometry]\nkind = \"box\"\nbox = [5.0, 5.0, 5.0]\n");
  const auto fast =
      write("fast.tsv", "-0.0006 0 0 10 0 0 0 0 0 0.0005\n0.0006 0 0 -10 0 0 0 0 0 0.0005\n");
  const Case cases[] = {
      {"--scene " + scene + " --material.restitution 1.5 --init " + table + " " + run,
       "restitution"},
      {"--scene " + scene + " --material.young -1 --init " + table + " " + run, "young"},
      {"--scene " + scene + " --run.skin 0 --init " + table + " " + run, "skin"},
      {"--scene " + scene + " --run.dt_fraction 2 --init " + table + " " + run, "dt_fraction"},
      {"--scene " + scene + " --init /nonexistent/x.tsv " + run, "cannot open"},
      {"--scene " + scene + " --init " + bad_cols + " " + run, "columns"},
      {"--scene " + scene + " --init " + bad_num + " " + run, "not a number"},
      {"--scene " + scene + " --init " + empty + " " + run, "no particles"},
      {"--scene " + scene + " --init " + corrupt + " " + run, "not an HDF5"},
      {"--scene " + scene + " --init " + table + " run --steps 0 --sample-every 1 --out " + out,
       "steps"},
      {"--scene " + vane + " --init " + table + " " + run, "of the vane cell"},
      {"--scene " + outside + " --init " + table + " " + run, "outside the box"},
      {"--scene " + scene + " --init " + fast + " run --steps 2000 --sample-every 1000 --out " +
           out,
       "overlap"},
      {"--scene " + unknown + " --init " + table + " " + run, "Rix"},
  };
  for (const auto& c : cases) {
    // scene options may come before or after the subcommand; put them after it
    std::string args = c.args;
    const auto pos = args.find("run ");
    std::string sub = args.substr(pos);
    std::string pre = args.substr(0, pos);
    const Result r = sim(sub.substr(0, 4) + pre + sub.substr(4));
    INFO("args: " << c.args << "\nstderr: " << r.err);
    CHECK(r.code != 0);
    CHECK(lines(r.err) == 1);
    CHECK(r.err.find("simulate: error:") == 0);
    CHECK(r.err.find(c.expect) != std::string::npos);
    CHECK(!exists(out));
    CHECK(!exists(out + ".tmp"));
    CHECK(r.err.find("nan") == std::string::npos);
  }
}

TEST_CASE(
    "a poorly resolved collision is said once; the default time step resolves a 0.1 m/s impact",
    "[blackbox][warning]") {
  // head-on pair of d = 1 mm at 0.1 m/s relative: Hertz time 2.87 Rayleigh times of the pair
  // (about 22 steps at f = 0.2, 9 at f = 0.5; the warning fires below 15)
  const auto table =
      write("pair_fast.tsv",
            "-0.0006 0 0  0.05 0 0  0 0 0  0.0005\n0.0006 0 0 -0.05 0 0  0 0 0  0.0005\n");
  const auto scene = write("none_fast.toml", kNoneScene);
  const auto out = tmp("fast.h5");
  Result r = sim("run --scene " + scene + " --init " + table +
                 " --steps 2000 --monitor-every 1 --out " + out + " --quiet");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK(r.err.find("poorly resolved") == std::string::npos);
  r = sim("run --scene " + scene + " --run.dt_fraction 0.5 --init " + table +
          " --steps 1000 --monitor-every 1 --out " + out + " --quiet");
  REQUIRE(r.code == 0);
  CHECK(vc::testing::lines_with(r.err, "poorly resolved") == 1);
  CHECK(r.err.find("(< 15)") != std::string::npos);
  std::remove(out.c_str());
  std::remove(vc::sim::xdmf_path(out).c_str());
}

TEST_CASE("simulate scene --get prints one resolved scene key", "[blackbox]") {
  const std::string scene = std::string(VANECELL_ROOT) + "/data/scenes/small.toml";
  Result r = sim("scene --scene " + scene + " --get pipeline.speeds");
  INFO(r.err);
  CHECK(r.code == 0);
  CHECK(r.out == "0.04 0.08 0.16 0.32\n");  // the Makefile's V<speed> folder names
  r = sim("scene --scene " + scene + " --get analysis.profile_zmax --analysis.profile_zmax 8.5");
  CHECK(r.out == "8.5\n");  // resolved: options win over the file
  r = sim("scene --scene " + scene + " --get geometry.kind");
  CHECK(r.out == "vane\n");
  r = sim("scene --scene " + scene + " --get pipeline.nope");
  CHECK(r.code == 1);
  CHECK(lines(r.err) == 1);
  CHECK_THAT(r.err, Catch::Contains("simulate: error:") && Catch::Contains("pipeline.nope"));
}

TEST_CASE("simulate plan tables a decomposition and refuses what the cell cannot hold",
          "[blackbox][domain]") {
  const std::string scene = std::string(VANECELL_ROOT) + "/data/scenes/paper-wedge.toml";
  Result r = sim("plan --scene " + scene + " --ranks 1 4 20");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK(lines(r.out) == 4);  // header + 3 rows
  CHECK(r.out.rfind("ranks\tparticles\t", 0) == 0);
  CHECK(r.out.find("\n1\t") != std::string::npos);
  CHECK(r.out.find("\n20\t") != std::string::npos);  // 10 sectors x 2 layers
  // 61 ranks: prime, more than the wedge's 10 sectors and not a product with layers
  for (const auto& [args, what] : std::vector<std::pair<std::string, std::string>>{
           {"--ranks 61", "cannot split the cell between 61 MPI ranks"},
           {"--ranks 0", "--ranks must be >= 1"},
           {"--ranks 2 --phi 0.9", "--phi"},
           {"--ranks 2 --latency -1", "--latency"}}) {
    r = sim("plan --scene " + scene + " " + args);
    INFO(args << ": " << r.err);
    CHECK(r.code == 1);
    CHECK(lines(r.err) == 1);
    CHECK(r.err.find(what) != std::string::npos);
  }
}
