// The engine decomposed over MPI ranks (simulate/parallel/domain_mpi.hpp) against the same engine
// on one process, which every rank also runs for itself as the reference:
// - a sheared bed in a box split into slabs and a rotating bed in a periodic wedge split into
//   sectors, whose particles cross rank boundaries (and the wedge's seam) and carry their
//   springs along, follow the one-process trajectories to 1e-10 m over 600 steps;
// - a free cluster conserves linear momentum, and a free cluster in a wedge conserves
//   z-angular momentum, as well as on one process.
#include <mpi.h>

#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <memory>
#include <numeric>

#include "simulate/cell/rng.hpp"
#include "simulate/engine/engine.hpp"
#include "simulate/engine/wedge.hpp"
#include "simulate/parallel/domain_mpi.hpp"
#include "tests/simulate/helpers.hpp"

using namespace vc::sim;

namespace {

constexpr double kPi = 3.14159265358979323846;
using State = std::map<uint64_t, std::array<double, 10>>;  // id -> x v w, mass

int ranks() {
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

void rows(const Engine& e, std::vector<double>& out) {
  const Particles& p = e.particles();
  for (size_t i = 0; i < p.n_real; ++i) {
    const double v[11] = {double(p.id[i]), p.x[i],  p.y[i],  p.z[i],  p.vx[i],  p.vy[i],
                          p.vz[i],         p.wx[i], p.wy[i], p.wz[i], p.mass[i]};
    out.insert(out.end(), v, v + 11);
  }
}
State to_state(const std::vector<double>& b) {
  State s;
  for (size_t k = 0; k + 11 <= b.size(); k += 11) {
    std::array<double, 10> a;
    std::copy(b.begin() + k + 1, b.begin() + k + 11, a.begin());
    s[static_cast<uint64_t>(b[k])] = a;
  }
  return s;
}
State local_state(const Engine& e) {
  std::vector<double> b;
  rows(e, b);
  return to_state(b);
}
// every rank's real particles, on every rank
State global_state(const Engine& e) {
  std::vector<double> mine;
  rows(e, mine);
  int cnt = static_cast<int>(mine.size());
  std::vector<int> counts(ranks()), displ(counts.size());
  MPI_Allgather(&cnt, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  // where rank q's values start
  std::exclusive_scan(counts.begin(), counts.end(), displ.begin(), 0);
  std::vector<double> all(static_cast<size_t>(displ.back() + counts.back()));
  MPI_Allgatherv(mine.data(), cnt, MPI_DOUBLE, all.data(), counts.data(), displ.data(), MPI_DOUBLE,
                 MPI_COMM_WORLD);
  return to_state(all);
}

long sum_all(long v) {
  long r = 0;
  MPI_Allreduce(&v, &r, 1, MPI_LONG, MPI_SUM, MPI_COMM_WORLD);
  return r;
}

// the angle of (x, y) brought into [0, alpha) (wrap state differs between rebuilds)
void into_wedge(double alpha, double& x, double& y, double& vx, double& vy) {
  double phi = std::atan2(y, x);
  const double k = std::floor(phi / alpha);
  if (k == 0) return;
  const double a = -k * alpha, c = std::cos(a), s = std::sin(a);
  const double X = c * x - s * y, Y = s * x + c * y, VX = c * vx - s * vy, VY = s * vx + c * vy;
  x = X;
  y = Y;
  vx = VX;
  vy = VY;
}

// largest position difference between two complete states / m (wedge: modulo alpha)
double max_position_error(const State& a, const State& b, double alpha = 0) {
  REQUIRE(a.size() == b.size());
  double err = 0;
  for (const auto& [id, u] : a) {
    const auto it = b.find(id);
    REQUIRE(it != b.end());
    auto v = it->second;
    auto w = u;
    if (alpha > 0) {
      into_wedge(alpha, w[0], w[1], w[3], w[4]);
      into_wedge(alpha, v[0], v[1], v[3], v[4]);
    }
    err = std::max({err, std::fabs(w[0] - v[0]), std::fabs(w[1] - v[1]), std::fabs(w[2] - v[2])});
  }
  return err;
}

// A bed of beads (radii 0.45-0.55 mm) on a jittered simple-cubic lattice of spacing 1.05 mm,
// in x in (0, Lx), y in (0, Ly), z from 0.6 mm, nz layers; velocity from v(x, y, z). Neighbours
// overlap by up to 5 % of a radius: the bed starts in contact everywhere.
template <class V>
void lattice_bed(Engine& e, double Lx, double Ly, int nz, V vel, uint64_t seed) {
  Rng rng(seed);
  const double h = 1.05e-3;
  auto& p = e.particles();
  for (int k = 0; k < nz; ++k)
    for (double y = 0.6e-3; y < Ly - 0.55e-3; y += h)
      for (double x = 0.6e-3; x < Lx - 0.55e-3; x += h) {
        const double r = 0.45e-3 + 0.1e-3 * rng.uniform();
        const double px = x + 0.02e-3 * (rng.uniform() - 0.5);
        const double py = y + 0.02e-3 * (rng.uniform() - 0.5);
        const double pz = 0.6e-3 + k * h + 0.02e-3 * (rng.uniform() - 0.5);
        const size_t i = p.add(px, py, pz, r, test::kRho);
        const auto v = vel(px, py, pz, rng);
        p.vx[i] = v[0];
        p.vy[i] = v[1];
        p.vz[i] = v[2];
      }
}

EngineParams bed_params() {
  // friction on, so that springs live across many steps and must follow migrating rows
  return test::params(0.8, 0.5, 0.2, 0.4e-3, 9.81, 1e-4);
}
double cutoff_of(const EngineParams& prm) { return 2 * 0.6e-3 + prm.skin; }

void box_walls(Engine& e, double Lx, double Ly, double Lz) {
  Wall w[6] = {Wall::plane("x0", 0, 0, 0, 1, 0, 0),     Wall::plane("x1", Lx, 0, 0, -1, 0, 0),
               Wall::plane("y0", 0, 0, 0, 0, 1, 0),     Wall::plane("y1", 0, Ly, 0, 0, -1, 0),
               Wall::plane("bottom", 0, 0, 0, 0, 0, 1), Wall::plane("top", 0, 0, Lz, 0, 0, -1)};
  for (auto& x : w) {
    x.friction = 0.3;
    e.add_wall(x);
  }
}

// Splits the periodic wedge of period P (seams at rest) into one sector per rank: the
// domain layer, with the wedge's own layer for its wrap; arc: radius of the width check.
void decompose_wedge(Engine& e, int P, double arc, double cut) {
  Decomposition d;
  d.kind = Decomposition::Kind::Sectors;
  d.parts = ranks();
  d.span = 2 * kPi / P;
  d.period = P;
  d.arc_radius = arc;
  d.cutoff = cut;
  REQUIRE(d.check().empty());
  e.set_ghost_layer(std::make_unique<DomainGhosts>(
      MPI_COMM_WORLD, d, std::make_unique<WedgeGhosts>(P, 0.0, 0.0, cut), true));
}

}  // namespace

TEST_CASE("a sheared bed split into slabs follows the one-process trajectories", "[mpi]") {
  const double Lx = 20e-3, Ly = 6e-3, Lz = 12e-3;
  const EngineParams prm = bed_params();
  // shear along x (crossing the slab boundaries at Lx / K), a stir in z
  auto vel = [](double, double, double z, Rng& rng) {
    return std::array<double, 3>{0.8 * (z / 6e-3 - 0.5) + 0.1 * (rng.uniform() - 0.5),
                                 0.1 * (rng.uniform() - 0.5), 0.2 * (rng.uniform() - 0.5)};
  };
  auto build = [&](Engine& e) {
    box_walls(e, Lx, Ly, Lz);
    lattice_bed(e, Lx, Ly, 5, vel, 7);
  };
  Engine ref(prm);
  build(ref);
  ref.setup();
  Engine dd(prm);
  build(dd);
  Decomposition d;
  d.kind = Decomposition::Kind::Slabs;
  d.parts = ranks();
  d.lo = 0;
  d.hi = Lx;
  d.cutoff = cutoff_of(prm);
  REQUIRE(d.check().empty());
  auto layer = std::make_unique<DomainGhosts>(MPI_COMM_WORLD, d, nullptr, true);
  const DomainGhosts* g = layer.get();
  dd.set_ghost_layer(std::move(layer));
  dd.setup();
  const State start = global_state(dd);
  REQUIRE(start.size() == ref.particles().n_real);
  std::map<uint64_t, int> first_owner;
  for (const auto& [id, s] : start) first_owner[id] = d.owner(s[0], s[1], s[2], 0);
  long ghost_contacts = 0;
  for (int k = 0; k < 6; ++k) {
    ref.step(100);
    dd.step(100);
    ghost_contacts += sum_all(dd.stats().ghost_contacts);
  }
  const State a = local_state(ref), b = global_state(dd);
  long moved = 0;
  for (const auto& [id, s] : b) moved += d.owner(s[0], s[1], s[2], 0) != first_owner[id];
  INFO("rebuilds " << ref.stats().rebuilds << " / " << dd.stats().rebuilds << ", ghosts "
                   << g->ghosts() << ", particles that changed rank " << moved);
  CHECK(dd.stats().rebuilds == ref.stats().rebuilds);
  if (ranks() > 1) {
    CHECK(moved > 10);
    CHECK(g->ghosts() > 0);
    CHECK(ghost_contacts > 0);
  }
  const double err = max_position_error(a, b);
  INFO("largest position difference " << err << " m");
  CHECK(err < 1e-10);
}

TEST_CASE("a rotating bed in a periodic wedge split into sectors follows one process", "[mpi]") {
  // a wedge of 120 degrees (period 3) between a shaft and an outer cylinder; the bed turns
  // at ~60 rad/s, so particles cross the sector boundary and wrap at the seam
  const int P = 3;
  const double alpha = 2 * kPi / P, Ro = 12e-3, Rs = 2e-3;
  const EngineParams prm = bed_params();
  const double cut = cutoff_of(prm);
  auto build = [&](Engine& e) {
    Wall bottom = Wall::plane("bottom", 0, 0, 0, 0, 0, 1);
    Wall outer = Wall::cylinder("outer", Ro, true);
    Wall shaft = Wall::cylinder("shaft", Rs, false);
    for (Wall* w : {&bottom, &outer, &shaft}) {
      w->friction = 0.3;
      e.add_wall(*w);
    }
    Rng rng(11);
    auto& p = e.particles();
    const double h = 1.05e-3;
    for (int k = 0; k < 4; ++k)
      for (double r = Rs + 0.6e-3; r < Ro - 0.6e-3; r += h) {
        const int m = static_cast<int>(std::floor(alpha * r / h));
        for (int q = 0; q < m; ++q) {
          const double phi = (q + 0.5) * alpha / m;
          const double rad = 0.45e-3 + 0.1e-3 * rng.uniform();
          const size_t i =
              p.add(r * std::cos(phi), r * std::sin(phi), 0.6e-3 + k * h, rad, test::kRho);
          const double w = 60.0 * (1 + 0.2 * (rng.uniform() - 0.5));
          p.vx[i] = -w * p.y[i];
          p.vy[i] = w * p.x[i];
          p.vz[i] = 0.1 * (rng.uniform() - 0.5);
        }
      }
  };
  Engine ref(prm);
  build(ref);
  ref.set_ghost_layer(std::make_unique<WedgeGhosts>(P, 0.0, 0.0, cut));
  ref.setup();
  Engine dd(prm);
  build(dd);
  decompose_wedge(dd, P, 6e-3, cut);
  dd.setup();
  for (int k = 0; k < 6; ++k) {
    ref.step(100);
    dd.step(100);
  }
  const State a = local_state(ref), b = global_state(dd);
  INFO("wraps " << ref.stats().wraps << " / " << sum_all(dd.stats().wraps));
  CHECK(ref.stats().wraps > 10);
  CHECK(sum_all(dd.stats().wraps) == ref.stats().wraps);
  CHECK(sum_all(dd.stats().lost_springs) == ref.stats().lost_springs);
  const double err = max_position_error(a, b, alpha);
  INFO("largest position difference " << err << " m");
  CHECK(err < 1e-10);
}

namespace {
// total linear momentum of a complete state
std::array<double, 3> momentum(const State& s) {
  std::array<double, 3> m{0, 0, 0};
  for (const auto& [id, u] : s)
    for (int c = 0; c < 3; ++c) m[c] += u[9] * u[3 + c];
  return m;
}
}  // namespace

TEST_CASE("a free cluster across slabs conserves momentum as on one process", "[mpi]") {
  // no walls, no gravity: colliding beads with friction, spin exchanged at every contact
  EngineParams prm = bed_params();
  prm.gravity = 0;
  auto vel = [](double x, double, double z, Rng& rng) {
    return std::array<double, 3>{-2.0 * (x - 5e-3) + 0.3 * (rng.uniform() - 0.5),
                                 0.3 * (rng.uniform() - 0.5), -2.0 * (z - 3e-3)};
  };
  auto build = [&](Engine& e) { lattice_bed(e, 10e-3, 5e-3, 4, vel, 3); };
  Engine ref(prm), dd(prm);
  build(ref);
  build(dd);
  ref.setup();
  Decomposition d;
  d.parts = ranks();
  d.lo = 0;
  d.hi = 10e-3;
  d.cutoff = cutoff_of(prm);
  dd.set_ghost_layer(std::make_unique<DomainGhosts>(MPI_COMM_WORLD, d, nullptr, true));
  dd.setup();
  const auto p0 = momentum(local_state(ref));
  double scale = 0;
  for (const auto& [id, u] : local_state(ref))
    scale += u[9] * std::sqrt(u[3] * u[3] + u[4] * u[4] + u[5] * u[5]);
  ref.step(600);
  dd.step(600);
  const auto pr = momentum(local_state(ref)), pd = momentum(global_state(dd));
  for (int c = 0; c < 3; ++c) {
    INFO("component " << c << ": one process " << (pr[c] - p0[c]) / scale << ", decomposed "
                      << (pd[c] - p0[c]) / scale);
    CHECK(std::fabs(pr[c] - p0[c]) < 1e-12 * scale);
    CHECK(std::fabs(pd[c] - p0[c]) < 1e-12 * scale);
  }
}

TEST_CASE("a free cluster in a decomposed wedge conserves z-angular momentum", "[mpi]") {
  const int P = 4;
  const double alpha = 2 * kPi / P;
  EngineParams prm = bed_params();
  prm.gravity = 0;
  const double cut = cutoff_of(prm);
  // a compressing ring of beads inside the wedge, turning
  auto build = [&](Engine& e) {
    Rng rng(5);
    auto& p = e.particles();
    for (int k = 0; k < 3; ++k)
      for (double r = 4e-3; r < 9e-3; r += 1.05e-3) {
        const int m = static_cast<int>(std::floor(alpha * r / 1.05e-3));
        for (int q = 0; q < m; ++q) {
          const double phi = (q + 0.5) * alpha / m;
          const size_t i = p.add(r * std::cos(phi), r * std::sin(phi), 1e-3 + k * 1.05e-3,
                                 0.45e-3 + 0.1e-3 * rng.uniform(), test::kRho);
          const double vr = -3.0 * (r - 6.5e-3), w = 40.0;
          p.vx[i] = vr * std::cos(phi) - w * p.y[i];
          p.vy[i] = vr * std::sin(phi) + w * p.x[i];
          p.vz[i] = -1.0 * (p.z[i] - 2.2e-3);
        }
      }
  };
  // orbital part from the complete state, spin part from this rank's rows (summed below)
  auto lz = [](const State& s, const Engine& e) {
    double L = 0, spin = 0;
    for (const auto& [id, u] : s) L += u[9] * (u[0] * u[4] - u[1] * u[3]);
    const Particles& p = e.particles();
    for (size_t i = 0; i < p.n_real; ++i) spin += p.inertia[i] * p.wz[i];
    return std::array<double, 2>{L, spin};
  };
  Engine ref(prm), dd(prm);
  build(ref);
  build(dd);
  ref.set_ghost_layer(std::make_unique<WedgeGhosts>(P, 0.0, 0.0, cut));
  ref.setup();
  decompose_wedge(dd, P, 6.5e-3, cut);
  dd.setup();
  auto total = [&](const Engine& e, bool global) {
    const State s = global ? global_state(e) : local_state(e);
    const auto l = lz(s, e);
    double spin = l[1], all = 0;
    if (global)
      MPI_Allreduce(&spin, &all, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    else
      all = spin;
    return l[0] + all;
  };
  const double L0 = total(ref, false);
  ref.step(600);
  dd.step(600);
  const double Lr = total(ref, false), Ld = total(dd, true);
  INFO("relative drift: one process " << (Lr - L0) / L0 << ", decomposed " << (Ld - L0) / L0
                                      << ", wraps " << ref.stats().wraps);
  CHECK(ref.stats().wraps > 0);
  CHECK(std::fabs(Lr - L0) < 1e-12 * std::fabs(L0));
  CHECK(std::fabs(Ld - L0) < 1e-12 * std::fabs(L0));
}
