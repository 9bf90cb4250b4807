// average on degenerate inputs (docs/DESIGN.md §6, §10 and §2 "NaN only where valid = 0"):
// one particle, all particles at one point (and on the axis), snapshots without contacts, a
// single snapshot, bins from 0.05 d to 100 d, zmin above the bed. Every case is checked
// against the file contract: NaN may appear only in bins with valid = 0, in /fields and in
// /stderr alike. (Physics of the averages is in tests/average.)
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <random>

#include "average/average.hpp"
#include "average/synthetic.hpp"
#include "error.hpp"
#include "h5.hpp"
#include "helpers.hpp"
#include "layout.hpp"
#include "tests/average/helpers.hpp"

using namespace vc::average;
using vc::extremes::tmp;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double d = 1e-3, Ri = 10e-3, Ro = 30e-3, H = 12e-3;

// the synthetic cell of tests/average (120 degree wedge, Ri 10 d, Ro 30 d, bed 12 d)
SamplesHeader header() { return vt::header(vt::Cell{}); }
using vt::params;

// A jittered cubic lattice (spacing 1.05 d) in the 120 degree wedge between Ri and Ro, sheared
// as v_theta = 0.05 (Ro - r)/(Ro - Ri) m/s with Gaussian noise, S snapshots 0.1 s apart.
std::vector<SnapshotData> sheared(size_t S, std::vector<double>& radius, bool contacts,
                                  int seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 0.003);
  std::uniform_real_distribution<double> u(-0.02 * d, 0.02 * d);
  std::vector<double> pos;
  const double a = 1.05 * d;
  for (double x = -Ro; x <= Ro; x += a)
    for (double y = 0; y <= Ro; y += a) {
      const double r = std::hypot(x, y), th = std::atan2(y, x);
      if (r < Ri + 0.5 * d || r > Ro - 0.5 * d || th < 0 || th >= 2 * kPi / 3) continue;
      for (double z = 0.5 * d; z <= H - 0.5 * d; z += a) pos.insert(pos.end(), {x, y, z});
    }
  const size_t N = pos.size() / 3;
  radius.assign(N, 0.5 * d);
  std::vector<SnapshotData> out;
  for (size_t s = 0; s < S; ++s) {
    SnapshotData sn;
    sn.time = 0.1 * s;
    for (size_t p = 0; p < N; ++p) {
      const double x = pos[3 * p] + u(rng), y = pos[3 * p + 1] + u(rng),
                   z = pos[3 * p + 2] + u(rng);
      const double r = std::hypot(x, y), vt = 0.05 * (Ro - r) / (Ro - Ri);
      sn.position.insert(sn.position.end(), {x, y, z});
      sn.velocity.insert(sn.velocity.end(), {-vt * y / r + g(rng), vt * x / r + g(rng), g(rng)});
      sn.angular_velocity.insert(sn.angular_velocity.end(), {0, 0, 0});
      if (contacts && p + 1 < N) {  // a compressive contact along z with the next sphere
        sn.ci.push_back(static_cast<int64_t>(p));
        sn.cj.push_back(static_cast<int64_t>(p + 1));
        sn.force.insert(sn.force.end(), {0, 0, -1e-4});
        sn.branch.insert(sn.branch.end(), {0, 0, a});
      }
    }
    out.push_back(std::move(sn));
  }
  return out;
}

// The contract of the fields file (docs/DESIGN.md §2): every NaN of /fields/<scalar> and
// /stderr/<scalar> lies in a bin with valid = 0, every NaN of a field in a bin where its
// group is not valid. Returns the number of valid bins.
size_t check_contract(const std::string& path) {
  auto f = vc::h5::File::open(path);
  namespace LF = vc::layout::fields;
  const auto valid = f.read<uint8_t>(LF::valid);
  size_t nvalid = 0;
  for (auto v : valid) nvalid += v;
  for (const auto& n : scalar_field_names()) {
    const auto v = f.read<double>(std::string(LF::fields_group) + n);
    const auto se = f.read<double>(std::string(LF::stderr_group) + n);
    REQUIRE(v.size() == valid.size());
    for (size_t q = 0; q < valid.size(); ++q) {
      if (!valid[q]) continue;
      INFO(path << ": field " << n << " bin " << q);
      CHECK(std::isfinite(v[q]));
      CHECK(std::isfinite(se[q]));
      CHECK(!std::isinf(v[q]));
    }
    const auto group = f.read<uint8_t>(std::string(LF::valid_group) + field_set_of().at(n));
    for (size_t q = 0; q < valid.size(); ++q)
      if (group[q]) {
        INFO(path << ": field " << n << " bin " << q << " (its group valid)");
        CHECK(std::isfinite(v[q]));
      }
    for (size_t q = 0; q < valid.size(); ++q) {  // never an infinity, valid or not
      INFO(path << ": field " << n << " bin " << q << " (valid " << int(valid[q]) << ")");
      CHECK(!std::isinf(v[q]));
    }
  }
  return nvalid;
}

