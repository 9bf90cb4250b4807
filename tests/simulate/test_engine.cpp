// Engine-level behaviour: energy conservation and integrator order, free fall, moving walls
// (rotating cylinder, sweeping plate), contact history across neighbour-list rebuilds,
// determinism with threads.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>

#include "helpers.hpp"
#include "simulate/cell/rng.hpp"
#include "simulate/engine/engine.hpp"

using namespace vc::sim;
using namespace vc::sim::test;

namespace {
constexpr double R = 0.5e-3;

// 64 spheres on a 4x4x4 lattice in an 8 mm closed box with random velocities.
Engine gas(double dt_fraction, double e_rest, double mu, double gravity, int threads, bool poly) {
  Engine e(params(e_rest, mu, dt_fraction, poly ? 0.8 * R : R, gravity, 2e-4, threads));
  const double L = 8e-3;
  const double n[6][6] = {{0, 0, 0, 1, 0, 0},  {L, 0, 0, -1, 0, 0}, {0, 0, 0, 0, 1, 0},
                          {0, L, 0, 0, -1, 0}, {0, 0, 0, 0, 0, 1},  {0, 0, L, 0, 0, -1}};
  for (auto& w : n) {
    Wall wl = Wall::plane("w", w[0], w[1], w[2], w[3], w[4], w[5]);
    wl.friction = mu;
    e.add_wall(wl);
  }
  Rng rng(7);
  auto& p = e.particles();
  for (int k = 0; k < 64; ++k) {
    const double r = poly ? R * (0.8 + 0.4 * rng.uniform()) : R;
    p.add(1e-3 + 2e-3 * (k % 4), 1e-3 + 2e-3 * ((k / 4) % 4), 1e-3 + 2e-3 * (k / 16), r, kRho);
    p.vx[k] = 0.6 * (rng.uniform() - 0.5);
    p.vy[k] = 0.6 * (rng.uniform() - 0.5);
    p.vz[k] = 0.6 * (rng.uniform() - 0.5);
  }
  e.setup();
  return e;
}

// Sets the engine up and steps it until time t_end: the mean z-torque of the particles on wall k
// over the steps.
double mean_wall_torque(Engine& e, size_t k, double t_end) {
  e.setup();
  double torque = 0;
  long n = 0;
  while (e.time() < t_end) {
    e.step(1);
    torque += e.wall_loads()[k].torque_z;
    ++n;
  }
  return torque / n;
}

// Kinetic plus elastic Hertz energy ((8/15) E* sqrt(R*) delta^2.5 per contact, walls too).
double total_energy(const Engine& e) {
  const auto& p = e.particles();
  const double Es = e.params().law.E_star;
  double E = e.kinetic_energy();
  for (size_t i = 0; i < p.n_real; ++i) {
    for (size_t j = i + 1; j < p.n_real; ++j) {
      const double d = p.radius[i] + p.radius[j] -
                       std::sqrt(std::pow(p.x[i] - p.x[j], 2) + std::pow(p.y[i] - p.y[j], 2) +
                                 std::pow(p.z[i] - p.z[j], 2));
      if (d > 0)
        E += 8.0 / 15.0 * Es * std::sqrt(p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j])) *
             std::pow(d, 2.5);
    }
    for (const auto& w : e.walls()) {
      const WallHit h = wall_query(w, WallPose{}, p.x[i], p.y[i], p.z[i]);
      const double d = p.radius[i] - h.D;
      if (d > 0) E += 8.0 / 15.0 * Es * std::sqrt(p.radius[i]) * std::pow(d, 2.5);
    }
  }
  return E;
}

double energy_drift(double f) {
  Engine e = gas(f, 1.0, 0.0, 0.0, 1, false);
  const double E0 = total_energy(e);
  const long steps = static_cast<long>(std::lround(0.02 / e.dt()));
  double worst = 0;
  for (long s = 0; s < steps; s += 10) {
    e.step(10);
    worst = std::max(worst, std::fabs(total_energy(e) / E0 - 1));
  }
  return worst;
}
}  // namespace

TEST_CASE("elastic frictionless gas in a box: energy drift bounded, second order in dt",
          "[physics][integrator]") {
  const double e1 = energy_drift(0.2), e2 = energy_drift(0.1), e3 = energy_drift(0.05);
  INFO("max relative energy error over 0.02 s: f=0.2 "
       << e1 << ", f=0.1 " << e2 << ", f=0.05 " << e3 << "; orders " << std::log2(e1 / e2) << ", "
       << std::log2(e2 / e3));
  CHECK(e1 < 2e-3);
  CHECK(std::log2(e1 / e2) > 1.6);  // velocity Verlet: 2
  CHECK(std::log2(e2 / e3) > 1.6);
}

