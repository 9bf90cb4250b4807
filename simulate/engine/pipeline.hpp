// The contact pipeline of one thread's force pass (Engine::forces). Every partner of a
// particle goes through the same four steps, over a batch of entries at a time:
//   gather      the touching entries and what the law reads of them, into a batch;
//   law         the contact law over the batch (vectorised), the history back, statistics;
//   accumulate  forces and torques into the rows' sums (Sums), a wall's reaction into its load;
//   record      the contact records, where the evaluation is followed by a snapshot.
// A partner kind says how it does each step; contact_step() runs them in that order. Three
// kinds: another particle of the half list (Newton's third law), a seam image (the full
// style: i only) and a wall, a partner with its own kinematics (infinite radius and mass, a
// surface that turns with the vane).
#pragma once

#include <cstddef>
#include <cstdint>

#include "simulate/engine/contact_batch.hpp"
#include "simulate/engine/engine.hpp"
#include "simulate/engine/walls.hpp"

namespace vc::sim::batch {

// Where one thread's sums of its own row i go, component c (0-2 force, 4-6 torque: the
// accumulators' layout, kAcc): the ring of its Buffer (row i at slot i & mask), or, in an
// evaluation that records its contacts, the particles' arrays directly, as the records'
// order of sums wants them. `back`: the inbound pairs' share of earlier threads' rows, row i
// at back + kAcc * i.
struct Sums {
  bool direct = false;
  double* F[6] = {};  // fx fy fz tx ty tz
  double* ring = nullptr;
  size_t mask = 0;
  double* back = nullptr;
  double* at(size_t i, int c) const {
    return direct ? F[c < 3 ? c : c - 1] + i : ring + kAcc * (i & mask) + c;
  }
};

// the largest overlap (over the smaller radius) and approach speed a thread's passes saw
struct PassStats {
  double max_ov = 0, max_app = 0;
};

// The particles of a neighbour list's candidates. Pair: the half list, +F on i and -F on j;
// Inbound: the same, with i in an earlier thread's rows (its share into Sums::back); Image: a
// seam image as j (full style), only i, whose partner's real particle gets its share from its
// own image pair across the other seam.
enum class ListKind { Pair, Inbound, Image };

template <class Model, ListKind Kind>
struct ListPartner {
  static constexpr int H = Model::kHist;
  static constexpr bool kTorque = Model::kTangential || Model::kRolling;
  const Model& model;
  double mu, dt;
  Candidates& C;
  ContactBatch& B;
  const double* hot;  // the per-row records (kHot)
  // (for the seam images' records: the rows' ids, the images' keys, the real rows)
  const uint64_t* id = nullptr;
  const uint64_t* ghost_keys = nullptr;
  size_t n_real = 0;

