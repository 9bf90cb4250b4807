// Self-describing outputs (docs/DESIGN.md "Self-describing outputs"): every dataset of every
// file simulate, average, fit and solve_profile write carries `units` and a one-line
// `description`; the Python examples of docs/reading-outputs.md run on those files.
#include <catch2/catch.hpp>

#include <fstream>

#include "synthetic.hpp"
#include "tests/support/tool_run.hpp"

namespace {
const std::string kRoot = VANECELL_ROOT;
const std::string kPy = "/usr/bin/python3 " + kRoot + "/tests/support/";
std::string tmpname(const std::string& stem) { return vc::testing::tmp_path("docs", stem); }
}  // namespace

TEST_CASE("every dataset of every output has units and a description; the doc examples run",
          "[blackbox][docs]") {
  const std::string box = kRoot + "/tests/data/liggghts_box";
  // simulate run: a few hundred steps of the LIGGGHTS box state (from its dump, via import)
  const std::string imported = tmpname("imported.h5"), samples = tmpname("samples.h5"),
                    fields_box = tmpname("fields_box.h5");
  auto ri =
      vc::testing::run_tool("simulate", "import --scene " + box + "/box.toml --dump " + box +
                                            "/dump.31500.txt --contacts " + box +
                                            "/pairs.31500.txt --out " + imported + " --quiet");
  INFO(ri.err);
  REQUIRE(ri.code == 0);
  auto rr = vc::testing::run_tool(
      "simulate", "run --scene " + box + "/box.toml --init " + imported +
                      " --steps 200 --sample-every 100 --out " + samples + " --quiet");
  INFO(rr.err);
  REQUIRE(rr.code == 0);
  auto ra = vc::testing::run_tool(
      "average", "--in " + samples + " --out " + fields_box + " --quiet --zmin 0 --strain-min 0");
  INFO(ra.err);
  REQUIRE(ra.code == 0);
  // fit and solve_profile on synthetic fields of 7 speeds (fits that succeed, with points)
  const synth::Sweep sweep = synth::write_sweep(tmpname("fields_"), synth::Laws{}, 300);
  const std::vector<std::string>& fields = sweep.files;
  const std::string closures = tmpname("closures.h5"), profile = tmpname("profile.h5");
  auto rf = vc::testing::run_tool(
      "fit", "--fields" + sweep.list + " --out " + closures + " --depths 20,30 --skip-failed");
  INFO(rf.err);
  REQUIRE(rf.code == 0);
  auto rp = vc::testing::run_tool(
      "solve_profile", "--fields " + fields[3] + " --closures " + closures + " --out " + profile);
  INFO(rp.err);
  REQUIRE(rp.code == 0);

  const std::string log = tmpname("check.log");
  const int rc =
      std::system((kPy + "check_documented.py " + imported + " " + samples + " " + fields_box +
                   " " + fields[3] + " " + closures + " " + profile + " > " + log + " 2>&1")
                      .c_str());
  INFO(vc::testing::slurp(log));
  CHECK(rc == 0);
  const int rc2 =
      std::system((kPy + "run_doc_examples.py " + kRoot +
                   "/docs/reading-outputs.md samples=" + samples + " fields=" + fields_box +
                   " closures=" + closures + " profile=" + profile + " > " + log + " 2>&1")
                      .c_str());
  INFO(vc::testing::slurp(log));
  CHECK(rc2 == 0);
  for (const auto& p : fields) std::remove(p.c_str());
  for (const auto& p : {imported, samples, fields_box, closures, profile, log})
    std::remove(p.c_str());
}
