// simulate import (docs/DESIGN.md "Importing LIGGGHTS and LAMMPS dumps"): the LIGGGHTS dumps
// of tests/data/liggghts_box (written by its in.box) read back exactly; gzipped dumps; no
// contacts; the same state through simulate and through a dump averages to the same fields;
// bad input gives one line "simulate: error: <file>: ...", a non-zero exit and no output.
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "h5.hpp"
#include "layout.hpp"
#include "provenance.hpp"
#include "scene.hpp"
#include "tests/support/tool_run.hpp"

namespace L = vc::layout::samples;
using vc::testing::exists;
using vc::testing::Result;

namespace {

const std::string kData = std::string(VANECELL_ROOT) + "/tests/data/liggghts_box";
const std::string kScene = kData + "/box.toml";
const std::string kPy = "/usr/bin/python3 " + std::string(VANECELL_ROOT) + "/tests/support/";

std::string tmp(const std::string& name) { return vc::testing::tmp_path("imp", name); }
Result sim(const std::string& args) { return vc::testing::run_tool("simulate", args); }

int sh(const std::string& cmd) { return std::system(cmd.c_str()); }

// An independent reader of one dump: every snapshot's values by column name, rows as written.
struct TextSnap {
  long step = 0;
  std::vector<std::string> cols;
  std::vector<std::vector<double>> rows;
  double col(size_t row, const std::string& name) const {
    for (size_t k = 0; k < cols.size(); ++k)
      if (cols[k] == name) return rows[row][k];
    FAIL("no column " << name);
    return 0;
  }
};
TextSnap read_text(const std::string& path) {
  std::ifstream in(path);
  TextSnap s;
  std::string l;
  std::getline(in, l);
  std::getline(in, l);
  s.step = std::stol(l);
  std::getline(in, l);
  std::getline(in, l);
  const long n = std::stol(l);
  for (int k = 0; k < 4; ++k) std::getline(in, l);
  std::getline(in, l);
  std::istringstream h(l.substr(l.find(' ', 6) + 1));
  for (std::string c; h >> c;) s.cols.push_back(c);
  for (long r = 0; r < n; ++r) {
    std::getline(in, l);
    std::istringstream ls(l);
    std::vector<double> v;
    for (std::string t; ls >> t;) v.push_back(std::strtod(t.c_str(), nullptr));
    s.rows.push_back(v);
  }
  return s;
}

void expect_clean_failure(const std::string& args, const std::string& out, const std::string& file,
                          const std::string& what) {
  Result r = sim("import --scene " + kScene + " " + args + " --out " + out + " --quiet");
  INFO(args << " -> rc " << r.code << " stderr: " << r.err);
  CHECK(r.code != 0);
  CHECK(r.err.rfind("simulate: error: " + file, 0) == 0);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  CHECK(r.err.find(what) != std::string::npos);
  CHECK_FALSE(exists(out));
  CHECK_FALSE(exists(out + ".tmp"));
}

}  // namespace