TEST_CASE("free fall: height and velocity exact until contact", "[physics][integrator]") {
  Engine e(params(0.8, 0.2, 0.2, R, 9.81));
  e.add_wall(Wall::plane("floor", 0, 0, 0, 0, 0, 1));
  auto& p = e.particles();
  const double z0 = 5e-3, v0 = 0.05, g = 9.81;
  p.add(0, 0, z0, R, kRho);
  p.vz[0] = v0;
  e.setup();
  double worst_z = 0, worst_v = 0;
  while (true) {
    e.step(1);
    const double t = e.time();
    if (p.z[0] < R) break;
    worst_z = std::max(worst_z, std::fabs(p.z[0] - (z0 + v0 * t - 0.5 * g * t * t)));
    worst_v = std::max(worst_v, std::fabs(p.vz[0] - (v0 - g * t)));
  }
  INFO("max deviation: z " << worst_z << " m, v " << worst_v << " m/s after " << e.steps_done()
                           << " steps");
  CHECK(worst_z < 1e-14);  // velocity Verlet is exact for a constant force (to rounding)
  CHECK(worst_v < 1e-13);
  CHECK(p.x[0] == 0.0);
  CHECK(p.wx[0] == 0.0);
}

TEST_CASE("a rotating cylinder drags a particle along until it rolls without slip",
          "[physics][walls]") {
  // A sphere bounced gently against the inside of a cylinder turning at omega. Friction
  // drags it along and spins it up; without rolling resistance the state it settles in is
  // rolling without slip against the wall: orbital speed + spin * arm = omega Rc (the
  // contact point moves with the wall), held against the wall by its centripetal force.
  const double Rc = 5e-3, omega = 10.0;
  Engine e(params(0.8, 0.2, 0.2, R));
  Wall w = Wall::cylinder("outer", Rc, true);
  w.omega = omega;
  w.friction = 0.2;
  e.add_wall(w);
  auto& p = e.particles();
  p.add(Rc - R - 1e-4, 0, 0, R, kRho);
  p.vx[0] = 0.02;  // gently towards the wall, no tangential motion, no spin
  const double torque = mean_wall_torque(e, 0, 3.0);
  const double rho = std::hypot(p.x[0], p.y[0]);
  const double vt = (p.x[0] * p.vy[0] - p.y[0] * p.vx[0]) / rho;
  const double slip = vt + p.wz[0] * (Rc - rho) - omega * Rc;
  INFO("orbital speed " << vt << " m/s, spin " << p.wz[0] << " rad/s, slip " << slip
                        << " m/s (wall speed " << omega * Rc << ")");
  CHECK(vt > 0.1 * omega * Rc);  // dragged along in the wall's direction
  CHECK(p.wz[0] > 0);            // and spun up the way rolling needs
  CHECK(std::fabs(slip) < 1e-3 * omega * Rc);
  CHECK(Rc - rho < R);  // in contact with the wall
  CHECK(Rc - rho > 0.99 * R);
  CHECK(torque < 0);  // the particle resists the wall's rotation on average
}

TEST_CASE("a rotating plate (blade) sweeps particles around", "[physics][walls]") {
  const double Rc = 6e-3, omega = 20.0;
  Engine e(params(0.8, 0.2, 0.2, R));
  Wall outer = Wall::cylinder("outer", Rc, true);
  e.add_wall(outer);
  Wall blade = Wall::plate("blade", 0.0, 0.0, 4.5e-3, 0.5e-3, -3e-3, 3e-3);
  blade.omega = omega;
  blade.vane = true;
  e.add_wall(blade);
  auto& p = e.particles();
  for (int k = 0; k < 8; ++k) {
    const double th = 0.6 + 0.65 * k;
    p.add(3e-3 * std::cos(th), 3e-3 * std::sin(th), 0, R, kRho);
  }
  const double torque = mean_wall_torque(e, 1, 1.0);
  double orbit = 0;
  for (size_t i = 0; i < p.n_real; ++i)
    orbit += (p.x[i] * p.vy[i] - p.y[i] * p.vx[i]) / (p.x[i] * p.x[i] + p.y[i] * p.y[i]) / p.n_real;
  INFO("mean orbital angular speed " << orbit << " (blade " << omega << "), mean blade torque "
                                     << torque);
  CHECK(orbit > 0.3 * omega);
  CHECK(orbit < 1.5 * omega);
  CHECK(torque < 0);  // the blade works against the particles it pushes
  for (size_t i = 0; i < p.n_real; ++i) CHECK(std::hypot(p.x[i], p.y[i]) < Rc);
}

