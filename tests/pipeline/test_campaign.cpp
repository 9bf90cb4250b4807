// `make campaign` on the small cell (mk/campaign.mk): the speeds run fast to slow, the slower
// one warm-started from the faster one's steady state; a campaign stopped between speeds and
// run again gives the same results as one run through; and the warm start gives the fields of
// a cold start within their errors.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "h5.hpp"
#include "tests/support/tool_run.hpp"

namespace {
const std::string kRoot = VANECELL_ROOT;

// make in the repository: the small cell's short campaign into out/
vc::testing::Result make(const std::string& out, const std::string& run_flags,
                         const std::string& rest) {
  return vc::testing::run_command("make -C " + kRoot +
                                  " --no-print-directory SCENE=small OUT_DIR=" + out +
                                  " RESULTS_OUT=" + out + "/results RUN_FLAGS='" + run_flags +
                                  " --snapshots 10 --quiet' AVG_FLAGS=--quiet " + rest);
}

double attr(const std::string& path, const char* name) {
  return vc::h5::File::open(path).attr_double("/", name);
}
}  // namespace

TEST_CASE("make campaign runs fast to slow, warm, and continues where it stopped",
          "[pipeline][campaign]") {
  using vc::testing::tmp_path;
  const std::string a = tmp_path("campaign", "a"), b = tmp_path("campaign", "b"),
                    c = tmp_path("campaign", "cold");
  std::system(("rm -rf " + a + " " + b + " " + c).c_str());
  // a fixed spin-up of 4 blocks keeps the two speeds short; the cold start below runs to
  // its steady state
  const std::string warm_flags = "--strain 2 --spinup-blocks 4";
  // stopped after the first (fastest) speed
  auto r = make(a, warm_flags, "SPEEDS='0.04 0.08' " + a + "/small/campaign/V0.08/samples.h5");
  INFO(r.err);
  REQUIRE(r.code == 0);
  REQUIRE(!vc::testing::exists(a + "/small/campaign/V0.04/samples.h5"));
  // the same pack for the others (the same scene and binary make the same file)
  for (const auto& d : {b, c})
    REQUIRE(
        std::system(("mkdir -p " + d + "/small && cp -p " + a + "/small/pack.h5 " + d + "/small/")
                        .c_str()) == 0);
  r = make(a, warm_flags, "SPEEDS='0.04 0.08' campaign");  // run again: it goes on
  INFO(r.err);
  REQUIRE(r.code == 0);
  r = make(b, warm_flags, "SPEEDS='0.04 0.08' campaign");  // run through
  INFO(r.err);
  REQUIRE(r.code == 0);
  const std::string wa = a + "/small/campaign/V0.04/samples.h5";
  CHECK(attr(a + "/small/campaign/V0.08/samples.h5", "warm_start_speed") == 0);
  CHECK(attr(wa, "warm_start_speed") == 0.08);  // from the faster speed's state
  // the kept results of both, bit for bit
  const char* sets[] = {"phi", "v_theta", "T", "P", "tau", "gamma_dot", "mu", "I"};
  for (const char* v : {"0.08", "0.04"}) {
    auto fa = vc::h5::File::open(a + "/results/V" + v + "/fields.h5");
    auto fb = vc::h5::File::open(b + "/results/V" + v + "/fields.h5");
    for (const char* s : sets) {
      INFO(v << " " << s);
      const auto x = fa.read<double>(std::string("/fields/") + s);
      const auto y = fb.read<double>(std::string("/fields/") + s);
      REQUIRE(x.size() == y.size());
      CHECK(std::memcmp(x.data(), y.data(), x.size() * sizeof(double)) == 0);
    }
  }
  // a cold start at the slower speed, from the pack, until its steady state
  r = make(c, "--strain 2", "SPEEDS=0.04 CAMPAIGN_WARM=0 campaign");
  INFO(r.err);
  REQUIRE(r.code == 0);
  const std::string wc = c + "/small/campaign/V0.04/samples.h5";
  CHECK(attr(wc, "warm_start_speed") == 0);
  CHECK(attr(wc, "steady_reached") == 1);
  // the warm start's state was steady when its sampling began (the criterion, recorded)
  CHECK(attr(wa, "steady_reached") == 1);
  // the same fields within their errors, over the bins valid in both: for the inputs of the
  // closures (P, tau, mu, gamma_dot, T) the differences over their combined standard errors
  // scatter with an rms below 3 and a mean below 1.5 (two cold runs from different packs of
  // the paper wedge scatter with rms z up to 2.3 in these, docs/results.md, and neighbouring
  // bins share their fluctuations). phi's block errors understate its scatter between runs
  // (rms z 3.6 between those two cold runs): its mean relative difference is held to 0.5 %.
  // v_theta keeps a memory of the faster speed's wider band (docs/campaign.md): held to 15 %.
  auto fw = vc::h5::File::open(a + "/results/V0.04/fields.h5");
  auto fc = vc::h5::File::open(c + "/results/V0.04/fields.h5");
  const auto va = fw.read<uint8_t>("/fields/valid"), vb = fc.read<uint8_t>("/fields/valid");
  for (const char* s : {"P", "tau", "mu", "gamma_dot", "T", "phi", "v_theta"}) {
    const auto x = fw.read<double>(std::string("/fields/") + s);
    const auto y = fc.read<double>(std::string("/fields/") + s);
    const auto ex = fw.read<double>(std::string("/stderr/") + s);
    const auto ey = fc.read<double>(std::string("/stderr/") + s);
    double sz = 0, sz2 = 0, rel = 0;
    size_t n = 0;
    for (size_t k = 0; k < x.size(); ++k) {
      if (!va[k] || !vb[k]) continue;
      const double z = (x[k] - y[k]) / std::sqrt(ex[k] * ex[k] + ey[k] * ey[k]);
      sz += z;
      sz2 += z * z;
      rel += (x[k] - y[k]) / y[k];
      ++n;
    }
    INFO(s << ": " << n << " bins, mean z " << sz / n << ", rms z " << std::sqrt(sz2 / n)
           << ", mean relative difference " << rel / n);
    REQUIRE(n >= 10);
    if (std::string(s) == "phi") {
      CHECK(std::fabs(rel / n) < 0.005);
    } else if (std::string(s) == "v_theta") {
      CHECK(std::fabs(rel / n) < 0.15);
    } else {
      CHECK(std::sqrt(sz2 / n) < 3.0);
      CHECK(std::fabs(sz / n) < 1.5);
    }
  }
  std::system(("rm -rf " + a + " " + b + " " + c).c_str());
}