  size_t gather(size_t e0, size_t e1) {
    const size_t m = touching<H, Model::kReaches>(C, e0, e1, hot, B, model.normal.reach());
    pack<H>(B, m, C.h.data(), hot);
    return m;
  }
  void law(size_t m, PassStats& s) {
    eval_pairs(model, B, m, mu, dt, s.max_ov, s.max_app);
    if (H > 0) unpack_history<H>(B, m, C.h.data());
  }
  void accumulate(size_t m, const Sums& S) {
    constexpr bool Pr = Kind != ListKind::Image, In = Kind == ListKind::Inbound;
    if (S.direct)
      batch::accumulate_direct<kTorque, Pr, In>(B, m, S.F, S.back);
    else
      batch::accumulate<kTorque, Pr, In>(B, m, S.ring, S.mask, S.back);
  }
  void record(size_t m, ThreadRecords& R) const {
    const uint32_t* BI = B.i.data();
    const uint32_t* BJ = B.j.data();
    const double *o0 = B.f[0].data(), *o1 = B.f[1].data(), *o2 = B.f[2].data();
    for (size_t e = 0; e < m; ++e) {
      const uint32_t i = BI[e], j = BJ[e];
      if constexpr (Kind == ListKind::Image) {
        // each seam pair is evaluated from both sides; written once (from the smaller id; a
        // particle touching its own image: from the image of shift 1), the branch vector
        // pointing to the image, as the contact is seen by i
        const uint64_t gid = id[j];
        if (!(id[i] < gid || (id[i] == gid && (ghost_keys[j - n_real] >> 32) == 1))) continue;
      }
      R.pairs.push_back({i, j, {o0[e], o1[e], o2[e]}});
    }
  }
};

// The walls of a thread's rows, entries of the wall list: the closest point of the wall's
// surface, the same law with R* = R_i and m* = m_i; the surface moves at Omega z x q and
// spins at Omega z (rolling). The reaction on the wall, -F at q and the rolling torque -M,
// goes to its load. (The law's rounding in a batch differs from one by one in the last
// bits: positions 1e-13 m after 3,000 steps of the small wedge.)
template <class Model>
struct WallPartner {
  static constexpr int H = Model::kHist;
  static constexpr bool kTorque = Model::kTangential || Model::kRolling;
  const Model& model;
  double dt;
  WallBatch& B;
  const double* hot;     // the per-row records: x y z r | vx vy vz m | wx wy wz -
  PairList& L;           // the wall list: j = wall, touch flags, history
  const uint32_t* rows;  // the row of each entry
  const Wall* walls;
  const WallPose* poses;  // the walls' poses at this step
  WallLoad* loads;        // this thread's, per wall
  const uint64_t* id;     // the rows' ids (records)