TEST_CASE("tangential history survives neighbour-list rebuilds", "[unit][history]") {
  // a sticking oblique pair contact and a wall contact, integrated with a skin so small that
  // the lists are rebuilt every few steps, against a skin that never needs a rebuild
  auto run = [](double skin, long* rebuilds) {
    EngineParams pr = params(0.8, 0.2, 0.05, R, 0, skin);
    Engine e(pr);
    Wall w = Wall::plane("floor", 0, 0, 0, 0, 0, 1);
    e.add_wall(w);
    auto& p = e.particles();
    p.add(0, 0, R + 1e-7, R, kRho);  // falls onto the floor, slightly sliding
    p.add(3e-3, 0, 3 * R, R, kRho);  // collides obliquely with the next one
    p.add(3e-3 + 1.2e-3, 0.3e-3, 3 * R, R, kRho);
    p.vz[0] = -0.2;
    p.vx[0] = 0.01;
    p.vx[1] = 0.2;
    p.vy[1] = 0.005;
    e.setup();
    e.step(4000);
    *rebuilds = e.stats().rebuilds;
    std::vector<double> s;
    for (size_t id = 0; id < 3; ++id)
      for (size_t i = 0; i < 3; ++i)
        if (p.id[i] == id)
          for (double v : {p.vx[i], p.vy[i], p.vz[i], p.wx[i], p.wy[i], p.wz[i]}) s.push_back(v);
    return s;
  };
  long rb_small = 0, rb_big = 0;
  const auto a = run(2e-8, &rb_small), b = run(1e-3, &rb_big);
  INFO("rebuilds: small skin " << rb_small << ", large skin " << rb_big);
  CHECK(rb_small > 100);
  CHECK(rb_big <= 2);
  for (size_t k = 0; k < a.size(); ++k) CHECK(a[k] == Approx(b[k]).margin(1e-12).epsilon(1e-9));
  // the spins are nonzero: friction acted, so the comparison tests the carried springs
  CHECK(std::fabs(a[4]) > 1.0);
}

TEST_CASE("same thread count, same result: bit-identical runs with 2 threads",
          "[unit][determinism]") {
  auto run = [](int threads) {
    Engine e = gas(0.2, 0.8, 0.2, 9.81, threads, true);
    e.step(3000);
    std::vector<double> s;
    const auto& p = e.particles();
    s.resize(6 * p.n_real);
    for (size_t i = 0; i < p.n_real; ++i) {
      const size_t r = p.id[i];
      s[6 * r] = p.x[i];
      s[6 * r + 1] = p.y[i];
      s[6 * r + 2] = p.z[i];
      s[6 * r + 3] = p.vx[i];
      s[6 * r + 4] = p.wy[i];
      s[6 * r + 5] = p.wz[i];
    }
    return s;
  };
  const auto a = run(2), b = run(2), c = run(1);
  REQUIRE(a.size() == b.size());
  CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
  // another thread count sums forces in another order: close, not necessarily identical
  double worst = 0;
  for (size_t k = 0; k < a.size(); k += 6) worst = std::max(worst, std::fabs(a[k] - c[k]));
  INFO("max position difference 1 vs 2 threads: " << worst);
  CHECK(worst < 1e-3);
}

TEST_CASE("the bits do not depend on how the steps are handed to the engine",
          "[unit][determinism]") {
  // The steps of one Engine::step(n) call run in one parallel region, which ends before a
  // step that needs a rebuild and goes on after it (engine/forces.cpp): the same 2,000
  // steps in one call, in calls of one step and in calls of 7 give the same bits, rebuilds
  // and candidate builds included, at 1, 2 and 3 threads.
  for (int threads : {1, 2, 3}) {
    auto run = [threads](long per_call) {
      Engine e = gas(0.2, 0.8, 0.2, 9.81, threads, true);
      for (long done = 0; done < 2000; done += per_call) e.step(std::min(per_call, 2000 - done));
      const auto& p = e.particles();
      std::vector<double> s(7 * p.n_real);
      for (size_t i = 0; i < p.n_real; ++i) {
        const size_t r = p.id[i];
        const double v[7] = {p.x[i], p.y[i], p.z[i], p.vx[i], p.vz[i], p.wx[i], p.wz[i]};
        std::copy(v, v + 7, s.begin() + 7 * r);
      }
      s.push_back(e.time());
      s.push_back(double(e.stats().rebuilds));
      return s;
    };
    const auto whole = run(2000), ones = run(1), sevens = run(7);
    INFO(threads << " threads, " << whole.back() << " rebuilds");
    CHECK(whole.back() >= 5);  // (the runs cross rebuilds)
    REQUIRE(whole.size() == ones.size());
    REQUIRE(whole.size() == sevens.size());
    CHECK(std::memcmp(whole.data(), ones.data(), whole.size() * sizeof(double)) == 0);
    CHECK(std::memcmp(whole.data(), sevens.data(), whole.size() * sizeof(double)) == 0);
  }
}