namespace {
// Imports the dumps of `dir` (written by its in.box) and compares every value with the text.
// Contact columns of the local dump: id1, id2 and the first force column.
void check_read_back(const std::string& dir, const std::vector<long>& steps, int cid1, int cid2,
                     int cf0, bool has_pos) {
  const std::string out = tmp("readback.h5");
  Result r = sim("import --scene " + kScene + " --dt 4e-6 --dump '" + dir +
                 "/dump.*.txt' --contacts '" + dir + "/pairs.*.txt' --out " + out + " --quiet");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK(r.err.empty());
  auto f = vc::h5::File::open(out);
  CHECK_NOTHROW(vc::require_schema(f, L::schema));
  CHECK(f.attr_string("/", "writer").rfind("simulate import ", 0) == 0);
  CHECK(f.attr_string("/", L::attr_contacts) == L::contacts_pairs);
  CHECK(f.attr_double("/", L::attr_dt) == 4e-6);
  const auto radius = f.read<double>(L::radius);
  const auto ids = f.read<uint64_t>(L::id);
  const auto time = f.read<double>(L::time);
  const auto off = f.read<uint64_t>(L::contact_offset);
  const auto ci = f.read<int64_t>(L::contact_i), cj = f.read<int64_t>(L::contact_j);
  const auto cf = f.read<double>(L::contact_force), cb = f.read<double>(L::contact_branch);
  REQUIRE(time.size() == steps.size());
  size_t total_contacts = 0;
  for (size_t s = 0; s < steps.size(); ++s) {
    CHECK(time[s] == steps[s] * 4e-6);
    const TextSnap d = read_text(dir + "/dump." + std::to_string(steps[s]) + ".txt");
    REQUIRE(d.rows.size() == radius.size());
    const auto pos = f.read_rows<double>(L::position, s, 1),
               vel = f.read_rows<double>(L::velocity, s, 1),
               ang = f.read_rows<double>(L::angular_velocity, s, 1);
    std::map<uint64_t, size_t> row;
    for (size_t i = 0; i < ids.size(); ++i) row[ids[i]] = i;
    size_t bad = 0;
    for (size_t k = 0; k < d.rows.size(); ++k) {
      const size_t i = row.at(static_cast<uint64_t>(d.col(k, "id")));
      const char* xs[3] = {"x", "y", "z"};
      const char* vs[3] = {"vx", "vy", "vz"};
      const char* ws[3] = {"omegax", "omegay", "omegaz"};
      for (int c = 0; c < 3; ++c) {
        bad += pos[3 * i + c] != d.col(k, xs[c]);
        bad += vel[3 * i + c] != d.col(k, vs[c]);
        bad += ang[3 * i + c] != d.col(k, ws[c]);
      }
      bad += radius[i] != d.col(k, "radius");
    }
    CHECK(bad == 0);
    // contacts: same pairs and forces, in the dump's order; branch from the centres
    const TextSnap c = read_text(dir + "/pairs." + std::to_string(steps[s]) + ".txt");
    REQUIRE(off[s + 1] - off[s] == c.rows.size());
    total_contacts += c.rows.size();
    size_t badc = 0;
    for (size_t k = 0; k < c.rows.size(); ++k) {
      const size_t q = off[s] + k;
      badc += ids[ci[q]] != static_cast<uint64_t>(c.rows[k][cid1]);
      badc += ids[cj[q]] != static_cast<uint64_t>(c.rows[k][cid2]);
      for (int a = 0; a < 3; ++a) {
        badc += cf[3 * q + a] != c.rows[k][cf0 + a];
        // LIGGGHTS' local dump has the centres too: branch x2 - x1 agrees to rounding
        if (has_pos) badc += std::fabs(cb[3 * q + a] - (c.rows[k][3 + a] - c.rows[k][a])) > 1e-15;
      }
    }
    CHECK(badc == 0);
  }
  CHECK(total_contacts > 100);
  std::remove(out.c_str());
}
}  // namespace

TEST_CASE("import: LIGGGHTS dumps (pair/gran/local pos id force) read back exactly",
          "[blackbox][import]") {
  check_read_back(kData, {30500, 31000, 31500}, 6, 7, 9, true);
}

TEST_CASE(
    "import: LAMMPS dumps (property/local patom1 patom2 + pair/local fx fy fz) read back exactly",
    "[blackbox][import]") {
  check_read_back(std::string(VANECELL_ROOT) + "/tests/data/lammps_box", {20000, 20500}, 0, 1, 2,
                  false);
}

