#include "simulate/engine/engine.hpp"

#include <malloc.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include "error.hpp"
#include "simulate/engine/tuning.hpp"

namespace vc::sim {

using namespace tuning;

// --- neighbour lists --------------------------------------------------------------------

namespace {

struct Grid {
  double lo[3], inv_h[3];
  int n[3];
  int cell_of(double x, double y, double z) const {
    int c[3];
    const double p[3] = {x, y, z};
    for (int d = 0; d < 3; ++d) {
      int k = static_cast<int>((p[d] - lo[d]) * inv_h[d]);
      c[d] = k < 0 ? 0 : (k >= n[d] ? n[d] - 1 : k);
    }
    return (c[2] * n[1] + c[1]) * n[0] + c[0];
  }
};

Grid make_grid(const Particles& P, size_t nrows, double cut) {
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (size_t i = 0; i < nrows; ++i) {
    const double p[3] = {P.x[i], P.y[i], P.z[i]};
    for (int d = 0; d < 3; ++d) {
      lo[d] = std::min(lo[d], p[d]);
      hi[d] = std::max(hi[d], p[d]);
    }
  }
  for (int d = 0; d < 3; ++d)
    if (!std::isfinite(lo[d]) || !std::isfinite(hi[d]))
      throw Error("unstable run: non-finite particle position (time step too large?)");
  Grid g;
  double h = cut;
  // Cap the cell count near 2 cells per particle (a few strays must not allocate a huge grid).
  for (;;) {
    double total = 1;
    for (int d = 0; d < 3; ++d) total *= std::max(1.0, std::floor((hi[d] - lo[d]) / h));
    if (total <= 2.0 * nrows + 64) break;
    h *= 1.25;
  }
  for (int d = 0; d < 3; ++d) {
    const double L = hi[d] - lo[d];
    g.lo[d] = lo[d];
    g.n[d] = std::max(1, static_cast<int>(std::floor(L / h)));
    g.inv_h[d] = L > 0 ? g.n[d] / L : 0.0;  // cell width L/n >= h
  }
  return g;
}

// Stored spring of one contact (engine.hpp, Spring).
using Active = Spring;
// The same, compact: where no row changes hands at a rebuild (no periodic images, one
// domain), ids below 2^31 and a history of at most 3 doubles (the tangential spring), a
// spring is 32 bytes instead of 64; a wall k is the partner key kWall32 | k.
struct Compact {
  uint32_t owner, partner;
  double xi[3];
};
inline constexpr uint32_t kWall32 = uint32_t(1) << 31;
inline uint32_t compact_key(uint64_t key) {
  return (key & kWallKey) ? kWall32 | uint32_t(key & ~kWallKey) : uint32_t(key);
}

// The springs by owner id: CSR offsets and, per owner, the positions of its springs in the
// gathered list (4 bytes each, not a sorted copy of the springs: the rebuild's peak).
template <class S>
struct SpringIndex {
  const std::vector<S>* a = nullptr;
  std::vector<uint32_t> start, e;
  void build(const std::vector<S>& act, uint64_t nid) {
    a = &act;
    start.assign(nid + 1, 0);
    for (const auto& x : act) start[x.owner + 1]++;
    for (uint64_t k = 0; k < nid; ++k) start[k + 1] += start[k];
    e.resize(act.size());
    std::vector<uint32_t> pos(start.begin(), start.end() - 1);
    for (size_t k = 0; k < act.size(); ++k) e[pos[act[k].owner]++] = static_cast<uint32_t>(k);
  }
  const S* find(uint64_t owner, uint64_t partner) const {
    if (owner + 1 >= start.size()) return nullptr;
    for (uint32_t k = start[owner]; k < start[owner + 1]; ++k)
      if ((*a)[e[k]].partner == partner) return &(*a)[e[k]];
    return nullptr;
  }
};

}  // namespace

namespace {
/// A wall is its own image under a rotation about z when it is axisymmetric: a z-axis
/// cylinder or a horizontal plane. Blades are not (they have no image in the wedge).
bool axisymmetric(const Wall& w) {
  return w.kind == WallKind::Cylinder || (w.kind == WallKind::Plane && w.nx == 0 && w.ny == 0);
}

// Contact history across a seam. A spring is stored as (owner a, partner key, xi) with xi in
// the lab frame at a's position and the partner represented by its image s (key s << 32 | b;
// s = 0 is the real b). When a is wrapped by image w_a and b by w_b, the neighbourhood of a
// is carried along by the transform of w_a: the partner is now image s + w_a - w_b of the
// new b, and xi' = T(w_a) xi. A contact with an axisymmetric wall keeps its wall; any other
// wall (a blade) has no image inside the wedge and its spring is dropped (counted; blades lie
// midway between the seams, so a particle touching one does not cross a seam).
void remap_springs(std::vector<Active>& act, const std::vector<std::pair<uint64_t, int>>& wraps,
                   const std::vector<Wall>& walls_, const GhostLayer& g, StepStats& stats_, int H) {
  if (wraps.empty()) return;
  uint64_t nid = 0;
  for (const auto& x : wraps) nid = std::max<uint64_t>(nid, x.first + 1);
  std::vector<int> wtab(nid, 0);
  for (const auto& x : wraps) wtab[x.first] = x.second;
  auto w = [&](uint64_t id) { return id < nid ? wtab[id] : 0; };
  size_t out = 0;
  for (size_t k = 0; k < act.size(); ++k) {
    Active a = act[k];
    const int wa = w(a.owner);
    bool keep = true;
    if (a.partner & kWallKey) {
      if (wa != 0 && !axisymmetric(walls_[a.partner & ~kWallKey])) keep = false;
    } else {
      const uint64_t b = a.partner & 0xffffffffull;
      const int s = static_cast<int>(a.partner >> 32);
      const int wb = w(b);
      if (wa != 0 || wb != 0) {
        const int s2 = g.compose(s, wa, wb);
        if (s2 == 0)
          a.partner = b;
        else if (g.adjacent(s2))
          a.partner = (uint64_t(s2) << 32) | b;
        else
          keep = false;  // cannot happen for a contact shorter than the ghost cutoff
      }
    }
    if (!keep) {
      ++stats_.lost_springs;
      continue;
    }
    if (wa != 0)  // every history block is a lab-frame vector (spring, rolling torque)
      for (int c = 0; c + 3 <= H; c += 3) g.transform_vector(g.compose(wa, 0, 0), a.xi + c);
    act[out++] = a;
  }
  act.resize(out);
}
// A contact's history as a spring of type S (Spring: full ids; the compact form of a run
// whose ids and keys fit 32 bits), from owner a's side: sign -1 seen from the partner.
template <class S>
S spring_of(const double* h, int H, double sign, uint64_t a, uint64_t b) {
  S x{};
  if constexpr (std::is_same<S, Spring>::value) {
    x.owner = a;
    x.partner = b;
  } else {
    x.owner = static_cast<uint32_t>(a);
    x.partner = compact_key(b);
  }
  for (int c = 0; c < H; ++c) x.xi[c] = sign * h[c];
  return x;
}
// A partner key as springs of type S store it.
template <class S>
uint64_t spring_key(uint64_t k) {
  if constexpr (std::is_same<S, Spring>::value)
    return k;
  else
    return uint64_t(compact_key(k));
}

}  // namespace

void Engine::rebuild() {
  if (hot_fresh_) records_to_arrays(0, p_.n_real);  // (the rebuild sorts and wraps the arrays)
  hot_fresh_ = false;
  ++stats_.rebuilds;
  // (ids fit 31 bits: configure() refuses others, and without a ghost layer no row arrives)
  if (!ghosts_ && H_ <= 3 && pending_.empty() && walls_.size() < kWall32)
    rebuild_with<Compact>();
  else
    rebuild_with<Spring>();
}

// 1. The springs of the touching pairs, seam pairs and wall contacts, gathered by ids
// before the rows move.
template <class S>
void Engine::gather_springs(std::vector<S>& act) const {
  const size_t n = p_.n_real;
  const int H = H_;
  // (the pairs' history is beside their candidates, those of thread t in cand_[t] and
  // gcand_[t], for the rows of t as the last build_lists() divided them, in row order)
  const bool built = cand_.size() + 1 == chunk_.size() && gcand_.size() == cand_.size();
  if (H > 0 && !pairs_.start.empty() && built) {
    // sized once: growing it by doubling cost ~6 % of a paper-wedge run in copies.
    // A pair's spring is kept from both sides where rows can change hands at this rebuild
    // (a periodic image or another domain may own either side next); otherwise once, from
    // the side of i, and the restore below looks it up from either side.
    const bool both = ghosts_ != nullptr;
    size_t touching = 0;
    for (const auto& c : cand_)
      for (uint8_t x : c.touch) touching += (both ? 2 : 1) * (x != 0);
    for (const auto& c : gcand_)
      for (uint8_t x : c.touch) touching += x != 0;
    for (uint8_t c : wall_list_.touch) touching += c != 0;
    act.reserve(touching);
    for (size_t t = 0; t < cand_.size(); ++t) {
      const Candidates& C = cand_[t];
      const Candidates& G = gcand_[t];
      auto pair_spring = [&](size_t e) {  // (candidate e of C, if touching)
        if (!C.touch[e]) return;
        const double* h = &C.h[size_t(H) * e];
        const uint64_t a = p_.id[C.i[e]], b = p_.id[C.j[e]];
        // seen from the other side, the tangential spring and the rolling torque change sign
        act.push_back(spring_of<S>(h, H, 1.0, a, b));
        if (both) act.push_back(spring_of<S>(h, H, -1.0, b, a));
      };
      size_t e = 0, g = 0;
      for (size_t i = chunk_[t]; i < chunk_[t + 1]; ++i) {
        for (; e < C.i.size() && C.i[e] == i; ++e) pair_spring(e);
        for (; g < G.i.size() && G.i[g] == i; ++g) {
          if (!G.touch[g]) continue;
          act.push_back(
              spring_of<S>(&G.h[size_t(H) * g], H, 1.0, p_.id[i], ghost_keys_[G.j[g] - n]));
        }
        for (uint32_t k = wall_list_.start[i]; k < wall_list_.start[i + 1]; ++k) {
          if (!wall_list_.touch[k]) continue;
          act.push_back(
              spring_of<S>(&wall_list_.hist[H * k], H, 1.0, p_.id[i], kWallKey | wall_list_.j[k]));
        }
      }
      // (the inbound pairs: rows of earlier threads, after the own ones)
      for (e = C.in0; e < C.i.size(); ++e) pair_spring(e);
    }
  }
}

// 2. The spatial sort of the real particles by linked cell, the axis with the most cells
// slowest and the one with the fewest fastest: partners are near in memory, within one layer
// of cells across the two shorter extents, and the partners j > i of a thread's rows stay
// close to its block. (Sorted z-major, a flat bed of 160,000 particles has ~3 layers: a row's
// partners lay a third of the bed away, out of cache, and the threads' blocks met across a
// third of the rows; 2 threads ran it 1.55x slower.) Ghost rows are dropped.
void Engine::sort_rows() {
  const size_t n = p_.n_real;
  double rmax = 0;
  for (size_t i = 0; i < n; ++i) rmax = std::max(rmax, p_.radius[i]);
  Grid g = make_grid(p_, n, 2 * rmax + prm_.skin);
  const size_t nc = size_t(g.n[0]) * g.n[1] * g.n[2];
  int ax[3] = {0, 1, 2};  // fastest .. slowest
  std::stable_sort(ax, ax + 3, [&](int a, int b) { return g.n[a] < g.n[b]; });
  std::vector<uint32_t> cnt(nc + 1, 0), cell(n);
  for (size_t i = 0; i < n; ++i) {
    const int c = g.cell_of(p_.x[i], p_.y[i], p_.z[i]);
    const int k[3] = {c % g.n[0], (c / g.n[0]) % g.n[1], c / (g.n[0] * g.n[1])};
    cell[i] = (uint32_t(k[ax[2]]) * g.n[ax[1]] + k[ax[1]]) * g.n[ax[0]] + k[ax[0]];
    cnt[cell[i] + 1]++;
  }
  for (size_t c = 0; c < nc; ++c) cnt[c + 1] += cnt[c];
  std::vector<uint32_t> order(n);
  for (size_t i = 0; i < n; ++i) order[cnt[cell[i]]++] = static_cast<uint32_t>(i);
  p_.resize(n);  // drop ghosts; they are rebuilt from the sorted owners
  p_.permute(order);
}

// 5. The springs put back beside the new candidates and wall entries (only a candidate can
// touch: a pair in contact at the last evaluation is one now); nid: 1 + the largest id.
template <class S>
void Engine::restore_springs(const std::vector<S>& act, uint64_t nid) {
  const size_t n = p_.n_real;
  const int H = H_;
  SpringIndex<S> idx;
  idx.build(act, nid);
  // (pairs: a spring kept once is found from the other side, with the opposite sign)
  auto restore = [&](std::vector<Candidates>& cs, auto key_of, bool pairs) {
#pragma omp parallel for num_threads(nthreads_) schedule(static, 1)
    for (size_t t = 0; t < cs.size(); ++t) {
      Candidates& C = cs[t];
      for (size_t e = 0; e < C.i.size(); ++e) {
        const uint32_t i = C.i[e], j = C.j[e];
        double sign = 1.0;
        const S* a = idx.find(p_.id[i], spring_key<S>(key_of(j)));
        if (!a && pairs) {
          a = idx.find(p_.id[j], spring_key<S>(p_.id[i]));
          sign = -1.0;
        }
        if (a) {
          for (int c = 0; c < H; ++c) C.h[size_t(H) * e + c] = sign * a->xi[c];
          C.touch[e] = 1;
        }
      }
    }
  };
  restore(
      cand_, [&](uint32_t j) -> uint64_t { return p_.id[j]; }, true);
  if (!ghost_pairs_.j.empty())
    restore(
        gcand_, [&](uint32_t j) -> uint64_t { return ghost_keys_[j - n]; }, false);
#pragma omp parallel for num_threads(nthreads_) schedule(static)
  for (size_t i = 0; i < n; ++i)
    for (uint32_t k = wall_list_.start[i]; k < wall_list_.start[i + 1]; ++k)
      if (const S* a = idx.find(p_.id[i], spring_key<S>(kWallKey | wall_list_.j[k]))) {
        for (int c = 0; c < H; ++c) wall_list_.hist[size_t(H) * k + c] = a->xi[c];
        wall_list_.touch[k] = 1;
      }
}

// 6. The reference state of the rebuild criterion.
void Engine::mark_rebuild() {
  const size_t n = p_.n_real;
  x0_.assign(p_.x.begin(), p_.x.begin() + n);
  y0_.assign(p_.y.begin(), p_.y.begin() + n);
  z0_.assign(p_.z.begin(), p_.z.begin() + n);
  max_disp2_ = 0;
  t_build_ = time_;
  rho_max_build_ = 0;
  for (size_t i = 0; i < n; ++i)
    rho_max_build_ = std::max(rho_max_build_, std::hypot(p_.x[i], p_.y[i]) + p_.radius[i]);
}

template <class S>
void Engine::rebuild_with() {
  size_t n = p_.n_real;
  constexpr bool kFull = std::is_same<S, Spring>::value;
  // 1. gather the springs of touching pairs before the rows move
  std::vector<S> act;
  uint64_t nid = 0;
  for (size_t i = 0; i < n; ++i) nid = std::max<uint64_t>(nid, p_.id[i] + 1);
  const int H = H_;
  gather_springs(act);
  // the candidates are built again below: freed now, they do not add to the rebuild's peak
  // of memory (the springs gathered here, the index, the new lists)
  const bool trim = large_heap();
  for (auto* cs : {&cand_, &gcand_})
    for (auto& c : *cs) c = Candidates{};
  if constexpr (kFull) {
    // (a resume on another rank count: the springs of the joined domains, setup_rejoined)
    act.insert(act.end(), pending_.begin(), pending_.end());
    pending_.clear();
    // 1b. periodic wedge: particles that left the primary cell are wrapped to their image,
    //     and the springs of their contacts follow them (see remap_springs)
    if (ghosts_) {
      std::vector<int> shift;
      ghosts_->wrap(p_, time_, shift);
      for (int s : shift) stats_.wraps += s != 0;
      std::vector<std::pair<uint64_t, int>> wraps;
      ghosts_->all_wraps(p_, shift, wraps);
      remap_springs(act, wraps, walls_, *ghosts_, stats_, H);
      // 1c. domain decomposition: rows now in another domain go there with their springs
      ghosts_->migrate(p_, act, time_);
      n = p_.n_real;
      nid = 0;
      for (size_t i = 0; i < n; ++i) nid = std::max<uint64_t>(nid, p_.id[i] + 1);
      for (const S& a : act) nid = std::max<uint64_t>(nid, a.owner + 1);
    }
  }
  sort_rows();  // 2.
  // 3. ghosts (the wedge's periodic images) from the sorted owners
  ghost_keys_.clear();
  if (ghosts_) ghosts_->build(p_, ghost_keys_, time_);
  // 4. lists
  build_lists();
  // 5. the contact candidates of the new lists, and the springs put back beside them (only
  //    a candidate can touch: a pair in contact at the last evaluation is one now)
  build_all_candidates();
  if (!act.empty()) restore_springs(act, nid);  // 5.
  mark_rebuild();                               // 6.
  if (trim) trim_heap(steps_);
}

void Engine::build_lists() {
  const size_t n = p_.n_real, nall = p_.size();
  const int T = nthreads_;
  const double skin = prm_.skin;
  double rmax = 0;
  for (size_t i = 0; i < nall; ++i) rmax = std::max(rmax, p_.radius[i]);
  Grid g = make_grid(p_, nall, 2 * rmax + skin);
  const size_t nc = size_t(g.n[0]) * g.n[1] * g.n[2];
  std::vector<uint32_t> cstart(nc + 1, 0), rows(nall), cell(nall);
  for (size_t i = 0; i < nall; ++i) {
    cell[i] = g.cell_of(p_.x[i], p_.y[i], p_.z[i]);
    cstart[cell[i] + 1]++;
  }
  for (size_t c = 0; c < nc; ++c) cstart[c + 1] += cstart[c];
  {
    std::vector<uint32_t> pos(cstart.begin(), cstart.end() - 1);
    for (size_t i = 0; i < nall; ++i) rows[pos[cell[i]]++] = static_cast<uint32_t>(i);
  }
  // (the lists are built in equal shares of rows; partition_rows() then splits the work)
  std::vector<size_t> part(T + 1, 0);
  for (int t = 0; t <= T; ++t) part[t] = n * t / T;

  std::vector<std::vector<uint32_t>> tj(T), tg(T);
  std::vector<uint32_t> cnt(n), gcnt(n);
  // (raw pointers: for all the compiler knows a push_back below could write to any array, and
  // it would load their addresses again for every partner)
  const double *X = p_.x.data(), *Y = p_.y.data(), *Z = p_.z.data(), *R = p_.radius.data();
  const uint32_t *CS = cstart.data(), *RW = rows.data(), *CL = cell.data();
#pragma omp parallel num_threads(T)
  {
    const int t = omp_get_thread_num();
    auto& J = tj[t];
    auto& G = tg[t];
    for (size_t i = part[t]; i < part[t + 1]; ++i) {
      const int c = static_cast<int>(CL[i]);
      const int cx = c % g.n[0], cy = (c / g.n[0]) % g.n[1], cz = c / (g.n[0] * g.n[1]);
      const double xi = X[i], yi = Y[i], zi = Z[i], ri = R[i];
      const size_t j0 = J.size(), g0 = G.size();
      for (int dz = -1; dz <= 1; ++dz) {
        const int z = cz + dz;
        if (z < 0 || z >= g.n[2]) continue;
        for (int dy = -1; dy <= 1; ++dy) {
          const int y = cy + dy;
          if (y < 0 || y >= g.n[1]) continue;
          // the three cells x - 1 .. x + 1 of a row of cells are consecutive, and so are
          // their particles in `rows`: one loop (the same partners in the same order)
          const int x0 = std::max(cx - 1, 0), x1 = std::min(cx + 1, g.n[0] - 1);
          const int c0 = (z * g.n[1] + y) * g.n[0];
          for (uint32_t q = CS[c0 + x0], qe = CS[c0 + x1 + 1]; q < qe; ++q) {
            const uint32_t j = RW[q];
            if (j < n && j <= i) continue;  // half list among real particles
            const double ddx = xi - X[j], ddy = yi - Y[j], ddz = zi - Z[j];
            const double cut = ri + R[j] + skin;
            if (ddx * ddx + ddy * ddy + ddz * ddz < cut * cut) {
              if (j < n)
                J.push_back(j);
              else
                G.push_back(j);
            }
          }
        }
      }
      // keep each row's partners in ascending order: memory order, and independent of cells
      std::sort(J.begin() + j0, J.end());
      std::sort(G.begin() + g0, G.end());
      cnt[i] = static_cast<uint32_t>(J.size() - j0);
      gcnt[i] = static_cast<uint32_t>(G.size() - g0);
    }
  }
  auto assemble = [&](PairList& L, std::vector<std::vector<uint32_t>>& parts,
                      const std::vector<uint32_t>& c) {
    L.start.assign(n + 1, 0);
    for (size_t i = 0; i < n; ++i) L.start[i + 1] = L.start[i] + c[i];
    if (L.start[n] > std::numeric_limits<uint32_t>::max() - 1)
      throw Error("neighbour list too large (skin too big?)");
    L.j.clear();
    L.j.reserve(L.start[n]);
    for (auto& v : parts) L.j.insert(L.j.end(), v.begin(), v.end());
    // (the pairs' history lives beside their candidates: build_all_candidates)
    std::vector<double>().swap(L.hist);
    std::vector<uint8_t>().swap(L.touch);
  };
  assemble(pairs_, tj, cnt);
  assemble(ghost_pairs_, tg, gcnt);

  // wall list: every (particle, wall) pair closer than the skin
  for (size_t k = 0; k < walls_.size(); ++k) {
    const double th = walls_[k].theta0 + walls_[k].omega * time_;
    poses_[k] = {std::cos(th), std::sin(th), walls_[k].omega};
  }
  wall_list_.start.assign(n + 1, 0);
  wall_list_.j.clear();
  for (size_t i = 0; i < n; ++i) {
    for (size_t k = 0; k < walls_.size(); ++k) {
      const WallHit h = wall_query(walls_[k], poses_[k], p_.x[i], p_.y[i], p_.z[i]);
      if (h.D < p_.radius[i] + skin) wall_list_.j.push_back(static_cast<uint32_t>(k));
    }
    wall_list_.start[i + 1] = static_cast<uint32_t>(wall_list_.j.size());
  }
  wall_list_.hist.assign(size_t(H_) * wall_list_.j.size(), 0.0);
  wall_list_.touch.assign(wall_list_.j.size(), 0);
  index_wall_rows();

  partition_rows();
}

// Thread t owns rows [chunk_[t], chunk_[t+1]) in the force pass: the rows are split so that
// each thread has about the same work, not the same number of rows. Measured costs (small
// vane wedge, 1 thread): a pair or seam list entry ~16 ns (its touching test and, for the
// touching ~60 %, copy, law and sums), a wall entry ~50 ns (closest point and a scalar law),
// a row ~4 ns (records, sums); weights 4, 12 and 1. With equal rows, the thread holding
// the floor and the deep bed of a vane cell had ~14 % more work than the other. A pair is
// the work of the thread that owns its partner j (Engine::forces: inbound pairs). lo_in_[t]:
// the first row of an earlier thread with a partner in t's rows (its buffer covers rows
// lo_in_[t] .. chunk_[t] - 1); tail_[t]: t's first row that a later thread's pairs reach.
// A function of the lists alone: a resumed run (restore_state) gets the same partition.
void Engine::partition_rows() {
  const size_t n = p_.n_real;
  const int T = nthreads_;
  // A pair is evaluated by the thread that owns its partner j (for its own pairs that is
  // also the owner of i), so its cost counts at row j.
  std::vector<uint32_t> in(n, 0);
  for (uint32_t j : pairs_.j) ++in[j];
  // A row's cost: its own, its inbound and seam entries, its wall entries, and more where it
  // waits for a later thread's buffer (tail_). The split is made twice: the second with the
  // first one's tail rows weighted (the weights: tuning.hpp).
  std::vector<uint8_t> late(n, 0);
  auto weight = [&](size_t i) {
    const auto entries = [i](const PairList& L) { return uint64_t(L.start[i + 1] - L.start[i]); };
    return kRowWeight + kTailWeight * late[i] +
           kEntryWeight * (uint64_t(in[i]) + entries(ghost_pairs_)) +
           kWallEntryWeight * entries(wall_list_);
  };
  auto split = [&] {
    uint64_t total = 0;
    for (size_t i = 0; i < n; ++i) total += weight(i);
    chunk_.assign(T + 1, n);
    chunk_[0] = 0;
    uint64_t sum = 0;
    int t = 1;
    for (size_t i = 0; i < n && t < T; ++i) {
      sum += weight(i);
      while (t < T && sum * uint64_t(T) >= total * uint64_t(t)) chunk_[t++] = i + 1;
    }
    // the inbound pairs of each thread: from rows lo_in_[t] .. chunk_[t] - 1
    lo_in_.assign(T, 0);
    for (t = 0; t < T; ++t) lo_in_[t] = chunk_[t];
    t = 0;
    for (size_t i = 0; i < n; ++i) {
      while (t + 1 < T && i >= chunk_[t + 1]) ++t;
      for (uint32_t k = pairs_.start[i]; k < pairs_.start[i + 1]; ++k) {
        const uint32_t j = pairs_.j[k];
        if (j < chunk_[t + 1]) continue;
        const int u =
            int(std::upper_bound(chunk_.begin(), chunk_.end(), size_t(j)) - chunk_.begin()) - 1;
        lo_in_[u] = std::min(lo_in_[u], i);
      }
    }
    // the rows of each thread that later threads' inbound pairs reach
    tail_.assign(T, 0);
    for (t = 0; t < T; ++t) {
      size_t lo = chunk_[t + 1];
      for (int u = t + 1; u < T; ++u) lo = std::min(lo, lo_in_[u]);
      tail_[t] = std::clamp(lo, chunk_[t], chunk_[t + 1]);
    }
  };
  split();
  if (T > 1) {
    for (int t = 0; t < T; ++t)
      for (size_t i = tail_[t]; i < chunk_[t + 1]; ++i) late[i] = 1;
    split();
  }
  const size_t ng = p_.size() - n;
  const bool own = ghosts_ && ghosts_->splits();
  gchunk_.assign(T + 1, ng);
  for (int t = 0; t < T; ++t) gchunk_[t] = own ? ghosts_->ghosts_below(chunk_[t]) : ng * t / T;
  size_buffers();
}

// (the force pass walks the wall entries, not every row: most rows touch no wall)
void Engine::index_wall_rows() {
  const auto& ws = wall_list_.start;
  wall_rows_.resize(wall_list_.j.size());
  for (size_t i = 0; i + 1 < ws.size(); ++i)
    for (uint32_t k = ws[i]; k < ws[i + 1]; ++k) wall_rows_[k] = static_cast<uint32_t>(i);
}

// A thread adds the forces of its pairs to its own rows in place, and the inbound pairs'
// share of earlier threads' rows [lo_in_t, chunk_t) to a buffer: with rows sorted in space
// that is a thin layer, so the buffers cost a few rows instead of a copy of every force.
void Engine::size_buffers() {
  const int T = nthreads_;
  buf_.resize(T);
  for (int t = 0; t < T; ++t) {
    const size_t len = chunk_[t] - lo_in_[t];
    buf_[t].back.reserve(kAcc * len);
    buf_[t].rows = len;
  }
  done_.reset(new Flag[T]);  // (all below the next evaluation's epoch)
  if (!bar_) bar_ = std::make_unique<SpinBarrier>();
  slots_.reset(new Slot[2 * size_t(T)]);
}

}  // namespace vc::sim