TEST_CASE("forces and recorded contacts do not depend on the thread count", "[unit][threads]") {
  // a compressed frictional cluster (every lattice neighbour overlaps, spins and velocities
  // random): threads split the rows, each evaluates the pairs whose partner is in its rows
  // and adds the share of earlier threads' rows to a buffer that their owners add at the end
  // (with 8 threads on 600 rows, more threads than cores, some waiting for others that the
  // kernel has not run yet); the steps before the recorded one kick from the records; the
  // sums must be those of one thread to rounding, and the contacts recorded thread by thread
  // the same set
  auto run = [](int threads, size_t* ncontacts, double* fsum) {
    Engine e(params(0.5, 0.5, 0.2, R, 9.81, 2e-4, threads));
    e.add_wall(Wall::plane("bottom", 0, 0, 0, 0, 0, 1));
    Rng rng(11);
    auto& p = e.particles();
    const double a = 1.96 * R;
    for (int k = 0; k < 600; ++k) {
      p.add(a * (k % 10) + 0.05 * R * rng.uniform(), a * ((k / 10) % 6) + 0.05 * R * rng.uniform(),
            0.95 * R + a * (k / 60), R * (0.97 + 0.06 * rng.uniform()), kRho);
      p.vx[k] = 0.1 * (rng.uniform() - 0.5);
      p.wz[k] = 50 * (rng.uniform() - 0.5);
      p.wx[k] = 50 * (rng.uniform() - 0.5);
    }
    e.setup();
    e.step(3);  // springs loaded
    e.record_next();
    e.step(1);
    const auto& q = e.particles();
    std::vector<double> f(6 * q.n_real);
    for (size_t i = 0; i < q.n_real; ++i) {
      const size_t r = q.id[i];
      const double v[6] = {q.fx[i], q.fy[i], q.fz[i], q.tx[i], q.ty[i], q.tz[i]};
      for (int c = 0; c < 6; ++c) f[6 * r + c] = v[c];
    }
    *ncontacts = vc::sim::count(e.contacts());
    *fsum = 0;
    e.contacts().each([&](const vc::sim::ContactRecord* p, size_t n) {
      for (size_t k = 0; k < n; ++k) *fsum += std::fabs(p[k].f[2]);
    });
    return f;
  };
  size_t n1 = 0;
  double s1 = 0;
  const auto f1 = run(1, &n1, &s1);
  double scale = 0;
  for (double v : f1) scale = std::max(scale, std::fabs(v));
  REQUIRE(n1 > 1200);  // a dense cluster: most lattice neighbours touch
  for (int t : {2, 3, 4, 8}) {
    size_t n = 0;
    double s = 0;
    const auto f = run(t, &n, &s);
    double worst = 0;
    for (size_t k = 0; k < f.size(); ++k) worst = std::max(worst, std::fabs(f[k] - f1[k]));
    INFO(t << " threads: worst force/torque difference " << worst << " of " << scale);
    CHECK(worst <= 1e-12 * scale);
    CHECK(n == n1);
    CHECK(s == Approx(s1).epsilon(1e-12));
  }
}

