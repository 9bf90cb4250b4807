#include "simulate/engine/engine.hpp"

#include <malloc.h>
#include <omp.h>
#ifdef __AVX2__
#include <immintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <thread>
#include <type_traits>

#include "error.hpp"
#include "simulate/engine/contact_batch.hpp"
#include "simulate/engine/pipeline.hpp"
#include "simulate/engine/tuning.hpp"

namespace vc::sim {

using namespace tuning;
using namespace batch;

void WallBatch::reserve(size_t n) {
  if (k.size() >= n) return;
  n += n / 4 + 16;
  k.resize(n);
  for (auto& v : in) v.resize(n);
  for (auto& v : h) v.resize(n);
  for (auto& v : out) v.resize(n);
  for (auto& v : q) v.resize(n);
  arm.resize(n);
}

void ContactBatch::reserve(size_t n) {
  i.resize(n);
  j.resize(n);
  k.resize(n);
  for (auto& v : in) v.resize(n);
  for (auto& v : h) v.resize(n);
  for (auto& v : f) v.resize(n);
  overlap.resize(n);
  approach.resize(n);
}

// (the last thread to arrive opens the next generation; the count is reset before, so a
// thread that goes on to the next barrier counts there; with more threads than cores a
// waiter lets the others run after a while, as at the force pass's flags)
void Engine::SpinBarrier::wait(int threads) {
  if (threads == 1) return;
  const uint32_t g = gen.load(std::memory_order_acquire);
  if (count.fetch_add(1, std::memory_order_acq_rel) + 1 == uint32_t(threads)) {
    count.store(0, std::memory_order_relaxed);
    gen.store(g + 1, std::memory_order_release);
    return;
  }
  for (int spin = 0; gen.load(std::memory_order_acquire) == g; ++spin)
    if (spin < kSpinsBeforeYield)
      cpu_relax();
    else
      std::this_thread::yield();
}

long Engine::compute_forces(Tail last, long steps) {
  // one instantiation per combination of the law's parts (a scene pays only for what it
  // switches on); gravity and walls are whole loops that run or not
  const long done = with_model(prm_.law, tangential_part(), prm_.law.rolling, [&](auto model) {
    return forces<typename decltype(model)::type>(last, steps);
  });
  record_ = false;
  return done;
}

// The heap is trimmed after a build of the candidates (and after a rebuild) only where the
// old candidates were large (kTrimBytes): trimming a small heap costs more than it saves.
// Nor where builds come faster than one per kTrimGapSteps steps: each next build would fault
// the freed pages back in (docs/DESIGN.md §13, "Tuned constants of the engine").
bool Engine::large_heap() const {
  size_t bytes = 0;
  for (const auto* cs : {&cand_, &gcand_})
    for (const Candidates& C : *cs)
      bytes += C.k.size() * (3 * sizeof(uint32_t) + 1 + sizeof(double) * H_);
  return bytes >= kTrimBytes;
}

void Engine::trim_heap(long step) {
  if (step - last_large_build_ >= kTrimGapSteps) malloc_trim(0);
  last_large_build_ = step;
}

void Engine::build_all_candidates() {
  const int T = nthreads_;
  cand_.assign(T, Candidates{});
  gcand_.assign(T, Candidates{});
  const RowPos q{p_.x.data(), p_.y.data(), p_.z.data(), p_.radius.data(), 1};
  const bool ghosts = !ghost_pairs_.j.empty();
#pragma omp parallel for num_threads(T) schedule(static, 1)
  for (int t = 0; t < T; ++t) {
    build_candidates(pairs_, chunk_[t], chunk_[t + 1], lo_in_[t], chunk_[t + 1], kTile, q,
                     inner_skin_, H_, cand_[t]);
    if (ghosts)
      build_candidates(ghost_pairs_, chunk_[t], chunk_[t + 1], chunk_[t], SIZE_MAX, kTile, q,
                       inner_skin_, H_, gcand_[t]);
  }
  x1_ = p_.x;
  y1_ = p_.y;
  z1_ = p_.z;
  cand_disp2_ = 0;
  cand_dirty_ = false;
}

// One force pass (Engine::forces): what its threads share, fixed before the parallel region,
// and each thread's steps through it.
template <class Model>
struct Engine::ForcePass {
  // One thread's state across the steps of the pass, and the present step's.
  struct Thread {
    int t = 0;
    size_t a = 0, b = 0;  // its rows
    WallPose* poses = nullptr;
    double time = 0;
    double m2 = 0;  // the drift's largest squared displacement since the rebuild (running)
    double m1 = 0;  // the tail's drift, since the candidates' build
    double max_ov = 0, max_app = 0;
    bool fresh = false, cand_dirty = false;
    double disp2 = 0;  // the largest squared displacement since the candidates' build
    long step = 0;
    Tail tail = Tail::None;
    uint64_t epoch = 0;  // (the threads' flags: Flag)
    size_t tail_row = 0, filled = 0;
    bool due = false;
  };

