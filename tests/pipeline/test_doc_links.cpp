// The documents' links: every relative link of README.md and docs/*.md names a file of the
// repository, and an anchor into a Markdown file one of its headings
// (tests/support/check_links.py, which prints each broken link as FILE:LINE and the link).
#include <catch2/catch.hpp>

#include <string>

#include "tests/support/tool_run.hpp"

namespace {
const std::string kRoot = VANECELL_ROOT;
const std::string kCheck = "/usr/bin/python3 " + kRoot + "/tests/support/check_links.py ";
std::string tmp(const std::string& name) { return vc::testing::tmp_path("links", name); }
bool has(const std::string& s, const std::string& what) {
  return s.find(what) != std::string::npos;
}
}  // namespace

TEST_CASE("every relative link of README.md and docs/*.md resolves", "[docs]") {
  const auto r = vc::testing::run_command(kCheck + kRoot);
  INFO(r.out << r.err);
  CHECK(r.code == 0);
  CHECK(has(r.out, " 0 broken"));
}

TEST_CASE("the link check fails on a broken link, naming the file and the link", "[docs]") {
  // A copy of the layout in a temporary folder: a front page and two documents, with one
  // good link of each kind and one broken link of each kind.
  const std::string root = tmp("repo");
  REQUIRE(std::system(("rm -rf " + root + " && mkdir -p " + root + "/docs/figures").c_str()) == 0);
  vc::testing::write_file(root + "/docs/figures/fig2.png", "png");
  vc::testing::write_file(
      root + "/docs/results.md",
      "# Results\n\n## Results of `make demo` (small cell, our data)\n\n"
      "## μ(I) — the tip layer\n\n![Fig. 2](figures/fig2.png) and "
      "[the methods](methods.md#how-it-works)\n\n```\n[not a link](nowhere.md)\n```\n"
      "See [a section](#μi--the-tip-layer) and `[code](gone.md)`.\n");
  vc::testing::write_file(root + "/docs/methods.md", "# Methods\n\n## How it works\n");
  vc::testing::write_file(
      root + "/README.md",
      "# front page\n\n[results](docs/results.md#results-of-make-demo-small-cell-our-data), "
      "[the paper](https://example.org/x), [design](docs/design.md)\n"
      "[methods](docs/methods.md#no-such-heading) and [root](/docs/results.md)\n"
      "[up](../outside.md)\n");
  const auto r = vc::testing::run_command(kCheck + root);
  INFO(r.out << r.err);
  CHECK(r.code == 1);
  CHECK(has(r.out, "README.md:3: broken link (docs/design.md): no such file: docs/design.md"));
  CHECK(has(r.out, "README.md:4: broken link (docs/methods.md#no-such-heading): no heading"));
  CHECK(has(r.out, "README.md:5: broken link (../outside.md): outside the repository"));
  CHECK(has(r.out, "3 broken"));
  CHECK(vc::testing::lines_with(r.out, "broken link") == 3);

  // repaired, the same documents pass
  vc::testing::write_file(root + "/docs/design.md", "# Design\n");
  vc::testing::write_file(
      root + "/README.md",
      "# front page\n\n[design](docs/design.md), [methods](docs/methods.md#how-it-works)\n");
  const auto ok = vc::testing::run_command(kCheck + root);
  INFO(ok.out << ok.err);
  CHECK(ok.code == 0);
  std::system(("rm -rf " + root).c_str());
}
