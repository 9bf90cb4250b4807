// The rotational-periodic wedge (simulate/engine/wedge.hpp): ghosts across the seams, wrapping with
// the contact springs carried along, z-angular momentum conservation. Reference: the same particles
// in the full cell (all periodic copies real, no ghosts) or in free space.
#include <catch2/catch.hpp>

#include <cmath>
#include <memory>

#include "helpers.hpp"
#include "simulate/cell/rng.hpp"
#include "simulate/engine/engine.hpp"
#include "simulate/engine/wedge.hpp"

using namespace vc::sim;
using namespace vc::sim::test;

namespace {
constexpr double R = 0.5e-3, kTwoPi = 6.283185307179586;

double Lz(const Engine& e) {
  const auto& p = e.particles();
  double L = 0;
  for (size_t i = 0; i < p.n_real; ++i)
    L += p.mass[i] * (p.x[i] * p.vy[i] - p.y[i] * p.vx[i]) + p.inertia[i] * p.wz[i];
  return L;
}

// Distance between wedge particle (row i of w) and the nearest periodic copy of reference row
// j of r (rotations by k alpha), and the k found.
double image_distance(const Engine& w, size_t i, const Engine& r, size_t j, int period,
                      int* kbest) {
  const auto& a = w.particles();
  const auto& b = r.particles();
  double best = 1e300;
  for (int k = 0; k < period; ++k) {
    const double t = kTwoPi * k / period, c = std::cos(t), s = std::sin(t);
    const double x = c * b.x[j] - s * b.y[j], y = s * b.x[j] + c * b.y[j];
    const double d = std::hypot(std::hypot(a.x[i] - x, a.y[i] - y), a.z[i] - b.z[j]);
    if (d < best) {
      best = d;
      *kbest = k;
    }
  }
  return best;
}
// A frictional cluster straddling the seam at angle 0, squeezed together by a converging
// velocity field (many contacts, several across the seam): positions, velocities, radii.
struct Cluster {
  std::vector<double> X, Y, Z, VX, VY, VZ, RR;
};
Cluster seam_cluster() {
  Cluster k;
  Rng rng(11);
  const double cx = 6e-3, cy = 0;
  for (int a = 0; a < 4; ++a)
    for (int b = -3; b < 3; ++b)
      for (int c = 0; c < 3; ++c) {
        const double x = cx + (a - 1.5) * 1.1e-3, y = cy + (b + 0.5) * 1.1e-3, z = c * 1.1e-3;
        k.X.push_back(x);
        k.Y.push_back(y);
        k.Z.push_back(z);
        k.RR.push_back(R * (0.85 + 0.15 * rng.uniform()));
        // converging at 0.25 m/s per mm from the centre, plus noise
        k.VX.push_back(-250 * (x - cx) + 0.05 * (rng.uniform() - 0.5));
        k.VY.push_back(-250 * (y - cy) + 0.05 * (rng.uniform() - 0.5));
        k.VZ.push_back(-250 * (z - 1.1e-3));
      }
  return k;
}
}  // namespace