size_t run_and_check(const Params& p) {
  Fields fl = compute_fields(p);
  write_fields(p, fl);
  const size_t n = check_contract(p.out);
  std::remove(p.out.c_str());
  return n;
}

}  // namespace

TEST_CASE("one particle, all particles at one point, all on the axis: finite or not valid",
          "[extremes][average]") {
  const std::string path = tmp("one.h5");
  // one particle, 3 snapshots
  {
    std::vector<SnapshotData> sn(3);
    for (size_t s = 0; s < 3; ++s) {
      sn[s].time = s;
      sn[s].position = {20e-3, 1e-3, 5e-3};
      sn[s].velocity = {0, 0.01, 0};
      sn[s].angular_velocity = {0, 0, 0};
    }
    write_samples(path, header(), {0.5 * d}, sn);
    auto p = params(path);
    Fields fl = compute_fields(p);
    // the particle's volume is all there (phi integrates to V_p); no pair, so no strain rate
    double vol = 0;
    for (size_t q = 0; q < fl.nr * fl.nz; ++q) {
      const double ph = fl.scalar["phi"][q];
      if (std::isfinite(ph))
        vol += ph * (2 * kPi / 3) * 0.5 *
               (fl.r_edges[q / fl.nz + 1] * fl.r_edges[q / fl.nz + 1] -
                fl.r_edges[q / fl.nz] * fl.r_edges[q / fl.nz]) *
               (fl.z_edges[q % fl.nz + 1] - fl.z_edges[q % fl.nz]);
    }
    CHECK(vol == Approx(4.0 / 3.0 * kPi * std::pow(0.5 * d, 3)).epsilon(1e-12));
    CHECK(run_and_check(p) == 0);
  }
  // 200 particles at the same point: phi far above 1 is reported as computed (no pairs at
  // separation >= d, so no strain rate and nothing valid), no crash, no infinity
  for (double x : {20e-3, 0.0}) {  // and all of them on the axis r = 0
    const size_t N = 200;
    SnapshotData a, b;
    a.time = 0;
    b.time = 1;
    for (size_t k = 0; k < N; ++k) {
      for (auto* s : {&a, &b}) {
        s->position.insert(s->position.end(), {x, 0.0, 5e-3});
        s->velocity.insert(s->velocity.end(), {0.0, 0.01 * (k % 3), 0.0});
        s->angular_velocity.insert(s->angular_velocity.end(), {0, 0, 0});
      }
    }
    write_samples(path, header(), std::vector<double>(N, 0.5 * d), {a, b});
    auto p = params(path);
    Fields fl = compute_fields(p);
    double phimax = 0;
    for (double v : fl.scalar["phi"])
      if (std::isfinite(v)) phimax = std::max(phimax, v);
    VERBOSE("200 particles at r=%g: max phi %.3g\n", x, phimax);
    CHECK(
        phimax >
        0.3);  // garbage in, garbage out: average does not judge overlaps (on the axis phi = 12.5)
    CHECK(run_and_check(p) == 0);
  }
  std::remove(path.c_str());
}