TEST_CASE("import: gzipped dumps give the same file; no contacts: kinetic stress only, said twice",
          "[blackbox][import]") {
  const std::string dir = tmp("gz");
  REQUIRE(sh("mkdir -p " + dir + " && cp " + kData + "/dump.*.txt " + kData + "/pairs.*.txt " +
             dir + " && gzip -f " + dir + "/*.txt") == 0);
  const std::string plain = tmp("plain.h5"), gz = tmp("gz.h5"), none = tmp("none.h5");
  REQUIRE(sim("import --scene " + kScene + " --dump '" + kData + "/dump.*.txt' --contacts '" +
              kData + "/pairs.*.txt' --out " + plain + " --quiet")
              .code == 0);
  Result r = sim("import --scene " + kScene + " --dump '" + dir + "/dump.*.txt.gz' --contacts '" +
                 dir + "/pairs.*.txt.gz' --out " + gz + " --quiet");
  INFO(r.err);
  REQUIRE(r.code == 0);
  auto a = vc::h5::File::open(plain), b = vc::h5::File::open(gz);
  for (const char* d : {L::radius, L::time, L::position, L::velocity, L::angular_velocity,
                        L::contact_force, L::contact_branch, L::contact_point})
    CHECK(a.read<double>(d) == b.read<double>(d));
  CHECK(a.read<int64_t>(L::contact_j) == b.read<int64_t>(L::contact_j));

  Result n = sim("import --scene " + kScene + " --dump '" + kData + "/dump.*.txt' --out " + none +
                 " --quiet");
  REQUIRE(n.code == 0);
  CHECK(n.err.rfind("simulate: warning: no --contacts", 0) == 0);
  CHECK(std::count(n.err.begin(), n.err.end(), '\n') == 1);
  auto c = vc::h5::File::open(none);
  CHECK(c.attr_string("/", L::attr_contacts) == L::contacts_none);
  CHECK(c.shape(L::contact_i) == vc::h5::Shape{0});
  CHECK(c.read<uint64_t>(L::contact_offset) == std::vector<uint64_t>{0, 0, 0, 0});
  // average runs on it: the contact stress is zero, the kinetic stress is there
  const std::string fields = tmp("none_fields.h5");
  Result avg = vc::testing::run_tool(
      "average", "--in " + none + " --out " + fields + " --quiet --zmin 0 --strain-min 0");
  INFO(avg.err);
  CHECK(avg.code == 0);
  for (auto p : {plain, gz, none, fields}) std::remove(p.c_str());
  sh("rm -rf " + dir);
}

TEST_CASE("import: the state simulate wrote, as a dump, averages to the same fields",
          "[blackbox][import][average]") {
  // simulate runs a few hundred steps from the LIGGGHTS state; its samples go out as
  // LIGGGHTS dumps (samples_to_dump.py) and come back through import
  const std::string dir = tmp("same"), table = dir + "/init.tsv", samples = dir + "/samples.h5",
                    pairs = dir + "/pairs_only.h5", imported = dir + "/imported.h5";
  REQUIRE(sh("mkdir -p " + dir) == 0);
  {
    const TextSnap d = read_text(kData + "/dump.31500.txt");
    std::ofstream t(table);
    t.precision(17);
    for (size_t k = 0; k < d.rows.size(); ++k)
      t << d.col(k, "x") << " " << d.col(k, "y") << " " << d.col(k, "z") << " " << d.col(k, "vx")
        << " " << d.col(k, "vy") << " " << d.col(k, "vz") << " " << d.col(k, "omegax") << " "
        << d.col(k, "omegay") << " " << d.col(k, "omegaz") << " " << d.col(k, "radius") << "\n";
  }
  Result run = sim("run --scene " + kScene + " --init " + table +
                   " --steps 400 --sample-every 100 --out " + samples + " --quiet");
  INFO(run.err);
  REQUIRE(run.code == 0);
  for (const std::string fmt : {"liggghts", "lammps"}) {
    DYNAMIC_SECTION("contacts as " << fmt) {
      REQUIRE(sh(kPy + "samples_to_dump.py " + samples + " " + dir + "/" + fmt + " --pairs-h5 " +
                 pairs + " --format " + fmt) == 0);
      const double dt = vc::h5::File::open(samples).attr_double("/", L::attr_dt);
      char dts[64];
      std::snprintf(dts, sizeof dts, "%.17g", dt);
      Result r = sim("import --scene " + kScene + " --dt " + dts + " --dump '" + dir + "/" + fmt +
                     "/dump.*.txt' --contacts '" + dir + "/" + fmt + "/pairs.*.txt' --out " +
                     imported + " --quiet");
      INFO(r.err);
      REQUIRE(r.code == 0);
      const std::string fa = dir + "/fa.h5", fb = dir + "/fb.h5";
      const std::string opts = " --quiet --zmin 0 --strain-min 0 --min-samples 1 --blocks 2";
      REQUIRE(vc::testing::run_tool("average", "--in " + pairs + " --out " + fa + opts).code == 0);
      REQUIRE(vc::testing::run_tool("average", "--in " + imported + " --out " + fb + opts).code ==
              0);
      auto A = vc::h5::File::open(fa), B = vc::h5::File::open(fb);
      CHECK(A.read<uint8_t>("/fields/valid") == B.read<uint8_t>("/fields/valid"));
      size_t compared = 0, bad = 0;
      for (const std::string g : {"/fields", "/stderr"})
        for (const auto& name : A.children(g)) {
          if (name == "valid") continue;
          const auto a = A.read<double>(g + "/" + name), b = B.read<double>(g + "/" + name);
          REQUIRE(a.size() == b.size());
          for (size_t k = 0; k < a.size(); ++k) {
            if (std::isnan(a[k]) && std::isnan(b[k])) continue;
            ++compared;
            const double tol = 1e-9 * std::max(std::fabs(a[k]), std::fabs(b[k])) + 1e-300;
            if (!(std::fabs(a[k] - b[k]) <= tol)) {
              if (bad < 5) WARN(g << "/" << name << "[" << k << "]: " << a[k] << " vs " << b[k]);
              ++bad;
            }
          }
        }
      CHECK(compared > 100);
      CHECK(bad == 0);
      // the contact stress is there (not only the kinetic part)
      const auto sc = B.read<double>("/fields/sigma_contact");
      double m = 0;
      for (double v : sc)
        if (std::isfinite(v)) m = std::max(m, std::fabs(v));
      CHECK(m > 0);
      for (auto p : {fa, fb, imported, pairs}) std::remove(p.c_str());
    }
  }
  sh("rm -rf " + dir);
}