  // Everything the loops use in locals of their own: a store of a touch flag (a byte) may
  // alias any object whose address is known outside, so GCC reloaded the batch's array
  // pointers, the records' base and the sums after each one.
  size_t gather(uint32_t k0, uint32_t k1) {
    const double* const rec = hot;
    const uint32_t* const row = rows;
    const uint32_t* const wall_of = L.j.data();
    uint8_t* const touch = L.touch.data();
    const Wall* const W = walls;
    const WallPose* const ps = poses;
    double* const hist = L.hist.data();
    uint32_t* const bk = B.k.data();
    double* in[WallBatch::kIn];
    double* bh[kMaxHist];
    for (int c = 0; c < WallBatch::kIn; ++c) in[c] = B.in[c].data();
    for (int q = 0; q < kMaxHist; ++q) bh[q] = B.h[q].data();
    double* const barm = B.arm.data();
    double* const bq[3] = {B.q[0].data(), B.q[1].data(), B.q[2].data()};
    // (touching: overlap above minus the normal part's reach, where it has one)
    const double apart = Model::kReaches ? -model.normal.reach() : 0.0;
    size_t m = 0;
    for (uint32_t k = k0; k < k1; ++k) {
      const uint32_t i = row[k];
      const uint32_t wk = wall_of[k];
      const WallPose& p = ps[wk];
      const double* hr = rec + kHot * i;
      const WallHit hh = wall_query(W[wk], p, hr[0], hr[1], hr[2]);
      const double ri = hr[3];
      const double delta = ri - hh.D;
      if (delta <= apart) {
        touch[k] = 0;
        continue;
      }
      double* wh = hist + size_t(H) * k;
      if (H > 0 && !touch[k])
        for (int q = 0; q < H; ++q) wh[q] = 0.0;
      touch[k] = 1;
      const size_t e = m++;
      bk[e] = k;
      const double arm = hh.D;  // centre to contact point: -D n
      const double vwx = -p.omega * hh.qy, vwy = p.omega * hh.qx;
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
      in[WZ][e] = wz - p.omega;
      in[MU][e] = W[wk].friction;
      for (int q = 0; q < H; ++q) bh[q][e] = wh[q];
      barm[e] = arm;
      bq[0][e] = hh.qx;
      bq[1][e] = hh.qy;
      bq[2][e] = hh.qz;
    }
    return m;
  }
  void law(size_t m, PassStats& s) {
    eval_walls(model, B, m, dt);
    const uint32_t* const bk = B.k.data();
    double* const hist = L.hist.data();
    double mo = s.max_ov, ma = s.max_app;
    for (size_t e = 0; e < m; ++e) {
      double* wh = hist + size_t(H) * bk[e];
      for (int q = 0; q < H; ++q) wh[q] = B.h[q][e];
      mo = std::max(mo, B.in[DELTA][e] / B.in[RS][e]);
      ma = std::max(ma, -B.out[VN][e]);
    }
    s.max_ov = mo;
    s.max_app = ma;
  }
  void accumulate(size_t m, const Sums& sums) {
    const Sums S = sums;
    const uint32_t* const bk = B.k.data();
    const uint32_t* const row = rows;
    const uint32_t* const wall_of = L.j.data();
    const double* out[WallBatch::kOut];
    for (int c = 0; c < WallBatch::kOut; ++c) out[c] = B.out[c].data();
    const double *nx = B.in[NX].data(), *ny = B.in[NY].data(), *nz = B.in[NZ].data();
    const double* const barm = B.arm.data();
    const double *bqx = B.q[0].data(), *bqy = B.q[1].data();
    WallLoad* const load = loads;
    for (size_t e = 0; e < m; ++e) {
      const uint32_t k = bk[e];
      const uint32_t i = row[k];
      const double fx = out[FX][e], fy = out[FY][e], fz = out[FZ][e];
      *S.at(i, 0) += fx;
      *S.at(i, 1) += fy;
      *S.at(i, 2) += fz;
      if (kTorque) {
        const double ftx = out[FTX][e], fty = out[FTY][e], ftz = out[FTZ][e];
        const double cx = ny[e] * ftz - nz[e] * fty, cy = nz[e] * ftx - nx[e] * ftz,
                     cz = nx[e] * fty - ny[e] * ftx;
        *S.at(i, 4) += out[MX][e] - barm[e] * cx;
        *S.at(i, 5) += out[MY][e] - barm[e] * cy;
        *S.at(i, 6) += out[MZ][e] - barm[e] * cz;
      }
      WallLoad& wl = load[wall_of[k]];
      wl.f[0] -= fx;
      wl.f[1] -= fy;
      wl.f[2] -= fz;
      wl.torque_z -= bqx[e] * fy - bqy[e] * fx + out[MZ][e];
    }
  }
  void record(size_t m, ThreadRecords& R) const {
    for (size_t e = 0; e < m; ++e) {
      const uint32_t k = B.k[e];
      const uint32_t i = rows[k];
      const double* hr = hot + kHot * i;
      const double qx = B.q[0][e], qy = B.q[1][e], qz = B.q[2][e];
      ContactRecord cr;
      cr.i = static_cast<int32_t>(id[i]);
      cr.j = -static_cast<int32_t>(L.j[k]) - 1;
      cr.f[0] = B.out[FX][e];
      cr.f[1] = B.out[FY][e];
      cr.f[2] = B.out[FZ][e];
      cr.branch[0] = qx - hr[0];
      cr.branch[1] = qy - hr[1];
      cr.branch[2] = qz - hr[2];
      cr.point[0] = qx;
      cr.point[1] = qy;
      cr.point[2] = qz;
      R.whole.push_back(cr);
    }
  }
};

// One batch of a partner's entries [e0, e1) through the pipeline; returns the touching ones.
// (rec: the thread's records where the evaluation records its contacts, else null)
template <class Partner>
size_t contact_step(Partner& p, size_t e0, size_t e1, const Sums& S, PassStats& stats,
                    ThreadRecords* rec) {
  const size_t m = p.gather(e0, e1);
  p.law(m, stats);
  p.accumulate(m, S);
  if (rec) p.record(m, *rec);
  return m;
}

}  // namespace vc::sim::batch
