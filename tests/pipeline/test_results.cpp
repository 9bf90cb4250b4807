// Committed results of long studies (data/results/<scene>/, `make campaign`): every one was made
// from the scene file of this repository, `make figures RESULTS=...` draws from them without
// running a simulation, and results that are missing, of another scene or of an older fields
// schema are refused with one line naming the file before anything is drawn.
#include <dirent.h>
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/tool_run.hpp"

using vc::testing::Result;

namespace {
const std::string kRoot = VANECELL_ROOT;
std::string tmp(const std::string& name) { return vc::testing::tmp_path("results", name); }

std::vector<std::string> entries(const std::string& dir) {
  std::vector<std::string> out;
  if (DIR* d = opendir(dir.c_str())) {
    while (dirent* e = readdir(d))
      if (e->d_name[0] != '.') out.push_back(e->d_name);
    closedir(d);
  }
  return out;
}

Result check(const std::string& results, const std::string& scene, const std::string& set = "",
             const std::string& strain = "") {
  return vc::testing::run_command(
      "cd " + kRoot + " && /usr/bin/python3 scripts/results.py check --results " + results +
      " --scene " + scene + " --simulate " + VANECELL_BIN_DIR + "/simulate" +
      (set.empty() ? "" : " --set " + set) + (strain.empty() ? "" : " --strain " + strain));
}
// The paper wedge runs at twice the default time step (docs/results.md "The time step");
// runs kept from before it did, at the default step, are checked with it
const char* const kDefaultDtSet = "run.dt_fraction=0.2";
// The dense variant (Figs. 6, 7, 9): speeds sampled over a tip strain of 100; the first such
// run, at the default time step from another pack, is kept in strain100/dt0.2/ as a comparison
const char* const kDense = "strain100";
const char* const kDenseStrain = "100";
const char* const kDenseFirst = "strain100/dt0.2";
// Replicas of the previous set's V = 0.04 and 0.01 from a second pack (pack B, the present
// set's), at the default time step
const char* const kReplica = "replica";
// The set this campaign replaced (the other half of each replica pair): its speeds at the
// default time step, and the two slowest at twice it
const char* const kPrevious = "previous";
const char* const kPreviousLargeDt = "previous/dt0.4";
// Fig. B.1's variant of a study: the scene with a ten times stiffer material at the default
// time step (figures/rules.mk)
const char* const kStiff = "young2e8";
const char* const kStiffSet = "material.young=2e8 run.dt_fraction=0.2";

// The tab-separated columns of one line of a script's or tool's table.
std::vector<std::string> columns(const std::string& line) {
  std::vector<std::string> c;
  std::istringstream ls(line);
  for (std::string x; std::getline(ls, x, '\t');) c.push_back(x);
  return c;
}
// The columns of the first line of `text` that starts with `key` (empty: none).
std::vector<std::string> tsv_row(const std::string& text, const std::string& key) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (line.rfind(key, 0) == 0) return columns(line);
  return {};
}

// A fields file that carries only what the check reads: schema, writer and the scene (the
// resolved TOML of `scene_file` with `edit` applied to it by sed).
void fake_fields(const std::string& path, const std::string& scene_file, const std::string& schema,
                 const std::string& edit = "") {
  const std::string toml = tmp("scene.toml");
  Result r = vc::testing::run_command(std::string(VANECELL_BIN_DIR) + "/simulate scene --scene " +
                                      kRoot + "/" + scene_file);
  REQUIRE(r.code == 0);
  vc::testing::write_file(toml, r.out);
  if (!edit.empty()) REQUIRE(std::system(("sed -i '" + edit + "' " + toml).c_str()) == 0);
  const std::string py =
      "import h5py,sys; f=h5py.File(sys.argv[1],'w'); f.attrs['schema']=sys.argv[2]; "
      "f.attrs['writer']='average test'; f.attrs['scene']=open(sys.argv[3]).read()";
  REQUIRE(std::system(("mkdir -p $(dirname " + path + ") && /usr/bin/python3 -c \"" + py + "\" " +
                       path + " " + schema + " " + toml)
                          .c_str()) == 0);
}

