#include "simulate/cell/scene_engine.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "error.hpp"
#include "format.hpp"
#include "simulate/cell/cell.hpp"
#include "simulate/contact/scene_law.hpp"
#include "simulate/parallel/domain_mpi.hpp"
#include "simulate/run/guards.hpp"

namespace vc::sim {

namespace {

int thread_count(const Scene& s) {
  int t = s.run.threads > 0 ? s.run.threads : omp_get_max_threads();
  omp_set_dynamic(0);
  // (the engine's threads wait for each other by count: a smaller team would wait forever)
  const int limit = std::max(1, omp_get_thread_limit());
  if (t > limit) {
    warn("simulate", "run.threads = " + std::to_string(t) + " is above OMP_THREAD_LIMIT = " +
                         std::to_string(limit) + ": running " + std::to_string(limit));
    t = limit;
  }
  return std::max(1, t);
}

}  // namespace

SampleAttrs sample_attrs(const Scene& s, const Engine& e, double speed) {
  SampleAttrs a;
  a.kind = s.geometry.kind;
  a.speed = speed;
  a.omega = 0;
  a.d_mean = s.particles.d_mean;
  a.rho_p = s.particles.density;
  a.gravity = s.run.gravity;
  // Ri, Ro, blades describe a vane cell; other kinds have none (0)
  a.Ri = 0;
  a.Ro = 0;
  a.blades = 0;
  a.wedge_angle = 2 * kPi;
  make_cell(s)->attrs(a, s, speed);
  a.dt = e.dt();
  const Particles& P = e.particles();
  for (size_t i = 0; i < P.n_real; ++i) a.fixed_particles += P.fixed(i);
  return a;
}

void check_scene(const Scene& s) {
  validate(s);
  (void)contact_law(s);  // unknown part names, parameters out of range, impossible combinations
  make_cell(s)->check_scene(s);
  if (s.run.dt_fraction > kMaxDtFraction)
    throw Error("run.dt_fraction = " + fmt("%g", s.run.dt_fraction) +
                " is beyond the stability limit of the integrator (must be <= " +
                fmt("%g", kMaxDtFraction) + "; 0.2 is the default)");
}

void add_scene_walls(Engine& e, const Scene& s, double speed) {
  make_cell(s)->add_walls(e, s, speed, 0.5 * s.particles.d_mean * (1 + s.particles.polydispersity));
}

namespace {

// The real rows of a state as an initial state (in row order).
InitState rows_of(const Particles& P) {
  InitState in;
  const auto n = static_cast<std::ptrdiff_t>(P.n_real);
  in.x.assign(P.x.begin(), P.x.begin() + n);
  in.y.assign(P.y.begin(), P.y.begin() + n);
  in.z.assign(P.z.begin(), P.z.begin() + n);
  in.vx.assign(P.vx.begin(), P.vx.begin() + n);
  in.vy.assign(P.vy.begin(), P.vy.begin() + n);
  in.vz.assign(P.vz.begin(), P.vz.begin() + n);
  in.wx.assign(P.wx.begin(), P.wx.begin() + n);
  in.wy.assign(P.wy.begin(), P.wy.begin() + n);
  in.wz.assign(P.wz.begin(), P.wz.begin() + n);
  in.radius.assign(P.radius.begin(), P.radius.begin() + n);
  return in;
}

}  // namespace

std::unique_ptr<Engine> build_engine(const Scene& s, const InitState& init, double speed,
                                     bool replicated) {
  const size_t n = init.size();
  if (n == 0) throw Error("no particles to simulate");
  double rmin = init.radius[0];
  for (double r : init.radius) rmin = std::min(rmin, r);
  EngineParams prm;
  prm.law = contact_law(s);
  prm.dt = time_step(s, rmin);
  prm.skin = s.run.skin * s.particles.d_mean;
  make_cell(s)->gravity(s, prm.gravity, prm.gravity_x);
  prm.threads = thread_count(s);
  auto e = std::make_unique<Engine>(prm);
  Particles& p = e->particles();
  for (size_t i = 0; i < n; ++i) {
    p.add(init.x[i], init.y[i], init.z[i], init.radius[i], s.particles.density);
    p.vx[i] = init.vx[i];
    p.vy[i] = init.vy[i];
    p.vz[i] = init.vz[i];
    p.wx[i] = init.wx[i];
    p.wy[i] = init.wy[i];
    p.wz[i] = init.wz[i];
  }
  for (size_t i = 0; i < init.fixed_count; ++i) p.fix(i);  // (a chute's base)
  double rmax = 0.5 * s.particles.d_mean * (1 + s.particles.polydispersity);
  for (double r : init.radius) rmax = std::max(rmax, r);
  make_cell(s)->add_walls(*e, s, speed, rmax);
#ifdef VC_MPI
  // one domain per rank (docs/DESIGN.md §5 "Domains"): the domain layer replaces the wedge's
  // ghost layer and uses its wrap; every rank holds every particle until the first rebuild
  if (const int ranks = mpi_ranks(); ranks > 1) {
    const Decomposition d = make_cell(s)->domains(s, speed, rmax, ranks);
    auto wedge = d.kind == Decomposition::Kind::Sectors && d.period > 1
                     ? std::make_unique<WedgeGhosts>(d.period, d.omega, d.beta0, d.cutoff)
                     : nullptr;
    e->set_ghost_layer(
        std::make_unique<DomainGhosts>(MPI_COMM_WORLD, d, std::move(wedge), replicated));
  }
#endif
  if (s.run.dt_fraction > kWarnDtFraction)
    warn("simulate", "run.dt_fraction = " + fmt("%g", s.run.dt_fraction) +
                         " is large; results may be inaccurate (0.2 is the default)");
  return e;
}

std::unique_ptr<Engine> make_engine(const Scene& s, const InitState& init_in, double speed) {
  check_scene(s);
  if (!std::isfinite(speed)) throw Error("--speed must be a finite number");
  check_init_scene(s, init_in.scene_toml, "init file");
  InitState init = init_in;
  make_cell(s)->place_initial(init, s);  // the cell at t = 0 (vane: turned back by its angle)
  return build_engine(s, init, speed);
}

std::unique_ptr<Engine> resume_engine(const Scene& s, const EngineState& st, double speed,
                                      const std::string& source) {
  check_scene(s);
  if (!std::isfinite(speed)) throw Error("--speed must be a finite number");
  // the rows of the checkpoint as they are: restore_state() replaces them anyway, but the
  // radii fix the time step and the wedge's ghost cutoff exactly as at the fresh start
  // (decomposed: this rank's rows only)
  auto e = build_engine(s, rows_of(st.particles), speed, false);
  e->restore_state(st);
  check_state_in_cell(*e, source);
  return e;
}

std::unique_ptr<Engine> rejoin_engine(const Scene& s, const std::vector<EngineState>& pieces,
                                      double speed, const std::string& source) {
  check_scene(s);
  if (!std::isfinite(speed)) throw Error("--speed must be a finite number");
  // every rank every particle, split at setup
  auto e = build_engine(s, rows_of(Engine::join_particles(pieces)), speed);
  e->setup_rejoined(pieces);
  check_state_in_cell(*e, source);
  return e;
}

void check_state_in_cell(const Engine& e, const std::string& source) {
  // Every wall where it stands at the engine's time (the vane has turned by omega t since
  // t = 0): a centre deeper inside a wall than 10 % of its radius is a state of another cell
  // or a corrupt file (a real run stops at that overlap with the overlap guard).
  const Particles& P = e.particles();
  const double t = e.time();
  for (const Wall& w : e.walls()) {
    const double th = w.theta0 + w.omega * t;
    const WallPose pose{std::cos(th), std::sin(th), w.omega};
    for (size_t i = 0; i < P.n_real; ++i) {
      const double r = P.radius[i];
      const WallHit h = wall_query(w, pose, P.x[i], P.y[i], P.z[i]);
      if (!(h.D >= 0.9 * r))
        throw Error(source + ": particle " + std::to_string(P.id[i]) + " lies inside the wall '" +
                    w.name + "' at t = " + fmt("%.6g", t) +
                    " s (a state of another cell, or a corrupt file)");
    }
  }
}

}  // namespace vc::sim