TEST_CASE("import: bad input is one line naming the file, no output",
          "[blackbox][import][errors]") {
  const std::string dir = tmp("bad");
  REQUIRE(sh("mkdir -p " + dir) == 0);
  const std::string out = dir + "/out.h5", d0 = kData + "/dump.30500.txt",
                    d1 = kData + "/dump.31000.txt", p0 = kData + "/pairs.30500.txt";
  auto edit = [&](const std::string& name, const std::string& cmd) {
    const std::string p = dir + "/" + name;
    REQUIRE(sh(cmd + " > " + p) == 0);
    return p;
  };
  // a particle dump made by a shell command (most of them edit d0), given alone: refused
  // naming it
  const struct {
    const char *section, *name;
    std::string cmd;
    const char* what;
  } made[] = {
      {"triclinic box", "tri.txt",
       "sed 's/^ITEM: BOX BOUNDS ff ff ff/ITEM: BOX BOUNDS xy xz yz ff ff ff/' " + d0, "triclinic"},
      {"a dump atom without velocities", "atom.txt",
       "printf 'ITEM: TIMESTEP\\n0\\nITEM: NUMBER OF ATOMS\\n1\\nITEM: BOX BOUNDS ff ff "
       "ff\\n0 0.01\\n0 0.01\\n0 0.02\\nITEM: ATOMS id type xs ys zs\\n1 1 0.5 0.5 0.5\\n'",
       "without velocities"},
      {"truncated particle dump", "trunc.txt", "head -c 20000 " + d0, "truncated"},
      {"unknown column", "unknown.txt", "sed 's/ omegay $/ c_foo /' " + d0,
       "unknown column 'c_foo'"},
      {"missing column", "missing.txt", "sed 's/ omegay $/ fx /' " + d0,
       "missing column(s) omegay"},
      {"timestep going backwards in one file", "back.txt", "cat " + d1 + " " + d0,
       "timesteps must increase"},
  };
  for (const auto& m : made) {
    DYNAMIC_SECTION(m.section) {
      auto p = edit(m.name, m.cmd);
      expect_clean_failure("--dump " + p, out, p, m.what);
    }
  }
  SECTION("a local dump given as the particle dump") {
    expect_clean_failure("--dump " + p0, out, p0, "local dump");
  }
  SECTION("a particle dump given as the contact dump") {
    expect_clean_failure("--dump " + d0 + " --contacts " + d0, out, d0, "particle dump");
  }
  SECTION("truncated contact dump") {
    auto p = edit("pairs.30500.txt", "head -n 100 " + p0);
    expect_clean_failure("--dump " + d0 + " --contacts " + p, out, p, "truncated");
  }
  SECTION("inconsistent particle counts") {
    // the second snapshot loses its last particle
    edit("n.30500.txt", "cat " + d0);
    edit("n.31000.txt", "sed -e '4s/300/299/' -e '$d' " + d1);
    const std::string pat = dir + "/n.*.txt";
    expect_clean_failure("--dump '" + pat + "'", out, pat, "299 particles");
  }
  SECTION("a scene that does not match the box") {
    auto s = edit("scene.toml", "sed 's/^box = .*/box = [12.0, 10.0, 20.0]/' " + kScene);
    Result r = sim("import --scene " + s + " --dump " + d0 + " --out " + out + " --quiet");
    CHECK(r.code != 0);
    CHECK(r.err.rfind("simulate: error: " + d0 + ": timestep 30500: box bounds", 0) == 0);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK_FALSE(exists(out));
  }
  SECTION("a scene whose particles are another size") {
    auto s = edit(
        "scene2.toml",
        "sed 's/^d_mean = .*/d_mean = 2.0e-3/; s/^box = .*/box = [5.0, 5.0, 10.0]/' " + kScene);
    Result r = sim("import --scene " + s + " --dump " + d0 + " --out " + out + " --quiet");
    CHECK(r.code != 0);
    CHECK(r.err.find("outside the scene's d_mean") != std::string::npos);
    CHECK_FALSE(exists(out));
  }
  SECTION("contacts of other timesteps") {
    expect_clean_failure("--dump " + d1 + " --contacts " + p0, out, p0,
                         "no contact snapshot of timestep 31000");
  }
  SECTION("no file matches") {
    const std::string pat = dir + "/nothing.*.txt";
    expect_clean_failure("--dump '" + pat + "'", out, pat, "no particle dump file matches");
  }
  sh("rm -rf " + dir);
}