TEST_CASE("a contact crossing the seam keeps its tangential spring and conserves Lz",
          "[physics][wedge]") {
  // Two spheres collide obliquely (normal along the seam ray x, tangential slip along z, spin)
  // while both drift across the seam y = 0 at 1 m/s. A tiny skin forces rebuilds (and so
  // wraps) during the contact: first one sphere is wrapped to the far seam (the contact
  // becomes a ghost pair), then the other (a real pair again). The reference is the same pair
  // in free space: the wedge must reproduce it up to the rotation, spring included.
  const int P = 3;
  auto setup = [&](Engine& e) {
    auto& p = e.particles();
    p.add(10.0e-3, 0.02e-3, 0, R, kRho);                         // crosses y = 0 after ~5 steps
    p.add(10.0e-3 + 1.9 * R - 1e-7, 0.06e-3, 0, 0.9 * R, kRho);  // touching; crosses after ~14
    p.vx[0] = 0.05;
    p.vx[1] = -0.05;
    p.vy[0] = p.vy[1] = -1.0;
    p.vz[0] = 0.03;
    p.vz[1] = -0.02;
    p.wy[0] = 20;
    p.wz[1] = -30;
  };
  Engine ref(params(0.8, 0.3, 0.2, 0.9 * R, 0, 2e-6));
  setup(ref);
  ref.setup();
  Engine w(params(0.8, 0.3, 0.2, 0.9 * R, 0, 2e-6));
  setup(w);
  w.set_ghost_layer(std::make_unique<WedgeGhosts>(P, 0.0, 0.0, 2 * R + 2e-6));
  w.setup();
  const double L0 = Lz(w);
  REQUIRE(std::fabs(L0 - Lz(ref)) < 1e-12 * std::fabs(L0));
  long ghost_steps = 0, contact_steps = 0;
  double worst_pos = 0, worst_f = 0, max_f = 0, worst_L = 0;
  for (int s = 0; s < 400; ++s) {
    w.step(1);
    ref.step(1);
    ghost_steps += w.stats().ghost_contacts > 0;
    contact_steps += ref.stats().pair_contacts > 0;
    for (uint64_t id = 0; id < 2; ++id) {
      const size_t i = row_of(w, id), j = row_of(ref, id);
      int k = 0;
      worst_pos = std::max(worst_pos, image_distance(w, i, ref, j, P, &k));
      // force on the particle (normal + spring + dashpot), rotated back by k alpha
      const auto& a = w.particles();
      const auto& b = ref.particles();
      const double t = kTwoPi * k / P, c = std::cos(t), sn = std::sin(t);
      const double fx = c * b.fx[j] - sn * b.fy[j], fy = sn * b.fx[j] + c * b.fy[j];
      worst_f =
          std::max(worst_f, std::hypot(std::hypot(a.fx[i] - fx, a.fy[i] - fy), a.fz[i] - b.fz[j]));
      max_f = std::max(max_f, std::hypot(b.fx[j], b.fz[j]));
    }
    worst_L = std::max(worst_L, std::fabs(Lz(w) / L0 - 1));
  }
  INFO("contact steps " << contact_steps << ", steps with a seam contact " << ghost_steps
                        << ", wraps " << w.stats().wraps << ", rebuilds " << w.stats().rebuilds
                        << "; worst position error " << worst_pos << " m, force error " << worst_f
                        << " N of " << max_f << " N, Lz drift " << worst_L);
  REQUIRE(contact_steps > 10);
  CHECK(ghost_steps > 3);       // part of the contact was across the seam
  CHECK(w.stats().wraps >= 2);  // both spheres were wrapped
  CHECK(w.stats().lost_springs == 0);
  CHECK(worst_pos < 1e-12);
  CHECK(worst_f < 1e-9 * max_f);  // the spring survived the wraps
  CHECK(worst_L < 1e-12);         // z-angular momentum is the conserved quantity

  SECTION("dropping the spring at a wrap would be seen") {
    // the same pair without friction gives forces that differ from the frictional ones by
    // far more than the tolerance above: the comparison is sensitive to the spring
    Engine nf(params(0.8, 0.0, 0.2, 0.9 * R, 0, 2e-6));
    setup(nf);
    nf.setup();
    Engine rf(params(0.8, 0.3, 0.2, 0.9 * R, 0, 2e-6));
    setup(rf);
    rf.setup();
    double diff = 0;
    for (int s = 0; s < 400; ++s) {
      nf.step(1);
      rf.step(1);
      diff = std::max(
          diff, std::fabs(nf.particles().fz[row_of(nf, 0)] - rf.particles().fz[row_of(rf, 0)]));
    }
    CHECK(diff > 1e-3 * max_f);
  }
}

