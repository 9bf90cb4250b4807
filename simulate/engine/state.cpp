#include "simulate/engine/engine.hpp"

#include <algorithm>
#include <cmath>

#include "error.hpp"

namespace vc::sim {

// --- checkpoint and resume --------------------------------------------------------------

Particles Engine::join_particles(const std::vector<EngineState>& pieces) {
  size_t n = 0;
  for (const auto& st : pieces) n += st.particles.n_real;
  Particles p;
  p.resize(n);
  p.n_real = n;
  std::vector<char> seen(n, 0);
  for (const auto& st : pieces) {
    const Particles& q = st.particles;
    for (size_t i = 0; i < q.n_real; ++i) {
      const uint64_t r = q.id[i];
      if (r >= n || seen[r]) throw Error("checkpoint: the domains' particle ids are not 0 .. N-1");
      seen[r] = 1;
      p.x[r] = q.x[i], p.y[r] = q.y[i], p.z[r] = q.z[i];
      p.vx[r] = q.vx[i], p.vy[r] = q.vy[i], p.vz[r] = q.vz[i];
      p.wx[r] = q.wx[i], p.wy[r] = q.wy[i], p.wz[r] = q.wz[i];
      p.radius[r] = q.radius[i], p.mass[r] = q.mass[i], p.inv_mass[r] = q.inv_mass[i];
      p.inertia[r] = q.inertia[i], p.inv_inertia[r] = q.inv_inertia[i];
      p.id[r] = r;
    }
  }
  return p;
}

void Engine::setup_rejoined(const std::vector<EngineState>& pieces) {
  if (pieces.empty()) throw Error("checkpoint: no domain states");
  configure();
  const int H = H_;
  // every touching contact as a spring keyed by ids: a pair of one domain from both sides,
  // a ghost pair (across a domain boundary or a seam) from the side that owns it, a wall
  pending_.clear();
  for (const auto& st : pieces) {
    const Particles& q = st.particles;
    const size_t n = q.n_real;
    for (const PairList* L : {&st.pairs, &st.ghost_pairs, &st.walls})
      if (!L->j.empty() && L->hist.size() != size_t(H) * L->j.size())
        throw Error("checkpoint: a domain's springs do not fit this contact model");
    auto add = [&](uint64_t a, uint64_t b, const double* h, double sign) {
      Spring x{a, b, {}};
      for (int c = 0; c < H; ++c) x.xi[c] = sign * h[c];
      pending_.push_back(x);
    };
    for (size_t i = 0; i < n && !st.pairs.start.empty(); ++i) {
      for (uint32_t k = st.pairs.start[i]; k < st.pairs.start[i + 1]; ++k)
        if (st.pairs.touch[k]) {
          add(q.id[i], q.id[st.pairs.j[k]], &st.pairs.hist[H * k], 1.0);
          add(q.id[st.pairs.j[k]], q.id[i], &st.pairs.hist[H * k], -1.0);
        }
      for (uint32_t k = st.ghost_pairs.start[i]; k < st.ghost_pairs.start[i + 1]; ++k)
        if (st.ghost_pairs.touch[k])
          add(q.id[i], st.ghost_keys.at(st.ghost_pairs.j[k] - n), &st.ghost_pairs.hist[H * k], 1.0);
      for (uint32_t k = st.walls.start[i]; k < st.walls.start[i + 1]; ++k)
        if (st.walls.touch[k]) add(q.id[i], kWallKey | st.walls.j[k], &st.walls.hist[H * k], 1.0);
    }
  }
  time_ = pieces[0].time;
  steps_ = pieces[0].steps;
  stats_ = pieces[0].stats;
  rebuild();
  compute_forces();
}

EngineState Engine::save_state() const {
  if (!ready_) throw Error("engine: save_state() before setup()");
  EngineState s;
  s.time = time_;
  s.steps = steps_;
  s.particles = p_;
  s.particles.resize(p_.n_real);  // ghosts are re-created on restore
  s.particles.n_real = p_.n_real;
  // the pairs' history per list entry, as a checkpoint holds it: the touching candidates'
  // (every other entry zero; a pair apart has no history)
  auto spill = [this](const PairList& L, const std::vector<Candidates>& cs) {
    PairList o;
    o.start = L.start;
    o.j = L.j;
    o.hist.assign(size_t(H_) * L.j.size(), 0.0);
    o.touch.assign(L.j.size(), 0);
    for (const Candidates& C : cs)
      for (size_t e = 0; e < C.k.size(); ++e)
        if (C.touch[e]) {
          o.touch[C.k[e]] = 1;
          for (int c = 0; c < H_; ++c) o.hist[size_t(H_) * C.k[e] + c] = C.h[size_t(H_) * e + c];
        }
    return o;
  };
  s.pairs = spill(pairs_, cand_);
  s.ghost_pairs = spill(ghost_pairs_, gcand_);
  s.walls = wall_list_;
  s.ghost_keys = ghost_keys_;
  s.x0 = x0_;
  s.y0 = y0_;
  s.z0 = z0_;
  s.t_build = t_build_;
  s.max_disp2 = max_disp2_;
  s.rho_max_build = rho_max_build_;
  s.stats = stats_;
  s.loads = loads_;
  return s;
}

void Engine::restore_state(const EngineState& s) {
  const size_t n = s.particles.size();
  if (n == 0 || s.particles.n_real != n)
    throw Error("checkpoint: no particles in the engine state");
  auto bad = [](const char* what) {
    throw Error(std::string("checkpoint: inconsistent engine state (") + what + ")");
  };
  if (s.x0.size() != n || s.y0.size() != n || s.z0.size() != n) bad("rebuild positions");
  // (offsets in order: the passes walk entries start[i] .. start[i+1] of every row)
  for (const PairList* L : {&s.pairs, &s.ghost_pairs, &s.walls})
    if (L->start.size() != n + 1 || L->j.size() != L->start[n] || L->touch.size() != L->j.size() ||
        !std::is_sorted(L->start.begin(), L->start.end()))
      bad("lists");
  if (s.loads.size() != walls_.size()) bad("wall count");
  p_ = s.particles;
  configure();
  time_ = s.time;
  steps_ = s.steps;
  pairs_ = s.pairs;
  ghost_pairs_ = s.ghost_pairs;
  wall_list_ = s.walls;
  index_wall_rows();
  const size_t hist_entries = static_cast<size_t>(H_);
  for (const PairList* L : {&pairs_, &ghost_pairs_, &wall_list_})
    if (L->hist.size() != hist_entries * L->j.size()) bad("springs");
  x0_ = s.x0;
  y0_ = s.y0;
  z0_ = s.z0;
  t_build_ = s.t_build;
  max_disp2_ = s.max_disp2;
  rho_max_build_ = s.rho_max_build;
  stats_ = s.stats;
  loads_ = s.loads;
  // ghosts: the GhostLayer built them at the last rebuild from the positions x0; building
  // again from x0 reproduces the same rows and keys, update() moves them to the present
  ghost_keys_.clear();
  if (ghosts_) {
    std::vector<double> x = p_.x, y = p_.y, z = p_.z;
    p_.x = x0_;
    p_.y = y0_;
    p_.z = z0_;
    ghosts_->build(p_, ghost_keys_, t_build_);  // the seam as at that rebuild
    std::copy(x.begin(), x.end(), p_.x.begin());
    std::copy(y.begin(), y.end(), p_.y.begin());
    std::copy(z.begin(), z.end(), p_.z.begin());
    ghosts_->update(p_, time_);
  }
  if (ghost_keys_ != s.ghost_keys) bad("ghost images differ: another wedge or scene?");
  for (uint32_t j : ghost_pairs_.j)
    if (j < n || j >= p_.size()) bad("ghost rows");
  for (uint32_t j : pairs_.j)
    if (j >= n) bad("pair rows");
  // thread partition and force buffers exactly as build_lists() makes them
  partition_rows();
  // the candidates, and the history of the pairs moved from the lists beside them
  build_all_candidates();
  auto seed = [this](PairList& L, std::vector<Candidates>& cs) {
    for (Candidates& C : cs)
      for (size_t e = 0; e < C.k.size(); ++e)
        if (L.touch[C.k[e]]) {
          C.touch[e] = 1;
          for (int c = 0; c < H_; ++c) C.h[size_t(H_) * e + c] = L.hist[size_t(H_) * C.k[e] + c];
        }
    std::vector<double>().swap(L.hist);
    std::vector<uint8_t>().swap(L.touch);
  };
  seed(pairs_, cand_);
  seed(ghost_pairs_, gcand_);
  record_ = false;
}

}  // namespace vc::sim
