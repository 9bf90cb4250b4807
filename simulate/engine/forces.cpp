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
bool Engine::large_heap() const {
  size_t bytes = 0;
  for (const auto* cs : {&cand_, &gcand_})
    for (const Candidates& C : *cs)
      bytes += C.k.size() * (3 * sizeof(uint32_t) + 1 + sizeof(double) * H_);
  return bytes >= kTrimBytes;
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

template <class Model>
long Engine::forces(Tail last, long steps) {
  constexpr int H = Model::kHist;
  const size_t n = p_.n_real;
  const int T = nthreads_;
  const double dt = prm_.dt;
  const Model model(prm_.law);
  const double mu_pp = prm_.law.mu;
  const double mg = prm_.gravity;
  const bool record = record_;
  const bool ghosts = !ghost_pairs_.j.empty();
  const bool split_ghosts = ghosts_ && ghosts_->splits();
  Particles& P = p_;
  const double* __restrict MASS = P.mass.data();

  const size_t nwalls = walls_.size();
  tposes_.resize(nwalls * size_t(T));
  std::vector<ThreadAcc> acc(T);
  // a snapshot's records are released at the next evaluation; a recording one reserves as
  // many pair records as the last evaluation found per thread (reserved pages cost nothing
  // until written)
  records_.clear();
  if (record && last_found_.size() == size_t(T))
    for (int t = 0; t < T; ++t) acc[t].rec.pairs.reserve(last_found_[t] + last_found_[t] / 8 + 64);
  if (batch_.size() != size_t(T)) {
    batch_.resize(T);
    gbatch_.resize(T);
  }
  if (wbatch_.size() != size_t(T)) wbatch_.resize(T);
  const size_t nall = P.size();
  const double* const hot_was = hot_.data();
  hot_.reserve(kHot * nall);
  // The rows' state in the records between two steps of one call (hot_fresh_), where every
  // reader of it is in this pass: not with ghosts from other domains (their update reads
  // the arrays between the steps).
  const bool primary = !ghosts_ || ghosts_->splits();
  const bool fresh0 = hot_fresh_ && hot_.data() == hot_was;
  const double s_in = inner_skin_;
  const bool cand_dirty0 = cand_dirty_ || x1_.size() != nall;
  if (x1_.size() != nall) {
    x1_.resize(nall);
    y1_.resize(nall);
    z1_.resize(nall);
  }
  if (cand_.size() != size_t(T)) {
    cand_.resize(T);
    gcand_.resize(T);
  }
  double* const X1 = x1_.data();
  double* const Y1 = y1_.data();
  double* const Z1 = z1_.data();
  // the candidates are built again when two particles may together have closed a gap of
  // s_in since the last build (disp2: the largest displacement since; the drift's of the real
  // rows, as it is for the rebuild's criterion: positions change only through step(), and
  // the ghost rows', reduced below)
  const double disp2_0 = cand_dirty0 ? 0.0 : cand_disp2_;
  const bool trim = large_heap();
  // (page-aligned: no 32-byte block of a record straddles two cache lines)
  double* const hot = hot_.data();
  double* const rec = primary ? hot : nullptr;  // (where the kicks read and write the state)
  // Where the sums go: each thread's accumulators (Buffer), or in an evaluation that records
  // its contacts (followed by a snapshot) the particles' arrays directly, as the records'
  // order of sums wants them.
  const bool direct = record;
  double* const F6[6] = {P.fx.data(), P.fy.data(), P.fz.data(),
                         P.tx.data(), P.ty.data(), P.tz.data()};
  constexpr bool kTorque = Model::kTangential || Model::kRolling;

  // The steps after the first in the same region, where the state stays in the records
  // between them (primary) and the rebuild decision needs no other domain (the ghost layer
  // splits: its any() is local): not after an evaluation that records its contacts (a
  // snapshot follows).
  const bool more = primary && !record;
  const uint64_t epoch0 = epoch_;
  // (thread 0's account of the last evaluated step, for after the region)
  long evaluated = 0;
  double t_last = time_;
  Tail tail_last = last;
  bool due_last = false;
#pragma omp parallel num_threads(T)
  {
    const int t = omp_get_thread_num();
    const size_t a = chunk_[t], b = chunk_[t + 1];
    WallPose* const poses = tposes_.data() + nwalls * size_t(t);
    double time = time_;
    double m2 = max_disp2_;  // (the drift's, since the rebuild: a running maximum)
    double max_ov = 0, max_app = 0;
    bool fresh = fresh0, cand_dirty = cand_dirty0;
    double disp2 = disp2_0;
    for (long step = 0;; ++step) {
      const Tail tail = step + 1 < steps ? Tail::KickDrift : last;
      const uint64_t epoch = epoch0 + uint64_t(step) + 1;  // (the threads' flags: Flag)
      const bool sync_start = !fresh || nall > n;
      Slot& mine = slots_[2 * size_t(t) + size_t(step & 1)];
      double m1 = 0;  // (the tail's drift, since the candidates' build)
      for (size_t k = 0; k < nwalls; ++k) {
        const double th = walls_[k].theta0 + walls_[k].omega * time;
        poses[k] = {std::cos(th), std::sin(th), walls_[k].omega};
      }
      // The records of this evaluation's positions and half-step velocities, each thread those
      // of its own rows, which it moved, written in order of rows just before the tiles that
      // read them (fill): at 160,000 particles records written in a pass of their own were out
      // of cache again when the pairs read them. First: the images at the seams of its rows,
      // which it moves here where the ghost layer splits (with their displacement since the
      // candidates' build), and its last rows, from the first one that the inbound pairs of
      // later threads reach (tail_); the others then read nothing of it that is not written.
      const size_t tail_row = direct ? a : tail_[t];  // (own rows from here wait: later threads)
      size_t filled = fresh ? b : a;  // (fresh: the last evaluation's kicks wrote them)
      auto fill = [&](size_t upto) {  // the records of rows [filled, upto), up to the tail's
        upto = std::min(upto, tail_[t]);
        if (upto > filled) {
          fill_records(P, hot, filled, upto);
          filled = upto;
        }
      };
      {
        const size_t g0 = n + gchunk_[t], g1 = n + gchunk_[t + 1];
        // (where the owners' state is in their records, the images are made from those
        // directly, not through the arrays: 7 % of the small wedge's samples at 2 threads
        // went to the owners' records into the arrays, the images' arrays and their records;
        // not for an evaluation that records its contacts, whose images' arrays are read)
        if (!(split_ghosts && fresh && !record &&
              ghosts_->update_ghost_records(hot, kHot, n, g0 - n, g1 - n))) {
          if (split_ghosts) {
            if (fresh)  // (the images' owners are this thread's rows)
              for (size_t g = g0 - n; g < g1 - n; ++g) {
                const size_t o = ghosts_->owner(g);
                records_to_arrays(o, o + 1);
              }
            ghosts_->update_ghosts(P, g0 - n, g1 - n);
          }
          fill_records(P, hot, g0, g1);
        }
        const double d2 = cand_dirty ? 0.0 : record_displacement2(hot, X1, Y1, Z1, g0, g1);
        if (!fresh) fill_records(P, hot, tail_[t], b);
        // (nothing to wait for where the records are the last kicks' and there are no seam
        // images: every thread takes the same branch)
        if (sync_start) {
          mine.d2 = d2;
          bar_->wait(T);
          for (int u = 0; u < T; ++u)
            disp2 = std::max(disp2, slots_[2 * size_t(u) + size_t(step & 1)].d2);
        }
      }
      // the candidates of this thread's rows (every thread takes the same decision)
      const bool due = cand_dirty || 4.0 * disp2 >= s_in * s_in;
      if (due) {
        fill(b);
        // The run's peak of memory: a build holds the old and the new candidates, and the old
        // ones stay resident in the heap until trimmed (below, where they are large).
        const RowPos q{hot, hot + 1, hot + 2, hot + 3, kHot};
        build_candidates(pairs_, a, b, lo_in_[t], b, kTile, q, s_in, H, cand_[t]);
        if (ghosts) build_candidates(ghost_pairs_, a, b, a, SIZE_MAX, kTile, q, s_in, H, gcand_[t]);
#pragma omp for schedule(static)
        for (size_t r = 0; r < nall; ++r) {
          const bool in_rec = (fresh && r < n) || r >= n;  // (the images: always)
          X1[r] = in_rec ? hot[kHot * r] : P.x[r];
          Y1[r] = in_rec ? hot[kHot * r + 1] : P.y[r];
          Z1[r] = in_rec ? hot[kHot * r + 2] : P.z[r];
        }
        if (trim) {
#pragma omp single
          malloc_trim(0);  // (the old candidates)
        }
      }
      ThreadAcc& A = acc[t];
      if (walls_on_) A.loads.assign(nwalls, WallLoad{});
      // Own rows in the ring (all zeros here: finish_rows), the inbound pairs' share of
      // earlier threads' rows in the thread's buffer (size_buffers), its base shifted so that
      // row i is at kAcc * i. The ring holds the widest window of rows whose sums are open at
      // once: a tile's first row (the tail's first, where the tile reaches the tail rows, which
      // stay open to the end) up to the farthest partner of it, of the tiles before it and of
      // the inbound pairs.
      if (direct)
        for (double* F : F6) std::fill(F + a, F + b, 0.0);
      Buffer& Bf = buf_[t];
      double* RA = nullptr;  // the ring (row i at slot i & mask)
      size_t mask = 0;
      if (!direct) {
        const Candidates& C = cand_[t];
        // (end: the farthest row that the inbound pairs and the tiles so far have opened)
        size_t need = 1, end = C.in0 < C.k.size() ? size_t(C.in_reach) + 1 : a;
        for (size_t q = 0; q + 1 < C.tile.size(); ++q) {
          const size_t r0 = a + q * kTile, r1 = std::min(b, r0 + kTile);
          end = std::max(end, std::min(b, std::max(r1, size_t(C.reach[q]) + 1)));
          need = std::max(need, end - std::min(r0, tail_row));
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
        RA = Bf.ring.data();
        mask = Bf.ring_rows - 1;
      }
      // component c (0-2 force, 4-6 torque, the accumulators' layout) of own row i's sums
      auto sum_at = [&](size_t i, int c) -> double& {
        return direct ? F6[c < 3 ? c : c - 1][i] : RA[kAcc * (i & mask) + c];
      };
      const size_t len = Bf.rows;
      if (len) std::fill(Bf.back.data(), Bf.back.data() + kAcc * len, 0.0);
      double* const back = len ? Bf.back.data() - kAcc * lo_in_[t] : RA;
      auto sums = [&](auto torque, auto pair, auto inbound, const ContactBatch& B, size_t m_n) {
        constexpr bool Tq = decltype(torque)::value, Pr = decltype(pair)::value,
                       In = decltype(inbound)::value;
        if (direct)
          accumulate_direct<Tq, Pr, In>(B, m_n, F6, back);
        else
          accumulate<Tq, Pr, In>(B, m_n, RA, mask, back);
      };
      using Torque = std::integral_constant<bool, kTorque>;

      // Particle pairs, then seam ghosts (full style: force on i only), then walls, in tiles of
      // rows so that a tile's batch stays in cache between its three passes (a whole thread's
      // batch of a 40,000-particle bed is ~8 MB and made the cost per particle-step grow with
      // N). A row's sums are complete once its own tile is: its pairs with lower rows came from
      // earlier tiles (the list is half, j > i), its seam and wall contacts are its own. So the
      // tile's rows are kicked (and drifted) at once, while their sums and state are in cache.
      // A pair whose partner is in a later thread's rows is that thread's (inbound, evaluated
      // first), so the only rows that wait are the thread's last ones, which later threads'
      // inbound pairs reach (tail_): they take those threads' buffers after the last tile, with
      // no barrier (each thread flags its buffer complete). (A drifted row is not read again in
      // this pass: the pairs read the records, filled ahead of the tiles, later tiles reach
      // only later rows, and later threads read the tail rows only, before their flag. An
      // evaluation that records its contacts sums into the particles' arrays and kicks at the
      // end.)
      size_t nb = 0, ng = 0;
      long nwall = 0;
      const uint32_t* ws = walls_on_ ? wall_list_.start.data() : nullptr;
      double* whist = walls_on_ ? wall_list_.hist.data() : nullptr;
      WallBatch& WB = wbatch_[t];
      // in blocks of entries, so that a block's batch stays in cache (and small)
      if (walls_on_) WB.reserve(kWallBlock);
      auto wall_pass = [&](size_t r0, size_t r1) {
        // walls: closest point of the wall's surface, the same law with R* = R_i, m* = m_i;
        // the wall's surface moves at Omega z x q and spins at Omega z (rolling). A thread's
        // own rows only: its shares of pairs and walls are balanced as a whole
        // (partition_rows). (The law's rounding in a batch differs from one by one in the
        // last bits: positions 1e-13 m after 3,000 steps of the small wedge.)
        // Everything the loops use in locals of their own: a store of a touch flag (a byte)
        // may alias any object whose address is known outside, so GCC reloaded the batch's
        // array pointers, the records' base and the ring after each one (and a sum or a
        // wall's load, doubles, the statistics' references).
        const double* const rec_of = hot;  // x y z r | vx vy vz m | wx wy wz per row
        const uint32_t* const rows = wall_rows_.data();
        const uint32_t* const wall_of = wall_list_.j.data();
        uint8_t* const touch = wall_list_.touch.data();
        const Wall* const W = walls_.data();
        double* const hist = whist;
        uint32_t* const bk = WB.k.data();
        double* in[WallBatch::kIn];
        double* out[WallBatch::kOut];
        double* bh[kMaxHist];
        for (int c = 0; c < WallBatch::kIn; ++c) in[c] = WB.in[c].data();
        for (int c = 0; c < WallBatch::kOut; ++c) out[c] = WB.out[c].data();
        for (int q = 0; q < kMaxHist; ++q) bh[q] = WB.h[q].data();
        double* const barm = WB.arm.data();
        double* const bq[3] = {WB.q[0].data(), WB.q[1].data(), WB.q[2].data()};
        WallLoad* const loads = A.loads.data();
        // (sum_at, on copies of its inputs)
        auto sum_of = [direct = direct, RA = RA, mask = mask, F6](size_t i, int c) {
          return direct ? F6[c < 3 ? c : c - 1] + i : RA + kAcc * (i & mask) + c;
        };
        double mo = max_ov, ma = max_app;
        long touching_walls = 0;
        for (uint32_t k0 = ws[r0]; k0 < ws[r1]; k0 += kWallBlock) {
          const uint32_t k1 = std::min(ws[r1], k0 + kWallBlock);
          // 1. closest points and the law's inputs of the touching entries, into the batch
          size_t nwb = 0;
          for (uint32_t k = k0; k < k1; ++k) {
            const uint32_t i = rows[k];
            const uint32_t wk = wall_of[k];
            const Wall& w = W[wk];
            const WallPose& ps = poses[wk];
            const double* hr = rec_of + kHot * i;
            const WallHit hh = wall_query(w, ps, hr[0], hr[1], hr[2]);
            const double ri = hr[3];
            const double delta = ri - hh.D;
            if (delta <= 0) {
              touch[k] = 0;
              continue;
            }
            double* wh = hist + size_t(H) * k;
            if (H > 0 && !touch[k])
              for (int q = 0; q < H; ++q) wh[q] = 0.0;
            touch[k] = 1;
            const size_t e = nwb++;
            bk[e] = k;
            const double arm = hh.D;  // centre to contact point: -D n
            const double vwx = -ps.omega * hh.qy, vwy = ps.omega * hh.qx;
            const double vx = hr[4], vy = hr[5], vz = hr[6], wx = hr[8], wy = hr[9], wz = hr[10];
            in[NX][e] = hh.nx;
            in[NY][e] = hh.ny;
            in[NZ][e] = hh.nz;
            in[DELTA][e] = delta;
            in[RS][e] = ri;
            in[MS][e] = hr[7];
            in[VX][e] = vx - arm * (wy * hh.nz - wz * hh.ny) - vwx;
            in[VY][e] = vy - arm * (wz * hh.nx - wx * hh.nz) - vwy;
            in[VZ][e] = vz - arm * (wx * hh.ny - wy * hh.nx);
            in[WX][e] = wx;
            in[WY][e] = wy;
            in[WZ][e] = wz - ps.omega;
            in[MU][e] = w.friction;
            for (int q = 0; q < H; ++q) bh[q][e] = wh[q];
            barm[e] = arm;
            bq[0][e] = hh.qx;
            bq[1][e] = hh.qy;
            bq[2][e] = hh.qz;
          }
          // 2. the law over the batch
          eval_walls(model, WB, nwb, dt);
          // 3. history back, sums, the walls' reactions, statistics, records
          for (size_t e = 0; e < nwb; ++e) {
            const uint32_t k = bk[e];
            const uint32_t i = rows[k];
            const uint32_t wk = wall_of[k];
            double* wh = hist + size_t(H) * k;
            for (int q = 0; q < H; ++q) wh[q] = bh[q][e];
            const double fx = out[FX][e], fy = out[FY][e], fz = out[FZ][e];
            const double ftx = out[FTX][e], fty = out[FTY][e], ftz = out[FTZ][e];
            const double mx = out[MX][e], my = out[MY][e], mz = out[MZ][e];
            const double nx = in[NX][e], ny = in[NY][e], nz = in[NZ][e];
            const double arm = barm[e], qx = bq[0][e], qy = bq[1][e], qz = bq[2][e];
            // (row i's sums: fx fy fz - tx ty tz in the accumulators, or the particles' arrays)
            double* const fs[7] = {sum_of(i, 0), sum_of(i, 1), sum_of(i, 2), nullptr,
                                   sum_of(i, 4), sum_of(i, 5), sum_of(i, 6)};
            *fs[0] += fx;
            *fs[1] += fy;
            *fs[2] += fz;
            if (Model::kTangential || Model::kRolling) {
              const double cx = ny * ftz - nz * fty, cy = nz * ftx - nx * ftz,
                           cz = nx * fty - ny * ftx;
              *fs[4] += mx - arm * cx;
              *fs[5] += my - arm * cy;
              *fs[6] += mz - arm * cz;
            }
            // the reaction on the wall: -F at q, and the rolling torque -M
            WallLoad& wl = loads[wk];
            wl.f[0] -= fx;
            wl.f[1] -= fy;
            wl.f[2] -= fz;
            wl.torque_z -= qx * fy - qy * fx + mz;
            ++touching_walls;
            const double ri = in[RS][e];
            mo = std::max(mo, in[DELTA][e] / ri);
            ma = std::max(ma, -out[VN][e]);
            if (record) {
              ContactRecord cr;
              cr.i = static_cast<int32_t>(P.id[i]);
              cr.j = -static_cast<int32_t>(wk) - 1;
              cr.f[0] = fx;
              cr.f[1] = fy;
              cr.f[2] = fz;
              cr.branch[0] = qx - rec_of[kHot * i];
              cr.branch[1] = qy - rec_of[kHot * i + 1];
              cr.branch[2] = qz - rec_of[kHot * i + 2];
              cr.point[0] = qx;
              cr.point[1] = qy;
              cr.point[2] = qz;
              A.rec.whole.push_back(cr);
            }
          }
        }
        max_ov = mo;
        max_app = ma;
        nwall += touching_walls;
      };
      // the touching ones of candidates [e0, e1) of C through the law into B, the history back;
      // returns their number
      auto law_pass = [&](Candidates& C, size_t e0, size_t e1, ContactBatch& B) {
        const size_t m_n = touching<H>(C, e0, e1, hot, B);
        pack<H>(B, m_n, C.h.data(), hot);
        eval_pairs(model, B, m_n, mu_pp, dt, max_ov, max_app);
        if (H > 0) unpack_history<H>(B, m_n, C.h.data());
        return m_n;
      };
      // the same for pairs, and their sums (inbound: row i's share into the buffer) and records
      auto pair_pass = [&](Candidates& C, size_t e0, size_t e1, auto inbound) {
        ContactBatch& B = batch_[t];
        const size_t m_n = law_pass(C, e0, e1, B);
        nb += m_n;
        sums(Torque{}, std::true_type{}, inbound, B, m_n);
        if (record) {
          const uint32_t* BI = B.i.data();
          const uint32_t* BJ = B.j.data();
          const double *o0 = B.f[0].data(), *o1 = B.f[1].data(), *o2 = B.f[2].data();
          for (size_t m = 0; m < m_n; ++m)
            A.rec.pairs.push_back({BI[m], BJ[m], {o0[m], o1[m], o2[m]}});
        }
      };
      // The inbound pairs first: their share of earlier threads' rows is then complete long
      // before those threads need it, after their own tiles (the flag says when).
      {
        Candidates& C = cand_[t];
        if (C.in0 < C.k.size()) fill(size_t(C.in_reach) + 1);
        for (size_t e0 = C.in0; e0 < C.k.size(); e0 += kInboundChunk)
          pair_pass(C, e0, std::min(C.k.size(), e0 + kInboundChunk), std::true_type{});
        done_[t].v.store(epoch, std::memory_order_release);
      }
      const size_t ntile = cand_[t].tile.size() - 1;  // (tiles of kTile rows from a)
      for (size_t q = 0; q < ntile; ++q) {
        const size_t r0 = a + q * kTile, r1 = std::min(b, r0 + kTile);
        fill(std::max(r1, size_t(cand_[t].reach[q]) + 1));
        pair_pass(cand_[t], cand_[t].tile[q], cand_[t].tile[q + 1], std::false_type{});
        if (ghosts) {
          ContactBatch& B = gbatch_[t];
          Candidates& C = gcand_[t];
          const size_t m_n = law_pass(C, C.tile[q], C.tile[q + 1], B);
          ng += m_n;
          sums(Torque{}, std::false_type{}, std::false_type{}, B, m_n);
          if (record) {
            const uint32_t* BI = B.i.data();
            const uint32_t* BJ = B.j.data();
            const double *o0 = B.f[0].data(), *o1 = B.f[1].data(), *o2 = B.f[2].data();
            for (size_t m = 0; m < m_n; ++m) {
              const uint32_t i = BI[m];
              // each seam pair is evaluated from both sides; write it once (from the smaller
              // id; a particle touching its own image: from the image of shift 1), the branch
              // vector pointing to the image, as the contact is seen by i
              const uint32_t j = BJ[m];
              const uint64_t gid = P.id[j];
              if (P.id[i] < gid || (P.id[i] == gid && (ghost_keys_[j - n] >> 32) == 1))
                A.rec.pairs.push_back({i, j, {o0[m], o1[m], o2[m]}});
            }
          }
        }
        if (walls_on_) wall_pass(r0, r1);
        if (std::min(r1, tail_row) > r0)
          finish_rows(tail, RA, mask, r0, std::min(r1, tail_row), m2, m1, rec);
      }
      // The tail rows: the later threads' inbound share of them, in thread order (deterministic),
      // once each has summed it (it did so first: the wait is normally none).
      for (int u = t + 1; u < T; ++u) {
        const size_t lo = std::max(a, lo_in_[u]), hi = std::min(b, chunk_[u]);
        if (lo >= hi) continue;
        // (more threads than cores: after a while the waiting thread lets the others run)
        for (int spin = 0; done_[u].v.load(std::memory_order_acquire) != epoch; ++spin)
          if (spin < kSpinsBeforeYield)
            cpu_relax();
          else
            std::this_thread::yield();
        const double* Sb = buf_[u].back.data() - kAcc * lo_in_[u];
        for (size_t i = lo; i < hi; ++i)
          for (int c : {0, 1, 2, 4, 5, 6}) sum_at(i, c) += Sb[kAcc * i + c];
      }
      // the sums (and gravity) into the rows' forces and torques, then the tail's kicks
      if (direct) {
        if (gravity_)
          for (size_t i = a; i < b; ++i) P.fz[i] -= MASS[i] * mg;
        kick_rows(tail, F6, 0, a, b, m2, m1, rec);
        if (rec && tail == Tail::KickDrift) records_to_arrays(a, b);  // (released below)
      } else if (tail_row < b) {
        finish_rows(tail, RA, mask, tail_row, b, m2, m1, rec);
      }
      A.max_overlap = max_ov;
      A.max_approach = max_app;
      A.pair_contacts = static_cast<long>(nb);
      A.ghost_contacts = static_cast<long>(ng);
      A.wall_contacts = nwall;
      mine.m2 = m2;
      mine.m1 = m1;
      // The next step in this region, all threads alike: at the barrier each has kicked and
      // drifted its rows (the next step's inbound pairs read the earlier threads' tail rows)
      // and left its largest displacements, from which each takes the rebuild decision.
      bool stop = !more || step + 1 == steps;
      if (!stop) {
        bar_->wait(T);
        double M2 = 0, M1 = 0;
        for (int u = 0; u < T; ++u) {
          const Slot& o = slots_[2 * size_t(u) + size_t(step & 1)];
          M2 = std::max(M2, o.m2);
          M1 = std::max(M1, o.m1);
        }
        stop = need_rebuild(M2, time + dt);
        if (!stop) {
          time += dt;
          m2 = M2;
          fresh = true;  // (the kicks wrote the records)
          cand_dirty = false;
          disp2 = M1;
        }
      }
      if (stop) {
        if (t == 0) {
          evaluated = step + 1;
          t_last = time;
          tail_last = tail;
          due_last = due;
        }
        break;
      }
    }  // (steps)
  }

  // merge the per-thread results in thread order (deterministic)
  // the records stay where each thread wrote them (a merged copy would double the peak)
  if (record) records_.resize(T);
  last_found_.resize(T);
  for (auto& l : loads_) l = WallLoad{};
  long np = 0, nw = 0, ngh = 0;
  for (int t = 0; t < T; ++t) {
    ThreadAcc& A = acc[t];
    stats_.max_overlap = std::max(stats_.max_overlap, A.max_overlap);
    stats_.max_approach = std::max(stats_.max_approach, A.max_approach);
    np += A.pair_contacts;
    nw += A.wall_contacts;
    ngh += A.ghost_contacts;
    if (record) std::swap(records_[t], A.rec);
    last_found_[t] = size_t(A.pair_contacts + A.ghost_contacts);
    if (walls_on_)
      for (size_t k = 0; k < walls_.size(); ++k) {
        for (int c = 0; c < 3; ++c) loads_[k].f[c] += A.loads[k].f[c];
        loads_[k].torque_z += A.loads[k].torque_z;
      }
  }
  stats_.pair_contacts = np;
  stats_.wall_contacts = nw;
  stats_.ghost_contacts = ngh;
  // the last evaluated step's displacements, time and walls' poses (thread 0's)
  double m2 = 0, m1 = 0;
  for (int t = 0; t < T; ++t) {
    const Slot& o = slots_[2 * size_t(t) + size_t((evaluated - 1) & 1)];
    m2 = std::max(m2, o.m2);
    m1 = std::max(m1, o.m1);
  }
  max_disp2_ = m2;
  // (the displacement since the candidates' build: the tail's drift, else none since a build
  // in this evaluation)
  if (tail_last == Tail::KickDrift)
    cand_disp2_ = m1;
  else if (due_last)
    cand_disp2_ = 0;
  cand_dirty_ = false;
  time_ = t_last;
  epoch_ = epoch0 + uint64_t(evaluated);
  std::copy(tposes_.begin(), tposes_.begin() + nwalls, poses_.begin());
  // a recording evaluation is followed by a snapshot's writer: the per-row records are
  // rewritten in full by the next evaluation, so their pages are not needed meanwhile
  // (96 B per row off the run's peak resident set, which is the snapshot's)
  if (record) hot_.release();
  hot_fresh_ = primary && tail_last == Tail::KickDrift && !record;
  return evaluated;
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