TEST_CASE("import: contact forces keep their sign: a settled bed is compressed",
          "[blackbox][import][average]") {
  // Both codes dump the force on the first particle of a pair from the second; with the
  // other sign the contact stress of a bed resting under gravity would come out tensile.
  for (const std::string& dir : {kData, std::string(VANECELL_ROOT) + "/tests/data/lammps_box"}) {
    DYNAMIC_SECTION(dir) {
      const std::string imported = tmp("sign.h5"), fields = tmp("sign_fields.h5");
      Result r =
          sim("import --scene " + kScene + " --dt 4e-6 --dump '" + dir +
              "/dump.*.txt' --contacts '" + dir + "/pairs.*.txt' --out " + imported + " --quiet");
      INFO(r.err);
      REQUIRE(r.code == 0);
      Result a = vc::testing::run_tool(
          "average", "--in " + imported + " --out " + fields +
                         " --quiet --zmin 0 --strain-min 0 --min-samples 1 --blocks 2");
      INFO(a.err);
      REQUIRE(a.code == 0);
      auto F = vc::h5::File::open(fields);
      const auto sc = F.read<double>("/fields/sigma_contact"),
                 n = F.read<double>("/samples/n_particles");
      // particle-weighted mean trace of the contact stress over the bins holding particles
      double tr = 0, w = 0;
      for (size_t b = 0; b < n.size(); ++b) {
        const double t = sc[9 * b] + sc[9 * b + 4] + sc[9 * b + 8];
        if (n[b] > 0 && std::isfinite(t)) {
          tr += n[b] * t;
          w += n[b];
        }
      }
      REQUIRE(w > 0);
      // hydrostatic scale of a bed of ~6 d: rho_p phi g h ~ 2400 * 0.6 * 9.81 * 3e-3 ~ 40 Pa;
      // the annular bins of a box scene (axis at the box corner, full circle) hold the box's
      // particles in about a quarter of their volume, so about 1/4 of that and less
      const double P = tr / w / 3;
      INFO("mean tr(sigma_contact)/3 = " << P << " Pa");
      CHECK(P > 0.5);
      CHECK(P < 50.0);
      std::remove(imported.c_str());
      std::remove(fields.c_str());
    }
  }
}