TEST_CASE("wedge with ghosts evolves as the full cell of its periodic copies", "[physics][wedge]") {
  // A frictional cluster straddling the seam of a 3-period wedge, squeezed together by a
  // converging velocity field (many contacts, several across the seam). Full cell: the 3
  // rotated copies as real particles, no ghosts. Every wedge particle must follow one copy
  // of its reference particle (to rounding, amplified by the collisions).
  const int P = 3;
  const double alpha = kTwoPi / P;
  const auto [X, Y, Z, VX, VY, VZ, RR] = seam_cluster();
  const size_t n = X.size();
  auto prm = params(0.7, 0.4, 0.2, 0.85 * R, 0, 1e-5);
  Engine full(prm), w(prm);
  for (int k = 0; k < P; ++k) {
    const double c = std::cos(k * alpha), s = std::sin(k * alpha);
    for (size_t i = 0; i < n; ++i) {
      const size_t r =
          full.particles().add(c * X[i] - s * Y[i], s * X[i] + c * Y[i], Z[i], RR[i], kRho);
      full.particles().vx[r] = c * VX[i] - s * VY[i];
      full.particles().vy[r] = s * VX[i] + c * VY[i];
      full.particles().vz[r] = VZ[i];
    }
  }
  for (size_t i = 0; i < n; ++i) {
    w.particles().add(X[i], Y[i], Z[i], RR[i], kRho);
    w.particles().vx[i] = VX[i];
    w.particles().vy[i] = VY[i];
    w.particles().vz[i] = VZ[i];
  }
  w.set_ghost_layer(std::make_unique<WedgeGhosts>(P, 0.0, 0.0, 2 * R + 1e-5));
  full.setup();
  w.setup();
  const double L0 = Lz(w);
  double worst = 0, worst_L = 0;
  long seam_contacts = 0, max_contacts = 0;
  for (int s = 0; s < 1500; ++s) {
    w.step(1);
    full.step(1);
    seam_contacts = std::max(seam_contacts, w.stats().ghost_contacts);
    max_contacts = std::max(max_contacts, w.stats().pair_contacts);
    worst_L = std::max(worst_L, std::fabs(Lz(w) - L0));
  }
  for (size_t id = 0; id < n; ++id) {
    int k = 0;
    worst = std::max(worst, image_distance(w, row_of(w, id), full, row_of(full, id), P, &k));
  }
  // full cell: the 3 copies hold 3 x the wedge's Lz
  INFO("max pair contacts " << max_contacts << ", max seam contacts " << seam_contacts << ", wraps "
                            << w.stats().wraps << ", worst position error " << worst
                            << " m, Lz change " << worst_L << " (Lz scale " << std::fabs(L0)
                            << "), full/wedge Lz " << Lz(full) / Lz(w));
  REQUIRE(max_contacts > 20);
  CHECK(seam_contacts > 4);
  CHECK(w.stats().wraps > 0);
  CHECK(worst < 1e-9);  // 1e-6 d after 1500 steps of collisions
  CHECK(Lz(full) / Lz(w) == Approx(3.0).epsilon(1e-9));
  CHECK(worst_L < 1e-10 * (std::fabs(L0) + 1e-12));
}

TEST_CASE("a wedge's seam contacts do not depend on the thread count",
          "[physics][wedge][threads]") {
  // The seam cluster on 1, 3 and 4 threads, in calls of 15 steps (each thread moves the seam
  // images of its own rows, and writes the records that other threads read before they read
  // them; with 72 particles a thread holds ~20 rows, so the rows other threads reach span
  // several threads). The sums differ only in the order of the threads' buffers: positions
  // must agree to rounding, amplified by 1,500 steps of collisions.
  const int P = 3;
  const auto k = seam_cluster();
  auto run = [&](int threads, long* seam, long* wraps) {
    Engine w(params(0.7, 0.4, 0.2, 0.85 * R, 0, 1e-5, threads));
    for (size_t i = 0; i < k.X.size(); ++i) {
      w.particles().add(k.X[i], k.Y[i], k.Z[i], k.RR[i], kRho);
      w.particles().vx[i] = k.VX[i];
      w.particles().vy[i] = k.VY[i];
      w.particles().vz[i] = k.VZ[i];
    }
    w.set_ghost_layer(std::make_unique<WedgeGhosts>(P, 0.0, 0.0, 2 * R + 1e-5));
    w.setup();
    *seam = 0;
    for (int s = 0; s < 100; ++s) {
      w.step(15);
      *seam = std::max(*seam, w.stats().ghost_contacts);
    }
    *wraps = w.stats().wraps;
    return w;
  };
  long seam1 = 0, wraps1 = 0;
  const Engine one = run(1, &seam1, &wraps1);
  REQUIRE(seam1 > 4);
  REQUIRE(wraps1 > 0);
  for (int t : {3, 4}) {
    long seam = 0, wraps = 0;
    const Engine w = run(t, &seam, &wraps);
    double worst = 0;
    for (uint64_t id = 0; id < k.X.size(); ++id) {
      const auto &a = w.particles(), &b = one.particles();
      const size_t i = row_of(w, id), j = row_of(one, id);
      worst = std::max(worst,
                       std::hypot(std::hypot(a.x[i] - b.x[j], a.y[i] - b.y[j]), a.z[i] - b.z[j]));
    }
    INFO(t << " threads: seam contacts " << seam << " (1 thread " << seam1 << "), wraps " << wraps
           << ", worst position difference " << worst << " m");
    CHECK(worst < 1e-12);  // measured 6e-16 m (2026-12-22); 1e-9 d
    CHECK(wraps == wraps1);
  }
}
