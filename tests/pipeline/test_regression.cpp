// Golden regression of the small cell: the whole chain simulate pack -> run ->
// average -> fit on data/scenes/small.toml with a short schedule and a fixed seed, reduced to
// a few observables that users care about, compared with data/regression/small.tsv.
//
// Tolerances are not guesses: the hidden test "[.baseline]" reruns the chain for several
// seeds (VANECELL_SEEDS, default 6), and writes for each observable the mean over seeds, the
// seed-to-seed standard deviation sd and the tolerance 4 sd (a different seed is a different
// packing and a different trajectory, the same statistical experiment as a run on another
// machine whose rounding differs: DEM trajectories are chaotic). Under a Gaussian scatter a
// 4 sd band is left by chance with probability 6e-5 per observable. The test also proves it
// can fail: the same chain with particle friction 0.3 instead of 0.2 must leave the band.
#include <sys/stat.h>
#include <unistd.h>
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <numeric>
#include <sstream>

#include "h5.hpp"
#include "layout.hpp"
#include "scene.hpp"

namespace {

namespace L = vc::layout;
const std::string kBin = VANECELL_BIN_DIR;
const std::string kRoot = VANECELL_ROOT;
const std::string kScene = kRoot + "/data/scenes/small.toml";
const std::string kBaseline = kRoot + "/data/regression/small.tsv";
// The short schedule of the regression: the automatic spin-up to steady state, then few
// snapshots over a small strain (the fields are noisier than a production run's, and the
// tolerances are measured for exactly this schedule).
const std::string kRunFlags = "--snapshots 20 --strain 2 --quiet";
const double kSpeed = 0.04;

using Obs = std::map<std::string, double>;

void sh(const std::string& cmd) {
  INFO(cmd);
  int rc = std::system((cmd + " > /dev/null 2>&1").c_str());
  REQUIRE(rc == 0);
}

std::string workdir(const std::string& tag) {
  std::string d = "/tmp/vanecell_regression_" + std::to_string(getpid()) + "_" + tag;
  mkdir(d.c_str(), 0755);
  return d;
}

/// Runs the chain in `dir`. The pack is made unless `pack` names an existing one.
void run_chain(const std::string& dir, long seed, const std::string& extra,
               const std::string& pack = "") {
  const std::string seedopt = " --run.seed " + std::to_string(seed);
  std::string p = pack;
  if (p.empty()) {
    p = dir + "/pack.h5";
    sh(kBin + "/simulate pack --scene " + kScene + seedopt + " --quiet --out " + p);
  }
  sh(kBin + "/simulate run --scene " + kScene + seedopt + " " + extra + " --init " + p +
     " --speed " + std::to_string(kSpeed) + " " + kRunFlags + " --out " + dir + "/samples.h5");
  sh(kBin + "/average --quiet --in " + dir + "/samples.h5 --out " + dir + "/fields.h5");
  sh(kBin + "/fit --skip-failed --fields " + dir + "/fields.h5 --out " + dir +
     "/closures.h5 --tsv " + dir + "/closures.tsv");
}

/// Mean of a field over the valid bins selected by `keep(r, z)`.
double mean_valid(const vc::h5::File& f, const std::string& name, size_t nr, size_t nz,
                  const std::vector<double>& r, const std::vector<double>& z,
                  const std::function<bool(double, double)>& keep) {
  auto v = f.read<double>(std::string(L::fields::fields_group) + name);
  auto ok = f.read<uint8_t>(L::fields::valid);
  double s = 0;
  long n = 0;
  for (size_t i = 0; i < nr; ++i)
    for (size_t k = 0; k < nz; ++k)
      if (ok[i * nz + k] && keep(r[i], z[k])) {
        s += v[i * nz + k];
        ++n;
      }
  REQUIRE(n > 0);
  return s / n;
}

Obs observe(const std::string& dir) {
  Obs o;
  {
    auto pack = vc::h5::File::open(dir + "/pack.h5");
    o["pack_bed_height_over_d"] = pack.attr_double("/", L::samples::attr_bed_height) /
                                  pack.attr_double("/", L::samples::attr_d_mean);
  }
  auto f = vc::h5::File::open(dir + "/fields.h5");
  const double d = f.attr_double("/", L::samples::attr_d_mean);
  const double Ri = f.attr_double("/", L::samples::attr_Ri),
               Ro = f.attr_double("/", L::samples::attr_Ro);
  const double omega = f.attr_double("/", L::samples::attr_omega);
  const double H = f.attr_double("/", L::samples::attr_bed_height);
  const double bin = f.attr_double("/", L::fields::attr_bin);
  const vc::Scene s = vc::parse_scene(f.attr_string("/", "scene"));
  const double zmin = s.analysis.zmin * d, Pm = vc::characteristic_pressure(s);
  auto r = f.read<double>(L::fields::grid_r), z = f.read<double>(L::fields::grid_z);
  const size_t nr = r.size(), nz = z.size();
  auto body = [&](double zz) { return zz >= zmin && zz <= H - 2 * d; };
  auto tip = [&](double rr, double zz) { return rr > Ri && rr < Ri + bin && body(zz); };
  auto gap = [&](double rr, double zz) { return rr > Ri && rr < Ro && body(zz); };
  auto mid = [&](double rr, double zz) {
    return std::abs(rr - (Ri + 0.3 * (Ro - Ri))) < 0.5 * bin && body(zz);
  };
  const double vtip = omega * Ri;
  o["phi_gap"] = mean_valid(f, "phi", nr, nz, r, z, gap);
  o["slip_tip"] = mean_valid(f, "v_theta", nr, nz, r, z, tip) / vtip;
  o["v_theta_x03"] = mean_valid(f, "v_theta", nr, nz, r, z, mid) / vtip;
  o["mu_tip"] = mean_valid(f, "mu", nr, nz, r, z, tip);
  o["P_tip_over_Pm"] = mean_valid(f, "P", nr, nz, r, z, tip) / Pm;
  o["T_tip_over_vtip2"] = mean_valid(f, "T", nr, nz, r, z, tip) / (vtip * vtip);
  o["bed_height_over_d"] = H / d;
  {
    // Mean torque on the vane over the sampling window, in units of Pm Ri^2 H alpha (a shear
    // stress times the blade-tip cylinder area of the wedge times the arm Ri).
    auto smp = vc::h5::File::open(dir + "/samples.h5");
    const auto t = smp.read<double>(L::samples::monitor_time);
    const auto tq = smp.read<double>(L::samples::monitor_vane_torque);
    const double t0 = smp.read<double>(L::samples::time).front();
    const double alpha = smp.attr_double("/", L::samples::attr_wedge_angle);
    double sum = 0;
    long n = 0;
    for (size_t k = 0; k < t.size(); ++k)
      if (t[k] >= t0) {
        sum += tq[k];
        ++n;
      }
    REQUIRE(n > 0);
    o["vane_torque_scaled"] = -(sum / n) / (Pm * Ri * Ri * H * alpha);
  }
  return o;
}

struct Band {
  double value, sd, tol;
};

std::map<std::string, Band> read_baseline() {
  std::map<std::string, Band> b;
  std::ifstream in(kBaseline);
  REQUIRE(in.good());
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string name;
    Band x{};
    ls >> name >> x.value >> x.sd >> x.tol;
    b[name] = x;
  }
  return b;
}