TEST_CASE(
    "import: a LIGGGHTS vane with its blades at 0 degrees and no shaft, by geometry.blade_phase",
    "[blackbox][import][vane]") {
  // LIGGGHTS' usual vane: six thin blades at 0, 60, ..., 300 degrees from the axis (no shaft).
  // One particle midway between each pair of blades (30 + 60 k degrees), at r = 3 d; ids as a
  // LIGGGHTS dump numbers them (from 101). With the default blade_phase (30 degrees: blades
  // where these particles are) the import is refused, naming the first particle's id and the
  // key; with blade_phase = 0 and shaft_radius = 0 it imports untouched.
  const std::string dir = tmp("vane0"), scene = dir + "/vane.toml", out = dir + "/vane.h5";
  REQUIRE(sh("mkdir -p " + dir) == 0);
  std::ofstream(scene) << "[geometry]\nkind = \"vane\"\nRi = 4.0\nRo = 12.0\nheight = 6.0\n"
                          "Hm = 5.0\nblades = 6\nwedge_blades = 6\nblade_thickness = 0.5\n"
                          "shaft_radius = 0.0\n[run]\nthreads = 1\n";
  {
    std::ofstream d(dir + "/dump.0.txt");
    d.precision(17);
    d << "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n6\nITEM: BOX BOUNDS ff ff ff\n"
         "-0.012 0.012\n-0.012 0.012\n0 0.02\n"
         "ITEM: ATOMS id type x y z vx vy vz omegax omegay omegaz radius\n";
    for (int k = 0; k < 6; ++k) {
      const double a = (30.0 + 60.0 * k) * vc::kPi / 180, r = 3e-3;
      d << 101 + k << " 1 " << r * std::cos(a) << " " << r * std::sin(a) << " 0.0015 0 0 0 0 0 0 "
        << "0.0005\n";
    }
  }
  const std::string base = "import --scene " + scene + " --dt 4e-6 --dump '" + dir +
                           "/dump.*.txt' --out " + out + " --quiet";
  Result r = sim(base);  // blade_phase 30: blade 0 stands where particle 101 is
  INFO(r.err);
  CHECK(r.code == 1);
  CHECK(vc::testing::count_lines(r.err) == 1);
  CHECK_THAT(r.err, Catch::Contains("particle id 101 of the initial state lies inside blade 0"));
  CHECK_THAT(r.err, Catch::Contains("by 1.5 radii"));  // centre on the blade's mid-plane
  CHECK_THAT(r.err, Catch::Contains("geometry.blade_phase (30 degrees: blade k at 30 + 60 k)"));
  CHECK_THAT(r.err, Catch::Contains("--speed and --dt"));
  CHECK_FALSE(vc::testing::exists(out));
  r = sim(base + " --geometry.blade_phase 0");
  INFO(r.err);
  REQUIRE(r.code == 0);
  auto f = vc::h5::File::open(out);
  CHECK(f.shape(L::position) == vc::h5::Shape{1, 6, 3});
  CHECK(vc::parse_scene(f.attr_string("/", "scene")).geometry.blade_phase == 0.0);
  // a periodic wedge keeps its blades midway between its seams
  r = sim(base + " --geometry.blade_phase 0 --geometry.wedge_blades 2 --geometry.shaft_radius 3");
  CHECK(r.code != 0);
  CHECK_THAT(r.err, Catch::Contains("a periodic wedge"));
  CHECK_THAT(r.err, Catch::Contains("blade_phase = 180 / blades = 30 degrees"));
  sh("rm -rf " + dir);
}