  Engine& E;
  const Model model;
  const Tail last;
  const long steps;
  const size_t n, nall, nwalls;
  const int T;
  const double dt, mu, mg, s_in;
  const bool record, ghosts, split_ghosts;
  // The rows' state in the records between two steps of one call (hot_fresh_), where every
  // reader of it is in this pass: not with ghosts from other domains (their update reads the
  // arrays between the steps).
  const bool primary;
  bool fresh0 = false, cand_dirty0 = false, trim = false;
  // The steps after the first in the same region, where the state stays in the records
  // between them (primary) and the rebuild decision needs no other domain (the ghost layer
  // splits: its any() is local): not after an evaluation that records its contacts (a
  // snapshot follows).
  const bool more;
  double disp2_0 = 0;
  const uint64_t epoch0;
  double* hot = nullptr;
  double* rec = nullptr;  // (where the kicks read and write the state)
  double* F[6];           // the particles' forces and torques
  double *X1 = nullptr, *Y1 = nullptr, *Z1 = nullptr;
  std::vector<ThreadAcc> acc;
  // thread 0's account of the last evaluated step, for after the region
  long evaluated = 0;
  double t_last;
  Tail tail_last;
  bool due_last = false;

  ForcePass(Engine& e, Tail last_, long steps_);
  void run(int t);
  long finish();