int outside(const Obs& o, const std::map<std::string, Band>& base, bool expect_inside) {
  int n = 0;
  for (const auto& [name, band] : base) {
    auto it = o.find(name);
    REQUIRE(it != o.end());
    const double dev = std::abs(it->second - band.value);
    INFO(name << " = " << it->second << ", baseline " << band.value << " +- " << band.tol << " ("
              << dev / std::max(band.sd, 1e-300) << " sd)");
    if (expect_inside) CHECK(dev <= band.tol);
    if (dev > band.tol) ++n;
  }
  return n;
}

std::string g_pack;  // the seed-1 pack, reused by the friction test

}  // namespace

TEST_CASE("small cell reproduces its baseline within the seed-to-seed scatter",
          "[regression][pipeline]") {
  const auto base = read_baseline();
  const std::string dir = workdir("seed1");
  run_chain(dir, 1, "");
  g_pack = dir + "/pack.h5";
  const Obs o = observe(dir);
  CHECK(outside(o, base, true) == 0);
}

TEST_CASE("a deliberate physics change (friction 0.2 -> 0.3) fails the regression",
          "[regression][pipeline]") {
  const auto base = read_baseline();
  const std::string dir = workdir("friction03");
  if (g_pack.empty()) {
    run_chain(dir, 1, "--material.friction 0.3 --material.wall_friction 0.3");
  } else {
    sh("cp " + g_pack + " " + dir + "/pack.h5");
    run_chain(dir, 1, "--material.friction 0.3 --material.wall_friction 0.3", dir + "/pack.h5");
  }
  const Obs o = observe(dir);
  CHECK(outside(o, base, false) >= 1);
}

TEST_CASE("write the regression baseline from several seeds", "[.baseline]") {
  const char* env = std::getenv("VANECELL_SEEDS");
  const int nseeds = env ? std::atoi(env) : 6;
  REQUIRE(nseeds >= 3);
  // VANECELL_BASELINE_DIRS="d1 d2 ..." re-observes the chains of an earlier baseline run
  // (when an observable is added) instead of rerunning them.
  const char* dirs = std::getenv("VANECELL_BASELINE_DIRS");
  std::map<std::string, std::vector<double>> all;
  if (dirs) {
    std::istringstream ds(dirs);
    std::string dir;
    while (ds >> dir)
      for (const auto& [k, v] : observe(dir)) all[k].push_back(v);
  } else {
    for (int seed = 1; seed <= nseeds; ++seed) {
      const std::string dir = workdir("seed" + std::to_string(seed));
      run_chain(dir, seed, "");
      for (const auto& [k, v] : observe(dir)) all[k].push_back(v);
    }
  }
  REQUIRE(all.begin()->second.size() >= 3);
  std::ofstream out(kBaseline + ".tmp");
  out << "# Regression baseline of data/scenes/small.toml (tests/pipeline/test_regression.cpp)\n"
      << "# schedule: V = " << kSpeed << ", " << kRunFlags << "; written by\n"
      << "#   bin/test_pipeline \"[.baseline]\" (VANECELL_SEEDS=" << nseeds << ")\n"
      << "# value = mean over seeds 1.." << all.begin()->second.size()
      << "; sd = seed-to-seed standard deviation;\n"
      << "# tolerance = 4 sd (chance of a false alarm ~6e-5 per observable, Gaussian).\n"
      << "# name\tvalue\tsd\ttolerance\tper-seed values\n";
  for (const auto& [k, v] : all) {
    const double m = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
    double ss = 0;
    for (double x : v) ss += (x - m) * (x - m);
    const double sd = std::sqrt(ss / (v.size() - 1));
    out << k << "\t" << m << "\t" << sd << "\t" << 4 * sd << "\t";
    for (double x : v) out << " " << x;
    out << "\n";
  }
  out.close();
  REQUIRE(std::rename((kBaseline + ".tmp").c_str(), kBaseline.c_str()) == 0);
}