TEST_CASE("recorded contacts made whole from compact records carry their geometry",
          "[unit][records]") {
  // The force pass keeps pair contacts as (rows, force) and ContactSpans makes them whole a
  // piece at a time when read: every record must then carry the geometry of its contact as
  // the particles are at that evaluation. A compressed cluster on a floor, ~5,500 contacts:
  // more than one piece of 4,096.
  Engine e(params(0.5, 0.5, 0.2, R, 9.81, 2e-4, 2));
  e.add_wall(Wall::plane("bottom", 0, 0, 0, 0, 0, 1));
  Rng rng(5);
  auto& p = e.particles();
  const double a = 1.96 * R;
  for (int k = 0; k < 2000; ++k)
    p.add(a * (k % 10) + 0.05 * R * rng.uniform(), a * ((k / 10) % 10) + 0.05 * R * rng.uniform(),
          0.95 * R + a * (k / 100), R * (0.97 + 0.06 * rng.uniform()), kRho);
  e.setup();
  e.step(3);
  e.record_next();
  e.step(1);
  const auto& q = e.particles();
  std::vector<size_t> row(q.n_real);
  for (size_t i = 0; i < q.n_real; ++i) row[q.id[i]] = i;
  const vc::sim::ContactSpans c = e.contacts();
  REQUIRE(count(c) == size_t(e.stats().pair_contacts + e.stats().wall_contacts));
  REQUIRE(count(c) > 4096);
  size_t pieces = 0, seen = 0, walls = 0, pulling = 0;
  double worst_branch = 0, worst_point = 0;
  std::vector<double> fsum(3 * q.n_real, 0.0);  // the contact forces on each particle, by id
  c.each([&](const vc::sim::ContactRecord* r, size_t n) {
    ++pieces;
    for (size_t k = 0; k < n; ++k, ++seen) {
      const size_t i = row[r[k].i];
      const double xi[3] = {q.x[i], q.y[i], q.z[i]};
      // the force is i's: never attractive along the branch vector (Fn >= 0), and with the
      // reaction on j (Newton's third law) the records add up to each particle's force
      double fb = 0;
      for (int d = 0; d < 3; ++d) {
        fb += r[k].f[d] * r[k].branch[d];
        fsum[3 * size_t(r[k].i) + d] += r[k].f[d];
        if (r[k].j >= 0) fsum[3 * size_t(r[k].j) + d] -= r[k].f[d];
      }
      pulling += fb > 0;
      if (r[k].j < 0) {  // the floor: the contact point on z = 0, the branch vector to it
        ++walls;
        worst_point = std::max(worst_point, std::fabs(r[k].point[2]));
        for (int d = 0; d < 3; ++d)
          worst_branch =
              std::max(worst_branch, std::fabs(r[k].branch[d] - (r[k].point[d] - xi[d])));
        continue;
      }
      const size_t j = row[r[k].j];
      const double xj[3] = {q.x[j], q.y[j], q.z[j]};
      double dist = 0;
      for (int d = 0; d < 3; ++d) {
        worst_branch = std::max(worst_branch, std::fabs(r[k].branch[d] - (xj[d] - xi[d])));
        dist += (xj[d] - xi[d]) * (xj[d] - xi[d]);
      }
      dist = std::sqrt(dist);
      const double ri = q.radius[i], rj = q.radius[j], delta = ri + rj - dist;
      CHECK(delta > 0);  // touching
      // the contact point: on the line of centres, r_i - delta/2 from i's centre
      for (int d = 0; d < 3; ++d)
        worst_point = std::max(
            worst_point,
            std::fabs(r[k].point[d] - (xi[d] + (ri - delta / 2) * (xj[d] - xi[d]) / dist)));
    }
  });
  CHECK(seen == count(c));
  CHECK(pieces >= 2);
  CHECK(pulling == 0);
  double worst_force = 0, scale = 0;
  for (size_t i = 0; i < q.n_real; ++i) {
    const size_t id = q.id[i];
    const double f[3] = {q.fx[i], q.fy[i], q.fz[i] + q.mass[i] * 9.81};  // less gravity
    for (int d = 0; d < 3; ++d) {
      worst_force = std::max(worst_force, std::fabs(fsum[3 * id + d] - f[d]));
      scale = std::max(scale, std::fabs(f[d]));
    }
  }
  INFO("worst force difference " << worst_force << " of " << scale);
  CHECK(worst_force <= 1e-12 * scale);
  CHECK(walls == size_t(e.stats().wall_contacts));
  CHECK(walls == 100);  // the bottom layer of 10 x 10 rests on the floor
  CHECK(worst_branch <= 1e-15);
  CHECK(worst_point <= 1e-15);
}

TEST_CASE("the cheap variants are chosen when physics is switched off", "[unit][variants]") {
  // a Mindlin part with zero friction everywhere runs as the frictionless law
  Engine a = gas(0.2, 1.0, 0.0, 0.0, 1, false);
  CHECK(a.variant() == "hertz+frictionless+walls");
  Engine b = gas(0.2, 0.8, 0.2, 9.81, 1, true);
  CHECK(b.variant() == "hertz+mindlin+gravity+walls");
  // no history storage without friction; the stride follows the law
  CHECK(a.history_size() == 0);
  CHECK(a.save_state().pairs.hist.empty());
  CHECK(b.history_size() == 3);
  CHECK(b.save_state().pairs.hist.size() == 3 * b.pair_list().j.size());
  // between rebuilds the history lives beside the contact candidates, not the list
  CHECK(b.pair_list().hist.empty());
}