TEST_CASE("snapshots without contacts; a single snapshot; block errors and valid",
          "[extremes][average]") {
  const std::string path = tmp("nocontact.h5");
  std::vector<double> radius;
  // no contacts at all: the stress is purely kinetic, P > 0, mu and I defined where sheared
  write_samples(path, header(), radius, sheared(20, radius, false));
  {
    auto p = params(path);
    p.min_samples = 50;
    const size_t nv = run_and_check(p);
    VERBOSE("no contacts: %zu valid bins\n", nv);
    CHECK(nv > 10);
  }
  // a single snapshot: block errors need >= 2 blocks. average warns, /stderr holds NaN, and
  // then (NaN only where valid = 0) no bin may be valid.
  write_samples(path, header(), radius, sheared(1, radius, true));
  {
    auto p = params(path);
    Fields fl = compute_fields(p);
    CHECK(fl.blocks == 1);
    size_t nv = 0;
    for (auto v : fl.valid) nv += v;
    CHECK(nv == 0);
    write_fields(p, fl);
    check_contract(p.out);
    std::remove(p.out.c_str());
  }
  // two snapshots, ten blocks requested: two blocks are used, errors finite where valid
  write_samples(path, header(), radius, sheared(2, radius, true));
  {
    auto p = params(path);
    Fields fl = compute_fields(p);
    CHECK(fl.blocks == 2);
    CHECK(run_and_check(p) > 0);
  }
  std::remove(path.c_str());
}

TEST_CASE("bin size from 0.05 d to 100 d; zmin above the bed", "[extremes][average]") {
  const std::string path = tmp("bins.h5");
  std::vector<double> radius;
  write_samples(path, header(), radius, sheared(6, radius, true));
  for (double bin : {0.5, 1.0, 2.0, 5.0, 20.0, 100.0}) {
    auto p = params(path, bin);
    p.min_samples = 10;
    Fields fl = compute_fields(p);
    // volume is conserved on any grid: sum phi V = N V_p
    double vol = 0;
    for (size_t q = 0; q < fl.nr * fl.nz; ++q) {
      const double ph = fl.scalar["phi"][q];
      const size_t ir = q / fl.nz, iz = q % fl.nz;
      if (std::isfinite(ph))
        vol += ph * (2 * kPi / 3) * 0.5 *
               (fl.r_edges[ir + 1] * fl.r_edges[ir + 1] - fl.r_edges[ir] * fl.r_edges[ir]) *
               (fl.z_edges[iz + 1] - fl.z_edges[iz]);
    }
    CHECK(vol == Approx(radius.size() * 4.0 / 3.0 * kPi * std::pow(0.5 * d, 3)).epsilon(1e-10));
    const size_t nv = run_and_check(p);
    VERBOSE("bin %g d: %zu x %zu bins, %zu valid\n", bin, fl.nr, fl.nz, nv);
    INFO("bin " << bin << " d: " << fl.nr << " x " << fl.nz << " bins, " << nv << " valid");
    // at 0.5 d no bin holds a pair at separation d..2d in all three directions: nothing valid
    if (bin >= 2.0 && bin <= 20.0) CHECK(nv > 0);
  }
  // bins finer than a particle by more than 64 times in one direction are refused cleanly
  {
    auto p = params(path, 0.01);
    CHECK_THROWS_AS(compute_fields(p), vc::Error);
    auto r = vc::extremes::run_tool(
        "average", "--in " + path + " --out " + p.out + " --bin 0.01 --zmin 0 --quiet");
    INFO(r.err);
    CHECK(r.code == 1);
    CHECK(vc::extremes::count_lines(r.err) == 1);
    CHECK(r.err.find("average: error:") == 0);
    CHECK_FALSE(vc::extremes::exists(p.out));
    CHECK_FALSE(vc::extremes::exists(p.out + ".tmp"));
  }
  // zmin above the bed: nothing is valid; the tool says so
  {
    const std::string out = tmp("zmin.fields.h5");
    auto r =
        vc::extremes::run_tool("average", "--in " + path + " --out " + out +
                                              " --zmin 50 --strain-min 0 --min-samples 1 --quiet");
    INFO(r.err);
    VERBOSE("zmin 50 d: rc=%d stderr=%s\n", r.code, r.err.c_str());
    CHECK(r.err.find("valid") != std::string::npos);
    if (r.code == 0)
      CHECK(check_contract(out) == 0);
    else
      CHECK_FALSE(vc::extremes::exists(out));
    std::remove(out.c_str());
  }
  std::remove(path.c_str());
}