// `make figures` from results: refused with one line naming `what`, nothing drawn.
void require_refused(const std::string& results, const std::string& what) {
  const std::string out = tmp("out");
  Result r = vc::testing::run_command(
      "make -C " + kRoot + " --no-print-directory figures SCENE=paper-wedge RESULTS=" + results +
      " OUT_DIR=" + out);
  INFO(r.err);
  CHECK(r.code != 0);
  CHECK(vc::testing::lines_with(r.err, "results: error: ") == 1);
  CHECK(r.err.find(what) != std::string::npos);
  CHECK(!vc::testing::exists(out + "/paper-wedge-results/figures/fig5.png"));
  CHECK(r.out.find("figures.py") == std::string::npos);
  std::system(("rm -rf " + out).c_str());
}
}  // namespace

TEST_CASE("every committed result was made from this repository's scene file", "[results]") {
  const std::string base = kRoot + "/data/results";
  for (const auto& scene : entries(base)) {
    // (the shear boxes' local rheology is a study of many scenes, checked by its own test:
    // tests/pipeline/test_shear_rheology.cpp)
    if (scene == "local") continue;
    INFO("data/results/" << scene);
    const std::string scene_file = "data/scenes/" + scene + ".toml";
    REQUIRE(vc::testing::exists(kRoot + "/" + scene_file));
    const Result r = check(base + "/" + scene, scene_file);
    INFO(r.err);
    CHECK(r.code == 0);
    CHECK(!r.out.empty());  // the speeds found
    // each variant kept beside the speeds, checked against what it changes
    struct Variant {
      const char *folder, *set, *strain;
    };
    for (const Variant& w :
         {Variant{kStiff, kStiffSet, ""}, Variant{kDense, "", kDenseStrain},
          Variant{kDenseFirst, kDefaultDtSet, kDenseStrain}, Variant{kReplica, kDefaultDtSet, ""},
          Variant{kPrevious, kDefaultDtSet, ""}, Variant{kPreviousLargeDt, "", ""}}) {
      const std::string dir = base + "/" + scene + "/" + w.folder;
      if (!vc::testing::exists(dir)) continue;
      INFO(dir);
      const Result v = check(dir, scene_file, w.set, w.strain);
      INFO(v.err);
      CHECK(v.code == 0);
      CHECK(!v.out.empty());
    }
  }
}

TEST_CASE("make figures from committed results runs no simulation", "[results]") {
  const std::string results = kRoot + "/data/results/paper-wedge";
  if (entries(results).empty()) {
    WARN("no committed results of the paper wedge yet");
    return;
  }
  Result r = vc::testing::run_command(
      "make -C " + kRoot + " --no-print-directory -n figures SCENE=paper-wedge RESULTS=" + results +
      " OUT_DIR=" + tmp("out"));
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  CHECK(r.out.find("figures.py") != std::string::npos);  // it would draw
  CHECK(r.out.find("bin/fit") != std::string::npos);     // and fit
  CHECK(r.out.find("bin/simulate run") == std::string::npos);
  CHECK(r.out.find("bin/simulate pack") == std::string::npos);
  CHECK(r.out.find("bin/average") == std::string::npos);
  // every speed of the set is copied from its folder, the slowest too
  CHECK(r.out.find("cp " + results + "/V0.0005/fields.h5") != std::string::npos);
  // Fig. B.1 is drawn where the stiff variant was kept, after its own check
  if (vc::testing::exists(results + "/" + kStiff)) {
    CHECK(r.out.find("figures.py figB1") != std::string::npos);
    CHECK(r.out.find(std::string("--set ") + kStiffSet) != std::string::npos);
  }
  // Figs. 6, 7 and 9 draw the dense variant where it was kept, after its check of the strain
  if (vc::testing::exists(results + "/" + kDense)) {
    CHECK(r.out.find(std::string("--strain ") + kDenseStrain) != std::string::npos);
    for (const char* fig : {"fig6", "fig7", "fig9"})
      CHECK(r.out.find(std::string("figures.py ") + fig) != std::string::npos);
    CHECK(r.out.find(std::string("--variant ") + tmp("out") + "/paper-wedge-results/" + kDense) !=
          std::string::npos);
  }
  std::system(("rm -rf " + tmp("out")).c_str());
}