 private:
  void fill(Thread& th, size_t upto);
  void begin_step(Thread& th);
  void candidates(Thread& th);
  Sums open_sums(Thread& th);
  void contacts(Thread& th, const Sums& S);
  void close_rows(Thread& th, const Sums& S);
  bool next_step(Thread& th);
};

template <class Model>
Engine::ForcePass<Model>::ForcePass(Engine& e, Tail last_, long steps_)
    : E(e),
      model(e.prm_.law),
      last(last_),
      steps(steps_),
      n(e.p_.n_real),
      nall(e.p_.size()),
      nwalls(e.walls_.size()),
      T(e.nthreads_),
      dt(e.prm_.dt),
      mu(e.prm_.law.mu),
      mg(e.prm_.gravity),
      s_in(e.inner_skin_),
      record(e.record_),
      ghosts(!e.ghost_pairs_.j.empty()),
      split_ghosts(e.ghosts_ && e.ghosts_->splits()),
      primary(!e.ghosts_ || e.ghosts_->splits()),
      more(primary && !record),
      epoch0(e.epoch_),
      acc(size_t(e.nthreads_)),
      t_last(e.time_),
      tail_last(last_) {
  Particles& P = E.p_;
  E.tposes_.resize(nwalls * size_t(T));
  // a snapshot's records are released at the next evaluation; a recording one reserves as
  // many pair records as the last evaluation found per thread (reserved pages cost nothing
  // until written)
  E.records_.clear();
  if (record && E.last_found_.size() == size_t(T))
    for (int t = 0; t < T; ++t)
      acc[t].rec.pairs.reserve(E.last_found_[t] + E.last_found_[t] / 8 + 64);
  if (E.batch_.size() != size_t(T)) {
    E.batch_.resize(T);
    E.gbatch_.resize(T);
  }
  if (E.wbatch_.size() != size_t(T)) E.wbatch_.resize(T);
  const double* const hot_was = E.hot_.data();
  E.hot_.reserve(kHot * nall);
  fresh0 = E.hot_fresh_ && E.hot_.data() == hot_was;
  cand_dirty0 = E.cand_dirty_ || E.x1_.size() != nall;
  if (E.x1_.size() != nall) {
    E.x1_.resize(nall);
    E.y1_.resize(nall);
    E.z1_.resize(nall);
  }
  if (E.cand_.size() != size_t(T)) {
    E.cand_.resize(T);
    E.gcand_.resize(T);
  }
  X1 = E.x1_.data();
  Y1 = E.y1_.data();
  Z1 = E.z1_.data();
  // the candidates are built again when two particles may together have closed a gap of
  // s_in since the last build (disp2: the largest displacement since; the drift's of the real
  // rows, as it is for the rebuild's criterion: positions change only through step(), and
  // the ghost rows', reduced below)
  disp2_0 = cand_dirty0 ? 0.0 : E.cand_disp2_;
  trim = E.large_heap();
  // (page-aligned: no 32-byte block of a record straddles two cache lines)
  hot = E.hot_.data();
  rec = primary ? hot : nullptr;
  double* const F6[6] = {P.fx.data(), P.fy.data(), P.fz.data(),
                         P.tx.data(), P.ty.data(), P.tz.data()};
  std::copy(F6, F6 + 6, F);
}

// One thread's steps: each evaluates the contacts of the thread's rows, tile by tile, and
// kicks (and drifts) them; the threads meet once per step, at the barrier of next_step.
template <class Model>
void Engine::ForcePass<Model>::run(int t) {
  Thread th;
  th.t = t;
  th.a = E.chunk_[t];
  th.b = E.chunk_[t + 1];
  th.poses = E.tposes_.data() + nwalls * size_t(t);
  th.time = E.time_;
  th.m2 = E.max_disp2_;
  th.fresh = fresh0;
  th.cand_dirty = cand_dirty0;
  th.disp2 = disp2_0;
  for (;; ++th.step) {
    th.tail = th.step + 1 < steps ? Tail::KickDrift : last;
    th.epoch = epoch0 + uint64_t(th.step) + 1;
    th.m1 = 0;
    begin_step(th);
    candidates(th);
    const Sums S = open_sums(th);
    contacts(th, S);
    close_rows(th, S);
    if (!next_step(th)) break;
  }
}

// the records of rows [filled, upto), up to the tail's
template <class Model>
void Engine::ForcePass<Model>::fill(Thread& th, size_t upto) {
  upto = std::min(upto, E.tail_[th.t]);
  if (upto > th.filled) {
    fill_records(E.p_, hot, th.filled, upto);
    th.filled = upto;
  }
}

// The walls' poses at the step's time, and the records of this evaluation's positions and
// half-step velocities, each thread those of its own rows, which it moved, written in order
// of rows just before the tiles that read them (fill): at 160,000 particles records written
// in a pass of their own were out of cache again when the pairs read them. First: the images
// at the seams of its rows, which it moves here where the ghost layer splits (with their
// displacement since the candidates' build), and its last rows, from the first one that the
// inbound pairs of later threads reach (tail_); the others then read nothing of it that is
// not written.
template <class Model>
void Engine::ForcePass<Model>::begin_step(Thread& th) {
  Particles& P = E.p_;
  const int t = th.t;
  for (size_t k = 0; k < nwalls; ++k) {
    const double ang = E.walls_[k].theta0 + E.walls_[k].omega * th.time;
    th.poses[k] = {std::cos(ang), std::sin(ang), E.walls_[k].omega};
  }
  th.tail_row = record ? th.a : E.tail_[t];  // (own rows from here wait: later threads)
  th.filled = th.fresh ? th.b : th.a;        // (fresh: the last evaluation's kicks wrote them)
  const size_t g0 = n + E.gchunk_[t], g1 = n + E.gchunk_[t + 1];
  // (where the owners' state is in their records, the images are made from those directly,
  // not through the arrays: 7 % of the small wedge's samples at 2 threads went to the
  // owners' records into the arrays, the images' arrays and their records; not for an
  // evaluation that records its contacts, whose images' arrays are read)
  if (!(split_ghosts && th.fresh && !record &&
        E.ghosts_->update_ghost_records(hot, kHot, n, g0 - n, g1 - n, th.time))) {
    if (split_ghosts) {
      if (th.fresh)  // (the images' owners are this thread's rows)
        for (size_t g = g0 - n; g < g1 - n; ++g) {
          const size_t o = E.ghosts_->owner(g);
          E.records_to_arrays(o, o + 1);
        }
      E.ghosts_->update_ghosts(P, g0 - n, g1 - n, th.time);
    }
    fill_records(P, hot, g0, g1);
  }
  const double d2 = th.cand_dirty ? 0.0 : record_displacement2(hot, X1, Y1, Z1, g0, g1);
  if (!th.fresh) fill_records(P, hot, E.tail_[t], th.b);
  // (nothing to wait for where the records are the last kicks' and there are no seam
  // images: every thread takes the same branch)
  if (!th.fresh || nall > n) {
    E.slots_[2 * size_t(t) + size_t(th.step & 1)].d2 = d2;
    E.bar_->wait(T);
    for (int u = 0; u < T; ++u)
      th.disp2 = std::max(th.disp2, E.slots_[2 * size_t(u) + size_t(th.step & 1)].d2);
  }
}

// The candidates of this thread's rows, built again where due (every thread takes the same
// decision), with the reference positions of every row.
template <class Model>
void Engine::ForcePass<Model>::candidates(Thread& th) {
  const Particles& P = E.p_;
  const int t = th.t;
  th.due = th.cand_dirty || 4.0 * th.disp2 >= s_in * s_in;
  if (!th.due) return;
  fill(th, th.b);
  // The run's peak of memory: a build holds the old and the new candidates, and the old ones
  // stay resident in the heap until trimmed (below, where they are large).
  constexpr int H = Model::kHist;
  const RowPos q{hot, hot + 1, hot + 2, hot + 3, kHot};
  build_candidates(E.pairs_, th.a, th.b, E.lo_in_[t], th.b, kTile, q, s_in, H, E.cand_[t]);
  if (ghosts)
    build_candidates(E.ghost_pairs_, th.a, th.b, th.a, SIZE_MAX, kTile, q, s_in, H, E.gcand_[t]);
  const bool fresh = th.fresh;
#pragma omp for schedule(static)
  for (size_t r = 0; r < nall; ++r) {
    const bool in_rec = (fresh && r < n) || r >= n;  // (the images: always)
    X1[r] = in_rec ? hot[kHot * r] : P.x[r];
    Y1[r] = in_rec ? hot[kHot * r + 1] : P.y[r];
    Z1[r] = in_rec ? hot[kHot * r + 2] : P.z[r];
  }
  if (trim) {
#pragma omp single
    E.trim_heap(E.steps_ + th.step);  // (the old candidates)
  }
}

// Where the thread's sums go this step, cleared: its own rows in the ring (all zeros here:
// finish_rows), the inbound pairs' share of earlier threads' rows in the thread's buffer
// (size_buffers), its base shifted so that row i is at kAcc * i; in an evaluation that
// records its contacts, the particles' arrays. The ring holds the widest window of rows
// whose sums are open at once: a tile's first row (the tail's first, where the tile reaches
// the tail rows, which stay open to the end) up to the farthest partner of it, of the tiles
// before it and of the inbound pairs.
template <class Model>
Sums Engine::ForcePass<Model>::open_sums(Thread& th) {
  const size_t a = th.a, b = th.b;
  if (E.walls_on_) acc[th.t].loads.assign(nwalls, WallLoad{});
  Sums S;
  S.direct = record;
  std::copy(F, F + 6, S.F);
  if (record)
    for (double* f : F) std::fill(f + a, f + b, 0.0);
  Buffer& Bf = E.buf_[th.t];
  if (!record) {
    const Candidates& C = E.cand_[th.t];
    // (end: the farthest row that the inbound pairs and the tiles so far have opened)
    size_t need = 1, end = C.in0 < C.k.size() ? size_t(C.in_reach) + 1 : a;
    for (size_t q = 0; q + 1 < C.tile.size(); ++q) {
      const size_t r0 = a + q * kTile, r1 = std::min(b, r0 + kTile);
      end = std::max(end, std::min(b, std::max(r1, size_t(C.reach[q]) + 1)));
      need = std::max(need, end - std::min(r0, th.tail_row));
    }
    size_t w = 1;
    while (w < need) w *= 2;
    // (a fresh ring where it must grow, or where it is 4x wider than the window: pages
    // mapped anew are zeros)
    if (w > Bf.ring_rows || 4 * w < Bf.ring_rows) {
      Bf.ring = PageArray{};
      Bf.ring.reserve(kAcc * w);
      Bf.ring_rows = w;
    }
    S.ring = Bf.ring.data();
    S.mask = Bf.ring_rows - 1;
  }
  const size_t len = Bf.rows;
  if (len) std::fill(Bf.back.data(), Bf.back.data() + kAcc * len, 0.0);
  S.back = len ? Bf.back.data() - kAcc * E.lo_in_[th.t] : S.ring;
  return S;
}

// The contacts of the thread's rows through the pipeline (pipeline.hpp): particle pairs,
// then seam images, then walls, in tiles of rows so that a tile's batch stays in cache
// between the pipeline's steps (a whole thread's batch of a 40,000-particle bed is ~8 MB and
// made the cost per particle-step grow with N). A row's sums are complete once its own tile
// is: its pairs with lower rows came from earlier tiles (the list is half, j > i), its seam
// and wall contacts are its own. So the tile's rows are kicked (and drifted) at once, while
// their sums and state are in cache. A pair whose partner is in a later thread's rows is
// that thread's (inbound, evaluated first), so the only rows that wait are the thread's last
// ones, which later threads' inbound pairs reach (tail_): they take those threads' buffers
// after the last tile (close_rows), with no barrier (each thread flags its buffer complete).
// (A drifted row is not read again in this pass: the pairs read the records, filled ahead of
// the tiles, later tiles reach only later rows, and later threads read the tail rows only,
// before their flag. An evaluation that records its contacts sums into the particles'
// arrays and kicks at the end.)
template <class Model>
void Engine::ForcePass<Model>::contacts(Thread& th, const Sums& S) {
  const int t = th.t;
  const size_t a = th.a, b = th.b;
  ThreadAcc& A = acc[t];
  Candidates& C = E.cand_[t];
  Candidates& G = E.gcand_[t];
  PassStats st{th.max_ov, th.max_app};
  ThreadRecords* const R = record ? &A.rec : nullptr;
  const Particles& P = E.p_;
  ListPartner<Model, ListKind::Inbound> inbound{model, mu, dt, C, E.batch_[t], hot};
  ListPartner<Model, ListKind::Pair> pairs{model, mu, dt, C, E.batch_[t], hot};
  ListPartner<Model, ListKind::Image> images{
      model, mu, dt, G, E.gbatch_[t], hot, P.id.data(), E.ghost_keys_.data(), n};
  WallPartner<Model> walls{
      model,           dt,       E.wbatch_[t],   hot,        E.wall_list_, E.wall_rows_.data(),
      E.walls_.data(), th.poses, A.loads.data(), P.id.data()};
  // (the wall entries in blocks, so that a block's batch stays in cache, and small)
  const uint32_t* ws = E.walls_on_ ? E.wall_list_.start.data() : nullptr;
  if (E.walls_on_) E.wbatch_[t].reserve(kWallBlock);
  size_t nb = 0, ng = 0, nw = 0;
  // The inbound pairs first: their share of earlier threads' rows is then complete long
  // before those threads need it, after their own tiles (the flag says when).
  if (C.in0 < C.k.size()) fill(th, size_t(C.in_reach) + 1);
  for (size_t e0 = C.in0; e0 < C.k.size(); e0 += kInboundChunk)
    nb += contact_step(inbound, e0, std::min(C.k.size(), e0 + kInboundChunk), S, st, R);
  E.done_[t].v.store(th.epoch, std::memory_order_release);
  const size_t ntile = C.tile.size() - 1;  // (tiles of kTile rows from a)
  for (size_t q = 0; q < ntile; ++q) {
    const size_t r0 = a + q * kTile, r1 = std::min(b, r0 + kTile);
    fill(th, std::max(r1, size_t(C.reach[q]) + 1));
    nb += contact_step(pairs, C.tile[q], C.tile[q + 1], S, st, R);
    if (ghosts) ng += contact_step(images, G.tile[q], G.tile[q + 1], S, st, R);
    if (E.walls_on_)
      for (uint32_t k0 = ws[r0]; k0 < ws[r1]; k0 += kWallBlock)
        nw += contact_step(walls, k0, std::min(ws[r1], k0 + kWallBlock), S, st, R);
    if (std::min(r1, th.tail_row) > r0)
      E.finish_rows(th.tail, S.ring, S.mask, r0, std::min(r1, th.tail_row), th.m2, th.m1, rec);
  }
  th.max_ov = A.max_overlap = st.max_ov;
  th.max_app = A.max_approach = st.max_app;
  A.pair_contacts = static_cast<long>(nb);
  A.ghost_contacts = static_cast<long>(ng);
  A.wall_contacts = static_cast<long>(nw);
}

// The tail rows: the later threads' inbound share of them, in thread order (deterministic),
// once each has summed it (it did so first: the wait is normally none); then the sums (and
// gravity) into the rows' forces and torques, and the tail's kicks.
template <class Model>
void Engine::ForcePass<Model>::close_rows(Thread& th, const Sums& S) {
  const int t = th.t;
  const size_t a = th.a, b = th.b;
  for (int u = t + 1; u < T; ++u) {
    const size_t lo = std::max(a, E.lo_in_[u]), hi = std::min(b, E.chunk_[u]);
    if (lo >= hi) continue;
    // (more threads than cores: after a while the waiting thread lets the others run)
    for (int spin = 0; E.done_[u].v.load(std::memory_order_acquire) != th.epoch; ++spin)
      if (spin < kSpinsBeforeYield)
        cpu_relax();
      else
        std::this_thread::yield();
    const double* Sb = E.buf_[u].back.data() - kAcc * E.lo_in_[u];
    for (size_t i = lo; i < hi; ++i)
      for (int c : {0, 1, 2, 4, 5, 6}) *S.at(i, c) += Sb[kAcc * i + c];
  }
  if (record) {
    Particles& P = E.p_;
    if (E.gravity_)
      for (size_t i = a; i < b; ++i) P.fz[i] -= P.mass[i] * mg;
    if (const double gx = E.prm_.gravity_x; gx != 0)
      for (size_t i = a; i < b; ++i) P.fx[i] += P.mass[i] * gx;
    E.kick_rows(th.tail, F, 0, a, b, th.m2, th.m1, rec);
    if (rec && th.tail == Tail::KickDrift) E.records_to_arrays(a, b);  // (released below)
  } else if (th.tail_row < b) {
    E.finish_rows(th.tail, S.ring, S.mask, th.tail_row, b, th.m2, th.m1, rec);
  }
}

// Whether the thread goes on to the next step in this region, all threads alike: at the
// barrier each has kicked and drifted its rows (the next step's inbound pairs read the
// earlier threads' tail rows) and left its largest displacements, from which each takes the
// rebuild decision.
template <class Model>
bool Engine::ForcePass<Model>::next_step(Thread& th) {
  Slot& mine = E.slots_[2 * size_t(th.t) + size_t(th.step & 1)];
  mine.m2 = th.m2;
  mine.m1 = th.m1;
  bool stop = !more || th.step + 1 == steps;
  if (!stop) {
    E.bar_->wait(T);
    double M2 = 0, M1 = 0;
    for (int u = 0; u < T; ++u) {
      const Slot& o = E.slots_[2 * size_t(u) + size_t(th.step & 1)];
      M2 = std::max(M2, o.m2);
      M1 = std::max(M1, o.m1);
    }
    stop = E.need_rebuild(M2, th.time + dt);
    if (!stop) {
      th.time += dt;
      th.m2 = M2;
      th.fresh = true;  // (the kicks wrote the records)
      th.cand_dirty = false;
      th.disp2 = M1;
      return true;
    }
  }
  if (th.t == 0) {
    evaluated = th.step + 1;
    t_last = th.time;
    tail_last = th.tail;
    due_last = th.due;
  }
  return false;
}

// The per-thread results merged in thread order (deterministic), the last evaluated step's
// displacements, time and walls' poses (thread 0's) into the engine; returns the steps.
template <class Model>
long Engine::ForcePass<Model>::finish() {
  // the records stay where each thread wrote them (a merged copy would double the peak)
  if (record) E.records_.resize(T);
  E.last_found_.resize(T);
  for (auto& l : E.loads_) l = WallLoad{};
  long np = 0, nw = 0, ngh = 0;
  for (int t = 0; t < T; ++t) {
    ThreadAcc& A = acc[t];
    E.stats_.max_overlap = std::max(E.stats_.max_overlap, A.max_overlap);
    E.stats_.max_approach = std::max(E.stats_.max_approach, A.max_approach);
    np += A.pair_contacts;
    nw += A.wall_contacts;
    ngh += A.ghost_contacts;
    if (record) std::swap(E.records_[t], A.rec);
    E.last_found_[t] = size_t(A.pair_contacts + A.ghost_contacts);
    if (E.walls_on_)
      for (size_t k = 0; k < nwalls; ++k) {
        for (int c = 0; c < 3; ++c) E.loads_[k].f[c] += A.loads[k].f[c];
        E.loads_[k].torque_z += A.loads[k].torque_z;
      }
  }
  E.stats_.pair_contacts = np;
  E.stats_.wall_contacts = nw;
  E.stats_.ghost_contacts = ngh;
  double m2 = 0, m1 = 0;
  for (int t = 0; t < T; ++t) {
    const Slot& o = E.slots_[2 * size_t(t) + size_t((evaluated - 1) & 1)];
    m2 = std::max(m2, o.m2);
    m1 = std::max(m1, o.m1);
  }
  E.max_disp2_ = m2;
  // (the displacement since the candidates' build: the tail's drift, else none since a build
  // in this evaluation)
  if (tail_last == Tail::KickDrift)
    E.cand_disp2_ = m1;
  else if (due_last)
    E.cand_disp2_ = 0;
  E.cand_dirty_ = false;
  E.time_ = t_last;
  E.epoch_ = epoch0 + uint64_t(evaluated);
  std::copy(E.tposes_.begin(), E.tposes_.begin() + nwalls, E.poses_.begin());
  // a recording evaluation is followed by a snapshot's writer: the per-row records are
  // rewritten in full by the next evaluation, so their pages are not needed meanwhile
  // (96 B per row off the run's peak resident set, which is the snapshot's)
  if (record) E.hot_.release();
  E.hot_fresh_ = primary && tail_last == Tail::KickDrift && !record;
  return evaluated;
}

template <class Model>
long Engine::forces(Tail last, long steps) {
  ForcePass<Model> pass(*this, last, steps);
#pragma omp parallel num_threads(nthreads_)
  pass.run(omp_get_thread_num());
  return pass.finish();
}

ContactSpans Engine::contacts() const {
  size_t n = 0;
  for (const auto& r : records_) n += r.pairs.size() + r.whole.size();
  return ContactSpans(n, [this](const ContactSpans::Piece& fn) {
    std::vector<ContactRecord> buf;
    buf.reserve(kRecordPiece);
    for (const auto& r : records_) {
      for (size_t a = 0; a < r.pairs.size(); a += kRecordPiece) {
        const size_t b = std::min(r.pairs.size(), a + kRecordPiece);
        buf.clear();
        for (size_t k = a; k < b; ++k) {
          const CompactContact& c = r.pairs[k];
          buf.push_back(pair_record(p_, c.i, c.j, c.f[0], c.f[1], c.f[2]));
        }
        fn(buf.data(), buf.size());
      }
      if (!r.whole.empty()) fn(r.whole.data(), r.whole.size());
    }
  });
}

}  // namespace vc::sim
