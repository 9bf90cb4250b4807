// Samples files written by other programs (docs/DESIGN.md "Files written by others"): the
// same particle file rewritten by h5py with every string form (variable/fixed length, ASCII/
// UTF-8, blank padded), attributes as one-element arrays, and numbers in other widths and
// byte orders gives average's fields of the original (exactly, or to float32 rounding).
#include <catch2/catch.hpp>

#include <cmath>

#include "helpers.hpp"
#include "layout.hpp"
#include "tests/support/tool_run.hpp"

using namespace vt;

namespace {

const std::string kRewrite =
    "/usr/bin/python3 " + std::string(VANECELL_ROOT) + "/tests/support/h5py_rewrite.py ";

void couette(const std::string& path) {
  std::mt19937 rng(5);
  CouetteFile cf(path, rng);
  std::normal_distribution<double> noise(0, 1e-4);
  for (int s = 0; s < 8; ++s) {
    vc::average::SnapshotData sd = cf.snapshot(0.5 * s);
    for (auto& v : sd.velocity) v += noise(rng);
    sd.ci = {0, 1};
    sd.cj = {-2, 2};
    sd.force = {-0.01, 0, 0, 0.002, 0.001, 0};
    sd.branch = {0.45e-3, 0, 0, 1e-3, 0, 0};
    sd.point = {0, 0, 0, 0, 0, 0};
    cf.w.add(sd);
  }
  cf.w.close();
}

}  // namespace

TEST_CASE("average reads samples rewritten by h5py in every string, attribute and number form",
          "[blackbox][average][h5py]") {
  const std::string in = tmp("foreign_in.h5"), ref = tmp("foreign_ref.h5");
  couette(in);
  const std::string opts = " --quiet --strain-min 0 --zmin 2 --blocks 4";
  vc::testing::Result r0 = vc::testing::run_tool("average", "--in " + in + " --out " + ref + opts);
  INFO(r0.err);
  REQUIRE(r0.code == 0);
  auto R = vc::h5::File::open(ref);
  struct Form {
    const char* args;
    bool exact;
  };
  const Form forms[] = {
      {"--strings vlen-utf8", true},  // h5py's default for str: the reported failure
      {"--strings vlen-ascii", true},
      {"--strings fixed-ascii", true},  // numpy bytes
      {"--strings fixed-utf8", true},
      {"--strings fixed-spacepad", true},  // Fortran style
      {"--strings vlen-utf8 --attrs array1", true},
      {"--strings fixed-ascii --attrs array1 --floats '>f8' --ints '>i4'", true},
      {"--floats '<f4'", false},
      {"--floats '>f4' --ints '<i4'", false},
  };
  for (const Form& form : forms) {
    DYNAMIC_SECTION(form.args) {
      const std::string f2 = tmp("foreign_rw.h5"), out = tmp("foreign_out.h5");
      REQUIRE(std::system((kRewrite + in + " " + f2 + " " + form.args).c_str()) == 0);
      vc::testing::Result r =
          vc::testing::run_tool("average", "--in " + f2 + " --out " + out + opts);
      INFO(r.err);
      REQUIRE(r.code == 0);
      auto F = vc::h5::File::open(out);
      if (form.exact) CHECK(F.read<uint8_t>("/fields/valid") == R.read<uint8_t>("/fields/valid"));
      for (const char* n : {"phi", "v_theta", "P", "T"}) {
        if (!form.exact && std::string(n) == "T")
          continue;  // T of 1e-4 m/s noise: float32 velocities shift it
        const auto a = R.read<double>(std::string("/fields/") + n),
                   b = F.read<double>(std::string("/fields/") + n);
        double scale = 0;
        for (double v : a)
          if (std::isfinite(v)) scale = std::max(scale, std::fabs(v));
        size_t bad = 0;
        for (size_t k = 0; k < a.size(); ++k) {
          if (std::isnan(a[k]) || std::isnan(b[k])) {
            bad += std::isnan(a[k]) != std::isnan(b[k]) && form.exact;
            continue;
          }
          bad += !(std::fabs(a[k] - b[k]) <= (form.exact ? 0.0 : 1e-5 * scale));
        }
        INFO(n);
        CHECK(bad == 0);
      }
      std::remove(f2.c_str());
      std::remove(out.c_str());
    }
  }
  std::remove(in.c_str());
  std::remove(ref.c_str());
}
