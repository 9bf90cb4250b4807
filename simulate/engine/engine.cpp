#include "simulate/engine/engine.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "error.hpp"

namespace vc::sim {

Engine::Engine(const EngineParams& prm) : prm_(prm) {
  if (!(prm_.dt > 0)) throw Error("engine: time step must be > 0");
  if (!(prm_.skin > 0)) throw Error("engine: skin must be > 0");
  // (the force pass's threads wait for each other by count: a team smaller than asked for,
  // under OMP_THREAD_LIMIT, would wait forever)
  nthreads_ = std::clamp(prm_.threads, 1, std::max(1, omp_get_thread_limit()));
}
Engine::~Engine() = default;

size_t Engine::add_wall(const Wall& w) {
  walls_.push_back(w);
  ready_ = false;
  return walls_.size() - 1;
}

void Engine::set_ghost_layer(std::unique_ptr<GhostLayer> g) {
  ghosts_ = std::move(g);
  ready_ = false;
}

void Engine::reset_stats() {
  const long rb = stats_.rebuilds, wr = stats_.wraps, ls = stats_.lost_springs;
  stats_ = StepStats{};
  stats_.rebuilds = rb;  // cumulative counters survive
  stats_.wraps = wr;
  stats_.lost_springs = ls;
}

std::string Engine::variant() const {
  // the law actually run (a tangential part without any friction is switched off)
  ContactLaw L = prm_.law;
  L.tangential = tangential_part();
  std::string v = L.name();
  v += gravity_ ? "+gravity" : "";
  v += walls_on_ ? "+walls" : "";
  return v;
}

void Engine::setup() {
  configure();
  rebuild();
  compute_forces();
}

void Engine::configure() {
  const size_t n = p_.n_real;
  if (n == 0) throw Error("engine: no particles");
  if (n >= (size_t(1) << 31))  // rows and contact ids are 32-bit
    throw Error("engine: too many particles (at most 2^31 - 1)");
  p_.resize(n);
  for (size_t i = 0; i < n; ++i)
    if (p_.id[i] >= (uint64_t(1) << 31)) throw Error("engine: particle id beyond 2^31 - 1");
  // a tangential part with zero friction everywhere exerts no force: the scene does not pay
  // for its history
  friction_ = !prm_.law.uses<NoTangential>() && prm_.law.mu > 0;
  if (!prm_.law.uses<NoTangential>())
    for (const auto& w : walls_) friction_ = friction_ || w.friction > 0;
  H_ = with_model(prm_.law, tangential_part(), prm_.law.rolling,
                  [](auto model) { return decltype(model)::type::kHist; });
  gravity_ = prm_.gravity != 0 || prm_.gravity_x != 0;
  walls_on_ = !walls_.empty();
  // the gap below which a listed pair is a contact candidate (build_candidates): a tenth of
  // the smallest diameter, or the skin if that is smaller. Small enough that the candidates
  // are little more than the contacts, large enough that they are rebuilt every few hundred
  // steps in a sheared bed (a particle moving at 0.1 m/s crosses 0.1 mm in 1e-3 s)
  double rmin = p_.radius[0];
  for (size_t i = 0; i < n; ++i) rmin = std::min(rmin, p_.radius[i]);
  inner_skin_ = std::min(prm_.skin, 0.2 * rmin);
  // a normal part that acts across a gap must find its partners among the candidates
  const double reach = with_model(prm_.law, tangential_part(), prm_.law.rolling, [&](auto m) {
    return typename decltype(m)::type(prm_.law).normal.reach();
  });
  if (reach > 0 && reach >= inner_skin_)
    throw Error("engine: the contact law's reach " + std::to_string(reach) +
                " m is not below the candidates' skin " + std::to_string(inner_skin_) +
                " m (run.skin, the smallest radius)");
  cand_dirty_ = true;
  loads_.assign(walls_.size(), WallLoad{});
  poses_.assign(walls_.size(), WallPose{});
  ready_ = true;
}

void Engine::step(long nsteps) {
  if (!ready_) throw Error("engine: setup() not called after changing particles or walls");
  for (long s = 0; s < nsteps;) {
    if (s == 0) drift_kick();
    time_ += prm_.dt;
    if (need_rebuild())
      rebuild();
    else if (ghosts_ && !ghosts_->splits())
      ghosts_->update(p_, time_);  // (else the force pass moves them, each thread its own rows')
    // the force pass ends with this step's final kick, each thread on its own rows once their
    // sums are complete, and between two steps of one call (nothing looks at the state) with
    // the next step's drift: the rows are read and written once, in the same parallel region.
    // It goes on with the next steps in that region up to one that needs a rebuild.
    const long done = compute_forces(Tail::Kick, nsteps - s);
    steps_ += done;
    s += done;
  }
}

void Engine::scale_velocities(double f) {
  Particles& P = p_;
  for (size_t i = 0; i < P.n_real; ++i)
    for (auto* v : {P.vx.data(), P.vy.data(), P.vz.data(), P.wx.data(), P.wy.data(), P.wz.data()})
      v[i] *= f;
}

double Engine::kinetic_energy() const {
  double e = 0;
  for (size_t i = 0; i < p_.n_real; ++i) {
    e += 0.5 * p_.mass[i] * (p_.vx[i] * p_.vx[i] + p_.vy[i] * p_.vy[i] + p_.vz[i] * p_.vz[i]);
    e += 0.5 * p_.inertia[i] * (p_.wx[i] * p_.wx[i] + p_.wy[i] * p_.wy[i] + p_.wz[i] * p_.wz[i]);
  }
  return e;
}

double Engine::potential_energy() const {
  double e = 0;
  for (size_t i = 0; i < p_.n_real; ++i) e += p_.mass[i] * prm_.gravity * p_.z[i];
  return e;
}

bool Engine::state_finite() const {
  double s = 0;
  for (size_t i = 0; i < p_.n_real; ++i)
    s += p_.x[i] + p_.y[i] + p_.z[i] + p_.vx[i] + p_.vy[i] + p_.vz[i] + p_.wx[i] + p_.wy[i] +
         p_.wz[i];
  return std::isfinite(s);
}

}  // namespace vc::sim