TEST_CASE("make campaign starts a speed from the pack where the faster one is too fast",
          "[pipeline][campaign]") {
  using vc::testing::tmp_path;
  const std::string out = tmp_path("campaign", "from");
  // the commands make would run (-n): at pipeline.warm_from = 0.04 the speeds above it start
  // from the pack, and the chain of warm starts begins at 0.04
  const auto r = make(out, "", "-n SPEEDS='0.02 0.08 0.04' CAMPAIGN_WARM_FROM=0.04 campaign");
  INFO(r.err);
  REQUIRE(r.code == 0);
  const auto started = [&](const char* v) {  // the --init of speed v's run, and its warm flag
    const std::string key = std::string("--speed ") + v + " --init ";
    const auto at = r.out.find(key);
    if (at == std::string::npos) return std::string("(no run)");
    const auto end = r.out.find('\n', at);
    const std::string line = r.out.substr(at + key.size(), end - at - key.size());
    const auto sp = line.find(' ');
    return line.substr(0, sp) +
           (line.find("--warm-start") != std::string::npos ? " warm" : " cold");
  };
  CHECK(started("0.08") == out + "/small/pack.h5 cold");
  CHECK(started("0.04") == out + "/small/pack.h5 cold");
  CHECK(started("0.02") == out + "/small/campaign/V0.04/samples.h5 warm");
  // the scene's key is checked like any other, also where the Makefile reads it
  const auto bad = vc::testing::run_command(
      kRoot + "/bin/simulate scene --scene " + kRoot +
      "/data/scenes/small.toml --get pipeline.warm_from --pipeline.warm_from -1");
  CHECK(bad.code != 0);
  CHECK(bad.err.find("pipeline.warm_from must be >= 0") != std::string::npos);
}