TEST_CASE("results that are missing, of another scene or of an older schema are refused",
          "[results]") {
  // a folder without results
  const std::string empty = tmp("empty");
  REQUIRE(std::system(("mkdir -p " + empty).c_str()) == 0);
  require_refused(empty, "no results");
  require_refused(tmp("nowhere"), "no such folder");
  // results of another scene (the small cell's), and of the same scene with another material
  const std::string other = tmp("other");
  fake_fields(other + "/V0.04/fields.h5", "data/scenes/small.toml", "vanecell.fields/2");
  require_refused(other, "results of another scene");
  require_refused(other, other + "/V0.04/fields.h5");
  const std::string soft = tmp("soft");
  fake_fields(soft + "/V0.04/fields.h5", "data/scenes/paper-wedge.toml", "vanecell.fields/2",
              "s/^young = .*/young = 2e6/");
  require_refused(soft, "material.young");
  // a fields file of the first schema
  const std::string old = tmp("old");
  fake_fields(old + "/V0.04/fields.h5", "data/scenes/paper-wedge.toml", "vanecell.fields/1");
  require_refused(old, "fields schema 'vanecell.fields/1'");
  // the same file with the current schema passes the check (the refusals above are about
  // what they name, not about the fake file)
  const std::string good = tmp("good");
  fake_fields(good + "/V0.04/fields.h5", "data/scenes/paper-wedge.toml", "vanecell.fields/2");
  const Result r = check(good, "data/scenes/paper-wedge.toml");
  INFO(r.err);
  CHECK(r.code == 0);
  CHECK(r.out == "0.04\n");
  // a stiff variant is checked against the scene with the stiffer material at the default step:
  // the real material is refused naming the key, the stiffer one passes
  const Result vs = check(good, "data/scenes/paper-wedge.toml", kStiffSet);
  CHECK(vs.code != 0);
  CHECK(vc::testing::lines_with(vs.err, "results: error: ") == 1);
  CHECK(vs.err.find("material.young") != std::string::npos);
  const std::string stiff = tmp("stiff");
  fake_fields(stiff + "/V0.04/fields.h5", "data/scenes/paper-wedge.toml", "vanecell.fields/2",
              "s/^young = .*/young = 200000000/;"
              "s/^dt_fraction = .*/dt_fraction = 0.20000000000000001/");
  const Result vg = check(stiff, "data/scenes/paper-wedge.toml", kStiffSet);
  INFO(vg.err);
  CHECK(vg.code == 0);
  CHECK(vg.out == "0.04\n");
  // a dense variant must have been sampled over the strain it claims: a run of strain 10
  // (run.h5 strain_requested) is refused naming its file, one of strain 100 passes
  auto fake_run = [](const std::string& path, const char* strain) {
    REQUIRE(
        std::system(("/usr/bin/python3 -c \"import h5py,sys; "
                     "h5py.File(sys.argv[1],'w').attrs['strain_requested']=float(sys.argv[2])\" " +
                     path + " " + strain)
                        .c_str()) == 0);
  };
  fake_run(good + "/V0.04/run.h5", "10");
  const Result ds = check(good, "data/scenes/paper-wedge.toml", "", kDenseStrain);
  CHECK(ds.code != 0);
  CHECK(vc::testing::lines_with(ds.err, "results: error: ") == 1);
  CHECK(ds.err.find(good + "/V0.04/run.h5") != std::string::npos);
  fake_run(good + "/V0.04/run.h5", kDenseStrain);
  const Result dg = check(good, "data/scenes/paper-wedge.toml", "", kDenseStrain);
  INFO(dg.err);
  CHECK(dg.code == 0);
  // a stiff run at the scene's time step is refused naming it (the stiff variant keeps the
  // default step)
  const std::string stiff04 = tmp("stiff04");
  fake_fields(stiff04 + "/V0.04/fields.h5", "data/scenes/paper-wedge.toml", "vanecell.fields/2",
              "s/^young = .*/young = 200000000/");
  const Result vd = check(stiff04, "data/scenes/paper-wedge.toml", kStiffSet);
  CHECK(vd.code != 0);
  CHECK(vd.err.find("run.dt_fraction") != std::string::npos);
  std::system(("rm -rf " + stiff04).c_str());
  // a speed run at another time step than the scene's is refused naming the key
  fake_fields(good + "/V0.001/fields.h5", "data/scenes/paper-wedge.toml", "vanecell.fields/2",
              "s/^dt_fraction = .*/dt_fraction = 0.20000000000000001/");
  require_refused(good, "run.dt_fraction");
  std::system(("rm -rf " + empty + " " + other + " " + soft + " " + old + " " + good + " " + stiff)
                  .c_str());
}

