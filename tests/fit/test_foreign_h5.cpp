// Fields and closures files written by other programs (docs/DESIGN.md "Files written by
// others"): synthetic fields files rewritten by h5py in each string, attribute and number
// form give fit the closures of the originals, and solve_profile the same profile from the
// rewritten fields and closures.
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "synthetic.hpp"
#include "tests/support/tool_run.hpp"

namespace {

const std::string kRewrite =
    "/usr/bin/python3 " + std::string(VANECELL_ROOT) + "/tests/support/h5py_rewrite.py ";
// depth 24 d of the synthetic 39 d bed: the row at z = 15 d exactly (the default 25 d lies
// half-way between two rows, where float32 rounding of z alone decides which is taken)
const std::string kDepth = " --depth 24";
std::string tmpname(const std::string& stem) { return vc::testing::tmp_path("fitfor", stem); }

// fit\tparameter -> value, from a closures TSV
std::map<std::string, double> tsv_values(const std::string& path) {
  std::map<std::string, double> m;
  std::ifstream f(path);
  for (std::string line; std::getline(f, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> c;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, '\t');) c.push_back(x);
    if (c.size() >= 3) m[c[0] + " " + c[1]] = std::strtod(c[2].c_str(), nullptr);
  }
  return m;
}

// r_over_d -> T of a profile TSV (solver nodes and DEM rows)
std::vector<double> profile_column(const std::string& path) {
  std::vector<double> v;
  std::ifstream f(path);
  for (std::string line; std::getline(f, line);) {
    if (line.empty() || line[0] == '#' || line[0] == 'r') continue;
    std::stringstream ss(line);
    double r = 0, T = 0;
    ss >> r >> T;
    v.push_back(T);
  }
  return v;
}

void compare(const std::map<std::string, double>& a, const std::map<std::string, double>& b,
             double rel) {
  CHECK(a.size() == b.size());
  size_t bad = 0;
  for (const auto& [k, v] : a) {
    auto it = b.find(k);
    if (it == b.end()) {
      ++bad;
      continue;
    }
    if (std::isnan(v) && std::isnan(it->second)) continue;
    if (!(std::fabs(v - it->second) <= rel * std::fabs(v) + 1e-300)) {
      if (bad < 5) WARN(k << ": " << v << " vs " << it->second);
      ++bad;
    }
  }
  CHECK(bad == 0);
}

}  // namespace

TEST_CASE("fit and solve_profile read fields and closures rewritten by h5py in every form",
          "[blackbox][fit][solve_profile][h5py]") {
  const synth::Sweep sweep = synth::write_sweep(tmpname("fields_"), synth::Laws{}, 200);
  const std::vector<std::string>& files = sweep.files;
  const std::string ref = tmpname("ref.h5"), ref_tsv = tmpname("ref.tsv");
  const std::string fit_opts = " --depths 20,30 --skip-failed";
  auto r0 = vc::testing::run_tool(
      "fit", "--fields" + sweep.list + " --out " + ref + " --tsv " + ref_tsv + fit_opts);
  INFO(r0.err);
  REQUIRE(r0.code == 0);
  const auto want = tsv_values(ref_tsv);
  REQUIRE(want.size() > 20);
  const std::string prof_ref = tmpname("prof_ref.h5"), prof_ref_tsv = tmpname("prof_ref.tsv");
  auto p0 = vc::testing::run_tool("solve_profile", "--fields " + files[3] + " --closures " + ref +
                                                       " --out " + prof_ref + " --tsv " +
                                                       prof_ref_tsv + kDepth);
  INFO(p0.err);
  REQUIRE(p0.code == 0);
  const auto want_T = profile_column(prof_ref_tsv);
  REQUIRE(want_T.size() > 10);

  struct Form {
    const char* args;
    double rel;
  };
  // (fixed-ascii, vlen-ascii and the rest are covered per reader in tests/average)
  const Form forms[] = {
      {"--strings vlen-utf8", 0.0},
      {"--strings fixed-spacepad --attrs array1 --floats '>f8' --ints '>i4'", 0.0},
      {"--strings fixed-utf8 --floats '<f4'", 1e-3},
  };
  for (const Form& form : forms) {
    DYNAMIC_SECTION(form.args) {
      // one h5py run rewrites the 7 fields files and the closures of the originals
      std::string list2, pairs;
      std::vector<std::string> rw;
      for (size_t s = 0; s < files.size(); ++s) {
        rw.push_back(tmpname("rw_" + std::to_string(s) + ".h5"));
        list2 += " " + rw.back();
        pairs += " " + files[s] + " " + rw.back();
      }
      const std::string cl = tmpname("cl_rw.h5");
      REQUIRE(std::system((kRewrite + pairs + " " + ref + " " + cl + " " + form.args).c_str()) ==
              0);
      const std::string out = tmpname("out.h5"), tsv = tmpname("out.tsv");
      auto r = vc::testing::run_tool(
          "fit", "--fields" + list2 + " --out " + out + " --tsv " + tsv + fit_opts);
      INFO(r.err);
      REQUIRE(r.code == 0);
      compare(want, tsv_values(tsv), form.rel);
      // solve_profile: rewritten fields and closures (the closures of the originals, rewritten)
      const std::string prof = tmpname("prof.h5"), prof_tsv = tmpname("prof.tsv");
      auto p = vc::testing::run_tool("solve_profile", "--fields " + rw[3] + " --closures " + cl +
                                                          " --out " + prof + " --tsv " + prof_tsv +
                                                          kDepth);
      INFO(p.err);
      REQUIRE(p.code == 0);
      const auto T = profile_column(prof_tsv);
      REQUIRE(T.size() == want_T.size());
      size_t bad = 0;
      double worst = 0;
      for (size_t k = 0; k < T.size(); ++k) {
        const double rel = std::fabs(T[k] - want_T[k]) / std::fabs(want_T[k]);
        worst = std::max(worst, rel);
        bad += !(rel <= form.rel);
      }
      INFO("largest relative change of T(r): " << worst);
      CHECK(bad == 0);
      for (const auto& p2 : rw) std::remove(p2.c_str());
      for (const auto& p2 : {out, tsv, cl, prof, prof_tsv}) std::remove(p2.c_str());
    }
  }
  for (const auto& p : files) std::remove(p.c_str());
  for (const auto& p : {ref, ref_tsv, prof_ref, prof_ref_tsv}) std::remove(p.c_str());
}
