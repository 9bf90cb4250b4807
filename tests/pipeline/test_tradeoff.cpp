// The analysis of `make tradeoff` (scripts/tradeoff.py) on fields with known answers: exact
// re-binning of fine bins onto coarse ones (volume and mass weights), observables of a run
// against itself, and the seed combination (internal against seed-to-seed error).
#include <catch2/catch.hpp>

#include <string>

#include "tests/support/tool_run.hpp"

TEST_CASE("trade-off analysis: re-binning, observables and seed errors on known fields",
          "[pipeline][tradeoff]") {
  const std::string out = vc::testing::tmp_path("trade", "selftest.txt");
  const int st = std::system(("/usr/bin/python3 " + std::string(VANECELL_ROOT) +
                              "/scripts/tradeoff.py --self-test > " + out + " 2>&1")
                                 .c_str());
  const std::string said = vc::testing::slurp(out);
  INFO(said);
  CHECK(WEXITSTATUS(st) == 0);
  CHECK(said.find("tradeoff self-test passed") != std::string::npos);
  std::remove(out.c_str());
}