TEST_CASE("the mu(I) subset diagnostic reproduces fit on the committed results", "[results]") {
  // scripts/mu_i_subsets.py backs the explanation of our mu(I) against the paper's
  // (docs/results.md, "Why our mu(I) differs from the paper's"):
  // its first row must be fit's own mu(I) from the same files, and its rebuilt validity at
  // the scene's strain threshold must be the stored one (the script refuses otherwise).
  const std::string dir = kRoot + "/data/results/paper-wedge", tsv = tmp("closures.tsv");
  std::string fields;
  for (const auto& v : entries(dir))
    if (v[0] == 'V') fields += " " + dir + "/" + v + "/fields.h5";
  REQUIRE(!fields.empty());
  Result f =
      vc::testing::run_command(std::string(VANECELL_BIN_DIR) + "/fit --skip-failed --fields" +
                               fields + " --out " + tmp("closures.h5") + " --tsv " + tsv);
  INFO(f.err);
  REQUIRE(f.code == 0);
  Result d = vc::testing::run_command("/usr/bin/python3 " + kRoot +
                                      "/scripts/mu_i_subsets.py --strain-min 10 --results " + dir);
  INFO(d.err);
  REQUIRE(d.code == 0);
  auto value = [](const std::string& text, const std::string& key, int col) {
    const std::vector<std::string> c = tsv_row(text, key);
    if (c.empty()) FAIL("no row " << key);
    return std::stod(c.at(col));
  };
  std::ifstream in(tsv);
  const std::string cl((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string all = "all tip-layer points";
  // columns: n 1, mu_s 4, dmu 6, I0 8 (diagnostic); value 2, n 4 (closures.tsv)
  CHECK(value(d.out, all, 1) == value(cl, "mu_I\tmu_s\t", 4));
  CHECK(value(d.out, all, 4) == Approx(value(cl, "mu_I\tmu_s\t", 2)).margin(1e-3));
  CHECK(value(d.out, all, 6) == Approx(value(cl, "mu_I\tdmu\t", 2)).margin(1e-3));
  CHECK(value(d.out, all, 8) == Approx(value(cl, "mu_I\tI0\t", 2)).margin(1e-3));
  // the rebuilt mask at the stored threshold is the stored mask: the same points
  CHECK(value(d.out, "strain > 10: all", 1) == value(d.out, all, 1));
}

namespace {
// closures.tsv as rows: "fit<TAB>parameter" -> the rest of the line; "# failed" rows by name
std::map<std::string, std::vector<std::string>> tsv_rows(const std::string& text) {
  std::map<std::string, std::vector<std::string>> rows;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    const std::vector<std::string> c = columns(line);
    if (c.size() < 2 || (line[0] == '#' && c[0] != "# failed")) continue;
    rows[c[0] + "\t" + c[1]] = c[0] == "# failed"
                                   ? std::vector<std::string>{}
                                   : std::vector<std::string>(c.begin() + 2, c.end());
  }
  return rows;
}
bool same_number(const std::string& a, const std::string& b) {
  if (a.empty() || b.empty()) return a == b;
  const double x = std::stod(a), y = std::stod(b);
  return std::abs(x - y) <= 1e-6 * std::max(std::abs(x), std::abs(y)) + 1e-300;
}
}  // namespace

TEST_CASE("the committed closures and profiles are what fit and solve_profile give today",
          "[results]") {
  // Each committed set's closures.{h5,tsv} and V<speed>/profile.h5 were written by
  // `scripts/results.py closures` (`make campaign-closures`). Made again from the committed
  // fields by today's tools, every fitted value, standard error and point count must agree.
  // The tolerance, 1e-6 relative, is far above what another compiler's rounding moves in a
  // Levenberg-Marquardt optimum converged to a step of 1e-12 relative (common/nls.cpp) and far
  // below what any change of a fit's points, weights or law moves.
  struct Set {
    const char *folder, *strain;
  };
  const std::string base = kRoot + "/data/results/paper-wedge";
  int sets = 0;
  for (const Set& s : {Set{"", ""}, Set{kDense, kDenseStrain}}) {
    const std::string dir = base + (*s.folder ? std::string("/") + s.folder : "");
    if (!vc::testing::exists(dir + "/closures.tsv")) continue;
    ++sets;
    INFO(dir);
    const std::string copy = tmp(std::string("closures_") + (*s.folder ? s.folder : "main"));
    REQUIRE(std::system(("rm -rf " + copy + " && cp -r " + dir + " " + copy).c_str()) == 0);
    const Result r = vc::testing::run_command(
        "cd " + kRoot + " && /usr/bin/python3 scripts/results.py closures --results " + copy +
        " --scene data/scenes/paper-wedge.toml --simulate " + VANECELL_BIN_DIR +
        "/simulate --fit " + VANECELL_BIN_DIR + "/fit --solve-profile " + VANECELL_BIN_DIR +
        "/solve_profile" + (*s.strain ? std::string(" --strain ") + s.strain : ""));
    INFO(r.err);
    REQUIRE(r.code == 0);
    const auto want = tsv_rows(vc::testing::slurp(dir + "/closures.tsv"));
    const auto got = tsv_rows(vc::testing::slurp(copy + "/closures.tsv"));
    CHECK(want.size() > 20);
    CHECK(got.size() == want.size());
    for (const auto& [key, w] : want) {
      INFO(key);
      const auto g = got.find(key);
      REQUIRE(g != got.end());
      REQUIRE(g->second.size() == w.size());
      for (size_t i = 0; i < w.size(); ++i) CHECK(same_number(g->second[i], w[i]));
    }
    // the profiles of Eq. 45, grid and solution, beside every speed's fields of the set
    const Result p = vc::testing::run_command(
        "cd " + dir + " && for v in V*/" +
        "; do f=$v/profile.h5; [ -f $f ] || echo \"missing: $f\"; "
        "for d in r T T_dem T_at_dem; do h5diff -p 1e-6 $f " +
        copy + "/$f /$d >/dev/null 2>&1 || echo \"differs: $f /$d\"; done; done");
    INFO(p.out << p.err);
    CHECK(p.code == 0);
    CHECK(p.out.empty());
    std::system(("rm -rf " + copy).c_str());
  }
  CHECK(sets >= 1);
}

TEST_CASE("compare_runs reproduces the documented comparison of two runs", "[results]") {
  // docs/results.md, "The time step": the two V = 0.04 runs at the default time step (two
  // packs, windows of tip strain 10 and 100; the first of the previous set) differ in phi by
  // mean z -0.49, rms z 3.60 over the 70 bins of the band (Ri < r < Ri + 14 d, z = 10-30 d)
  const std::string dir = kRoot + "/data/results/paper-wedge";
  const std::string a = dir + "/strain100/dt0.2/V0.04/fields.h5",
                    b = dir + "/previous/V0.04/fields.h5";
  if (!vc::testing::exists(a) || !vc::testing::exists(b)) {
    WARN("no committed first long-window run");
    return;
  }
  const std::string py = "/usr/bin/python3 " + kRoot + "/scripts/compare_runs.py";
  Result r = vc::testing::run_command(py + " --a " + a + " --b " + b);
  INFO(r.err);
  REQUIRE(r.code == 0);
  const auto phi = tsv_row(r.out, "phi\tblock");
  REQUIRE(phi.size() >= 5);
  CHECK(std::stoi(phi[2]) == 70);
  CHECK(std::stod(phi[3]) == Approx(-0.49).margin(0.006));
  CHECK(std::stod(phi[4]) == Approx(3.60).margin(0.006));
  // a run against itself: no difference anywhere
  Result s = vc::testing::run_command(py + " --a " + b + " --b " + b);
  REQUIRE(s.code == 0);
  CHECK(std::stod(tsv_row(s.out, "mu\tblock").at(4)) == 0.0);
  // with a replica of A the scatter is added: phi's z shrinks towards 1
  Result w = vc::testing::run_command(py + " --a " + a + " --b " + b + " --replica " + dir +
                                      "/strain100/V0.04/fields.h5");
  INFO(w.err);
  REQUIRE(w.code == 0);
  const auto ws = tsv_row(w.out, "phi\twith scatter");
  REQUIRE(ws.size() >= 5);
  CHECK(std::stod(ws[4]) < std::stod(phi[4]));
  // refused with one line: a file that is not a fields file
  Result bad = vc::testing::run_command(py + " --a " + dir + "/V0.04/run.h5 --b " + b);
  CHECK(bad.code == 1);
  CHECK(vc::testing::lines_with(bad.err, "compare_runs: error: ") == 1);
  CHECK(bad.err.find("run.h5") != std::string::npos);
}

TEST_CASE("replica_scatter on the two long-window runs at V = 0.04", "[results]") {
  // Two packs, one speed: the T of the dense bins scatters about as its block errors say
  // (k 1-2), while phi in the creeping bed differs by many block errors (its frozen
  // structure is one sample per pack: docs/results.md, "The dense closures from windows ten
  // times longer"). A block error that described phi's run-to-run scatter would give k ~ 1.
  const std::string dir = kRoot + "/data/results/paper-wedge/strain100";
  const std::string a = dir + "/V0.04/fields.h5", b = dir + "/dt0.2/V0.04/fields.h5";
  if (!vc::testing::exists(a) || !vc::testing::exists(b)) {
    WARN("no pair of committed long-window runs");
    return;
  }
  const std::string py = "/usr/bin/python3 " + kRoot + "/scripts/replica_scatter.py --fit " +
                         VANECELL_BIN_DIR + "/fit";
  Result r = vc::testing::run_command(py + " --pair " + a + " " + b);
  INFO(r.err);
  REQUIRE(r.code == 0);
  const auto T = tsv_row(r.out, "T, phi > 0.59"), phi = tsv_row(r.out, "phi, phi > 0.59");
  REQUIRE(T.size() == 4);
  REQUIRE(phi.size() == 4);
  CHECK(std::stoi(T[1]) > 100);
  CHECK(std::stod(T[3]) < 2.0);
  CHECK(std::stod(phi[3]) > 5.0);
  Result bad = vc::testing::run_command(py + " --pair " + a + " /nowhere.h5");
  CHECK(bad.code == 1);
  CHECK(vc::testing::lines_with(bad.err, "replica_scatter: error: ") == 1);
}

TEST_CASE("compare_closures compares two fits row by row", "[results]") {
  // the committed main set against itself: every fitted parameter with an error compared,
  // z = 0 everywhere; against the dense set, the global laws they share are compared
  const std::string dir = kRoot + "/data/results/paper-wedge";
  const std::string py = "/usr/bin/python3 " + kRoot + "/scripts/compare_closures.py";
  Result r =
      vc::testing::run_command(py + " --a " + dir + "/closures.tsv --b " + dir + "/closures.tsv");
  INFO(r.err);
  REQUIRE(r.code == 0);
  const auto mu_s = tsv_row(r.out, "mu_I\tmu_s\t");
  REQUIRE(mu_s.size() == 7);
  CHECK(std::stod(mu_s[6]) == 0.0);
  const auto summary = tsv_row(r.out, "# mu_I\t");
  REQUIRE(summary.size() == 4);
  CHECK(std::stoi(summary[1]) >= 3);
  CHECK(std::stod(summary[2]) == 0.0);
  Result d = vc::testing::run_command(py + " --a " + dir + "/closures.tsv --b " + dir +
                                      "/strain100/closures.tsv --rows viscosity");
  INFO(d.err);
  REQUIRE(d.code == 0);
  CHECK(tsv_row(d.out, "viscosity\tb\t").size() == 7);
  CHECK(tsv_row(d.out, "mu_I\t").empty());  // only the rows asked for
  // refused with one line: a missing file
  Result bad = vc::testing::run_command(py + " --a " + dir + "/closures.tsv --b /nowhere.tsv");
  CHECK(bad.code == 1);
  CHECK(vc::testing::lines_with(bad.err, "compare_closures: error: ") == 1);
  CHECK(bad.err.find("/nowhere.tsv") != std::string::npos);
}

TEST_CASE("the campaign and the one it replaced give the same global laws", "[results]") {
  // Two campaigns of seven speeds from different packs (and, for five speeds, time steps):
  // mu(I), D_T, one L~ over all speeds and the viscosity exponent are each one fit over
  // every speed, so they must agree within their combined errors (|z| < 2, as two
  // independent estimates do 19 times in 20); previous/closures_compared.tsv is what the
  // script gives today. (The T-scaling exponent from 6-8 points is not held to it.)
  const std::string dir = kRoot + "/data/results/paper-wedge";
  const std::string prev = dir + "/" + kPrevious;
  if (!vc::testing::exists(prev + "/closures.tsv")) {
    WARN("no previous set kept");
    return;
  }
  Result r =
      vc::testing::run_command("/usr/bin/python3 " + kRoot + "/scripts/compare_closures.py --a " +
                               dir + "/closures.tsv --b " + prev + "/closures.tsv");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK(r.out == vc::testing::slurp(prev + "/closures_compared.tsv"));
  for (const char* key : {"mu_I\tmu_s\t", "mu_I\tdmu\t", "mu_I\tI0\t", "diffusion\tDT\t",
                          "temperature\tL_tilde\t", "viscosity\tb\t"}) {
    INFO(key);
    const auto row = tsv_row(r.out, key);
    REQUIRE(row.size() == 7);
    CHECK(std::abs(std::stod(row[6])) < 2.0);
  }
}

TEST_CASE("the campaign against the one it replaced: seven replica pairs", "[results]") {
  // Each speed of the set against the previous set's (other packs for six of the seven, the
  // default time step for five): the inputs of mu(I) and of the dense laws scatter about as
  // their block errors say, phi in the creeping bed by many block errors (its frozen
  // structure is one sample per pack); previous/scatter.tsv is what the script gives today.
  const std::string dir = kRoot + "/data/results/paper-wedge";
  if (!vc::testing::exists(dir + "/" + kPrevious + "/scatter.tsv")) {
    WARN("no previous set kept");
    return;
  }
  // (the pairs in order of speed, fastest first, as previous/scatter.tsv was made)
  std::vector<std::pair<double, std::string>> found;
  for (const std::string sub : {kPrevious, kPreviousLargeDt})
    for (const auto& v : entries(dir + "/" + sub))
      if (v[0] == 'V')
        found.emplace_back(std::stod(v.substr(1)), " --pair " + dir + "/" + v + "/fields.h5 " +
                                                       dir + "/" + sub + "/" + v + "/fields.h5");
  std::sort(found.begin(), found.end(), [](const auto& x, const auto& y) { return x > y; });
  CHECK(found.size() == 7);
  std::string pairs;
  for (const auto& f : found) pairs += f.second;
  Result r =
      vc::testing::run_command("/usr/bin/python3 " + kRoot + "/scripts/replica_scatter.py --fit " +
                               VANECELL_BIN_DIR + "/fit" + pairs);
  INFO(r.err);
  REQUIRE(r.code == 0);
  const auto mu = tsv_row(r.out, "mu, tip layer"), T = tsv_row(r.out, "T, phi > 0.59"),
             phi = tsv_row(r.out, "phi, phi > 0.59");
  REQUIRE(mu.size() == 4);
  REQUIRE(T.size() == 4);
  REQUIRE(phi.size() == 4);
  CHECK(std::stoi(mu[1]) > 60);
  CHECK(std::stod(mu[3]) < 2.0);
  CHECK(std::stod(T[3]) < 2.0);
  CHECK(std::stod(phi[3]) > 5.0);
  const std::string kept = vc::testing::slurp(dir + "/" + kPrevious + "/scatter.tsv");
  for (const char* family : {"mu, tip layer", "T, phi > 0.59", "stress A/Ri^2", "L~"}) {
    INFO(family);
    CHECK(tsv_row(kept, family) == tsv_row(r.out, family));
  }
}
