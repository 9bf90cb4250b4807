// The decomposition geometry (simulate/parallel/domain.hpp), without MPI: owners, distances to a
// part, and the halo targets against a brute-force search over every part and image.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <set>

#include "simulate/cell/rng.hpp"
#include "simulate/parallel/domain.hpp"
#include "simulate/stages/plan.hpp"

using namespace vc::sim;

namespace {
constexpr double kPi = 3.14159265358979323846;

Decomposition sectors(int parts, int period, double omega = 0) {
  Decomposition d;
  d.kind = Decomposition::Kind::Sectors;
  d.parts = parts;
  d.period = period;
  d.span = 2 * kPi / period;
  d.beta0 = 0.3;
  d.omega = omega;
  d.arc_radius = 27.5e-3;
  d.cutoff = 1.4e-3;
  return d;
}

// every (part, shift) whose region lies within the cutoff of the image: no window
std::set<std::pair<int, int>> brute(const Decomposition& d, int self, double x, double y, double z,
                                    double t) {
  std::set<std::pair<int, int>> out;
  for (int s : d.shifts()) {
    double xs = x, ys = y;
    d.image(s, xs, ys);
    for (int q = 0; q < d.parts; ++q)
      if (!(s == 0 && q == self) && d.distance(q, xs, ys, z, t) < d.cutoff) out.emplace(q, s);
  }
  return out;
}
}  // namespace

TEST_CASE("sectors: owners follow the turning boundaries, distances are to the region",
          "[domain]") {
  const Decomposition d = sectors(4, 6, 2.0);  // a 60-degree wedge in 4 sectors of 15 degrees
  const double w = d.span / 4, r = 20e-3;
  for (double t : {0.0, 0.7}) {
    const double beta = d.beta0 + d.omega * t;
    for (int q = 0; q < 4; ++q) {
      const double a = beta + (q + 0.5) * w;
      CHECK(d.owner(r * std::cos(a), r * std::sin(a), 0, t) == q);
      CHECK(d.distance(q, r * std::cos(a), r * std::sin(a), 0, t) == 0.0);
    }
    // 1 mm beyond the boundary between sectors 1 and 2, inside 2: 1 mm from sector 1
    const double b = beta + 2 * w, dd = 1e-3;
    const double x = r * std::cos(b) - dd * std::sin(b), y = r * std::sin(b) + dd * std::cos(b);
    CHECK(d.owner(x, y, 0, t) == 2);
    CHECK(d.distance(1, x, y, 0, t) == Approx(dd).epsilon(1e-9));
  }
  // just outside the wedge (between rebuilds): the nearer end
  const double a = d.beta0 - 0.01;
  CHECK(d.owner(std::cos(a), std::sin(a), 0, 0) == 0);
  const double a2 = d.beta0 + d.span + 0.01;
  CHECK(d.owner(std::cos(a2), std::sin(a2), 0, 0) == 3);
}

TEST_CASE("halo targets equal a brute-force search, near the axis and at the seams", "[domain]") {
  Rng rng(42);
  // layered variants: 3 layers of 4 mm between z = 2 mm and 14 mm
  auto layered = [](Decomposition d, int layers) {
    d.parts *= layers;
    d.layers = layers;
    d.zlo = 2e-3;
    d.zhi = 14e-3;
    return d;
  };
  Decomposition slabs;
  slabs.parts = 6;
  slabs.lo = -60e-3;
  slabs.hi = 60e-3;
  slabs.cutoff = 1.4e-3;
  for (const Decomposition& d :
       {sectors(1, 6), sectors(3, 6), sectors(8, 2), sectors(40, 1), sectors(2, 3),
        layered(sectors(3, 6), 3), layered(sectors(16, 1), 3), layered(slabs, 3), slabs}) {
    std::vector<std::pair<int, int>> got;
    long total = 0;
    for (int k = 0; k < 4000; ++k) {
      // radii from the axis (everything within the cutoff) to the outer wall
      const double r = 60e-3 * rng.uniform() * rng.uniform();
      const double phi = d.beta0 + d.span * rng.uniform();
      const double x = r * std::cos(phi), y = r * std::sin(phi), z = 16e-3 * rng.uniform();
      const int self = d.owner(x, y, z, 0);
      d.halo_targets(self, x, y, z, 0, got);
      const std::set<std::pair<int, int>> want = brute(d, self, x, y, z, 0);
      REQUIRE(std::set<std::pair<int, int>>(got.begin(), got.end()) == want);
      REQUIRE(got.size() == want.size());  // no target twice
      total += static_cast<long>(got.size());
    }
    CHECK(total > 0);
  }
}

TEST_CASE("slabs: owners, halo and the width check", "[domain]") {
  Decomposition d;
  d.parts = 5;
  d.lo = 0;
  d.hi = 50e-3;
  d.cutoff = 1.4e-3;
  CHECK(d.check().empty());
  CHECK(d.owner(-1.0, 0, 0, 0) == 0);
  CHECK(d.owner(25e-3, 0, 0, 0) == 2);
  CHECK(d.owner(1.0, 0, 0, 0) == 4);
  std::vector<std::pair<int, int>> got;
  d.halo_targets(2, 20.5e-3, 0, 0, 0, got);  // 0.5 mm inside part 2: part 1 needs it
  REQUIRE(got.size() == 1);
  CHECK(got[0] == std::make_pair(1, 0));
  d.halo_targets(2, 25e-3, 0, 0, 0, got);
  CHECK(got.empty());
  d.parts = 20;  // 2.5 mm slabs < 2 cutoffs
  const std::string why = d.check();
  CHECK(why.find("narrower than 2 cutoffs") != std::string::npos);
  CHECK(why.find("at most 17 slabs") != std::string::npos);
}

TEST_CASE("the sector check measures the width at the vane tip", "[domain]") {
  // the paper wedge: 60 degrees at Ri = 27.5 mm is 28.8 mm of arc, 2 cutoffs 2.8 mm
  Decomposition d = sectors(10, 6);
  CHECK(d.check().empty());
  d.parts = 11;
  CHECK(d.check().find("at most 10 sectors") != std::string::npos);
}

TEST_CASE("a launcher's rank count is read from its environment", "[domain]") {
  // what a build without MPI refuses (main.cpp): being one of several ranks
  const char* keys[] = {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "SLURM_STEP_NUM_TASKS"};
  for (const char* k : keys) unsetenv(k);
  CHECK(launcher_ranks() == 1);
  for (const char* k : keys) {
    setenv(k, "4", 1);
    CHECK(launcher_ranks() == 4);
    setenv(k, "1", 1);
    CHECK(launcher_ranks() == 1);
    unsetenv(k);
  }
}

TEST_CASE("the plan counts the halo a uniform box needs, as the geometry says", "[domain]") {
  // N particles uniform in x over L: every inner boundary has a halo band of width c on
  // each side, so K slabs receive 2 (K - 1) N c / L ghosts in all
  const double L = 0.1, c = 1.4e-3;
  const long N = 200000;
  Rng rng(9);
  std::vector<double> x(N), y(N), z(N);
  for (long i = 0; i < N; ++i) {
    x[i] = L * rng.uniform();
    y[i] = 0.02 * rng.uniform();
    z[i] = 0.02 * rng.uniform();
  }
  Decomposition d;
  d.lo = 0;
  d.hi = L;
  d.cutoff = c;
  PlanModel m;
  double last = 1.1;
  for (int K : {1, 2, 5, 10}) {
    d.parts = K;
    const PlanRow r = plan_domains(d, x, y, z, m);
    const double want = 2.0 * (K - 1) * N * c / L;
    INFO(K << " slabs: " << r.halo_mean * K << " ghosts, expected " << want);
    CHECK(r.halo_mean * K == Approx(want).margin(5 * std::sqrt(want + 1)));
    CHECK(r.per_rank_mean == Approx(double(N) / K));
    CHECK(r.messages_max == (K > 1 ? (K > 2 ? 2 : 1) : 0));
    CHECK(r.bytes_max == Approx(9 * 8 * r.halo_max).epsilon(0.2));
    CHECK(r.efficiency <= last);  // more ranks, more halo per particle
    last = r.efficiency;
  }
  CHECK(last < 1.0);
}
