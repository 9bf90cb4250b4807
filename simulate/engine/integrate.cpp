#include "simulate/engine/engine.hpp"

#include <omp.h>
#ifdef __AVX2__
#include <immintrin.h>
#endif

#include <algorithm>
#include <cmath>

#include "error.hpp"
#include "simulate/engine/tuning.hpp"

namespace vc::sim {

using namespace tuning;

// --- integration: velocity Verlet for translation and rotation (spheres: isotropic inertia)
// v(t+dt/2) = v(t) + dt/2 F(t)/m;  x(t+dt) = x(t) + dt v(t+dt/2);  forces at t+dt;
// v(t+dt) = v(t+dt/2) + dt/2 F(t+dt)/m. The same for omega with the torque. This is the
// scheme of LIGGGHTS' fix nve/sphere; forces see the half-step velocities.

namespace {
// Velocity Verlet over rows [i0, i1): Kicks half kicks v += dt/2 F/m (and the same for
// omega), then, with Drift, x += dt v and the largest squared displacement since the last
// rebuild (max over m2). Through restrict pointers: the twenty arrays are distinct, and GCC
// vectorises the row loop only when told so (it does not through the Particles' vectors).
// Kicks = 2 is the final kick of a step and the first of the next: the same operations in
// the same order as two calls (bit for bit their result), each row read and written once.
// The forces and torques of row i are F[0..5][i - f0] (the particles' arrays, f0 = 0, or a
// block of them, Engine::finish_rows); its state is U[0..8][S * i] (x y z vx vy vz wx wy wz:
// the particles' arrays, S = 1, or the per-row records, S = kHot).
// With Drift, m1 likewise: the largest squared displacement since positions x1 y1 z1 (those
// of the last build of the contact candidates).
template <int Kicks, bool Drift, size_t S>
double verlet(const Particles& P, double* const U[9], const double* const F[6], size_t f0,
              const double* __restrict x0, const double* __restrict y0, const double* __restrict z0,
              const double* __restrict x1, const double* __restrict y1, const double* __restrict z1,
              size_t i0, size_t i1, double dt, double m2, double& m1_out) {
  double m1 = m1_out;
  const double h = 0.5 * dt;
  double* __restrict x = U[0];
  double* __restrict y = U[1];
  double* __restrict z = U[2];
  double* __restrict vx = U[3];
  double* __restrict vy = U[4];
  double* __restrict vz = U[5];
  double* __restrict wx = U[6];
  double* __restrict wy = U[7];
  double* __restrict wz = U[8];
  const double* __restrict fx = F[0] - f0;
  const double* __restrict fy = F[1] - f0;
  const double* __restrict fz = F[2] - f0;
  const double* __restrict tx = F[3] - f0;
  const double* __restrict ty = F[4] - f0;
  const double* __restrict tz = F[5] - f0;
  const double* __restrict inv_m = P.inv_mass.data();
  const double* __restrict inv_i = P.inv_inertia.data();
#pragma omp simd reduction(max : m2, m1)
  for (size_t i = i0; i < i1; ++i) {
    const double im = inv_m[i], ii = inv_i[i];
    double ux = vx[S * i], uy = vy[S * i], uz = vz[S * i], ox = wx[S * i], oy = wy[S * i],
           oz = wz[S * i];
    for (int k = 0; k < Kicks; ++k) {
      ux += h * fx[i] * im;
      uy += h * fy[i] * im;
      uz += h * fz[i] * im;
      ox += h * tx[i] * ii;
      oy += h * ty[i] * ii;
      oz += h * tz[i] * ii;
    }
    vx[S * i] = ux;
    vy[S * i] = uy;
    vz[S * i] = uz;
    wx[S * i] = ox;
    wy[S * i] = oy;
    wz[S * i] = oz;
    if (Drift) {
      x[S * i] += dt * ux;
      y[S * i] += dt * uy;
      z[S * i] += dt * uz;
      const double dx = x[S * i] - x0[i], dy = y[S * i] - y0[i], dz = z[S * i] - z0[i];
      const double d2 = dx * dx + dy * dy + dz * dz;
      m2 = d2 > m2 ? d2 : m2;
      const double ex = x[S * i] - x1[i], ey = y[S * i] - y1[i], ez = z[S * i] - z1[i];
      const double e2 = ex * ex + ey * ey + ez * ez;
      m1 = e2 > m1 ? e2 : m1;
    }
  }
  m1_out = m1;
  return m2;
}
}  // namespace

// (each thread its rows of the force pass, which it kicks at the end of that pass: chunk_)
void Engine::drift_kick() {
  hot_fresh_ = false;  // (a call's first step: the arrays hold the state)
  double m2 = max_disp2_, m1 = 0;
  Particles& P = p_;
  const double* const F[6] = {P.fx.data(), P.fy.data(), P.fz.data(),
                              P.tx.data(), P.ty.data(), P.tz.data()};
#pragma omp parallel num_threads(nthreads_) reduction(max : m2, m1)
  {
    const int t = omp_get_thread_num();
    kick_rows(Tail::Start, F, 0, chunk_[t], chunk_[t + 1], m2, m1);
  }
  max_disp2_ = m2;
  cand_disp2_ = m1;
}

// The end of the force pass for thread t: the tail's kicks (and drift) of its rows, their
// forces in F (f0 as in verlet), their state in the records (rec, hot_fresh_: a tail that
// ends the call writes it back to the arrays) or in the arrays (rec = nullptr).
// (m1: as in verlet; the candidates' reference positions have a row for every real row once
// an evaluation has run, which setup() does)
void Engine::kick_rows(Tail tail, const double* const F[6], size_t f0, size_t i0, size_t i1,
                       double& m2, double& m1, double* rec) {
  Particles& P = p_;
  double* const U[9] = {P.x.data(),  P.y.data(),  P.z.data(),  P.vx.data(), P.vy.data(),
                        P.vz.data(), P.wx.data(), P.wy.data(), P.wz.data()};
  double* const R[9] = {rec,     rec + 1, rec + 2, rec + 4, rec + 5,
                        rec + 6, rec + 8, rec + 9, rec + 10};
  const double *x1 = x1_.data(), *y1 = y1_.data(), *z1 = z1_.data();
  const double *x0 = x0_.data(), *y0 = y0_.data(), *z0 = z0_.data();
  const double dt = prm_.dt;
  if (tail == Tail::KickDrift)
    m2 = rec ? verlet<2, true, kHot>(P, R, F, f0, x0, y0, z0, x1, y1, z1, i0, i1, dt, m2, m1)
             : verlet<2, true, 1>(P, U, F, f0, x0, y0, z0, x1, y1, z1, i0, i1, dt, m2, m1);
  else if (tail == Tail::Start)
    m2 = verlet<1, true, 1>(P, U, F, f0, x0, y0, z0, x1, y1, z1, i0, i1, dt, m2, m1);
  else if (tail == Tail::Kick)
    rec ? verlet<1, false, kHot>(P, R, F, f0, x0, y0, z0, x1, y1, z1, i0, i1, dt, 0.0, m1)
        : verlet<1, false, 1>(P, U, F, f0, x0, y0, z0, x1, y1, z1, i0, i1, dt, 0.0, m1);
  if (rec && tail != Tail::KickDrift) records_to_arrays(i0, i1);
}

// The state of rows [a, b) from their records into the particles' arrays (positions,
// velocities, angular velocities): where the records hold it (hot_fresh_) and something
// else is about to read the arrays.
void Engine::records_to_arrays(size_t a, size_t b) {
  Particles& P = p_;
  const double* rec = hot_.data();
  double* const U[9] = {P.x.data(),  P.y.data(),  P.z.data(),  P.vx.data(), P.vy.data(),
                        P.vz.data(), P.wx.data(), P.wy.data(), P.wz.data()};
  constexpr int kCol[9] = {0, 1, 2, 4, 5, 6, 8, 9, 10};
  for (size_t i = a; i < b; ++i)
    for (int c = 0; c < 9; ++c) U[c][i] = rec[kHot * i + kCol[c]];
}

#ifdef __AVX2__
namespace {
// The tail's kicks (and drift) of rows [a, b) whose state is in their records (rec, kHot)
// and whose sums are in the accumulators (row i at FA + kAcc * (i & mask), zeroed
// here), each row's three 32-byte blocks as vectors: (vx vy vz m) += dt/2 (fx fy fz 0) / m and
// (wx wy wz 0) += dt/2 (tx ty tz 0) / I, Kicks times, then (x y z r) += dt (vx vy vz 0).
// The unused lanes stay as they are (m + 0, r + 0). Gravity (mg: m g, 0 without) joins the
// sums first; PF (or nullptr) gets the forces and torques where something reads them after
// the step. m2 and m1: the largest squared displacements since x0 and x1, as in verlet.
template <int Kicks, bool Drift>
void kick_records(double* __restrict rec, double* __restrict FA, size_t mask,
                  const double* __restrict inv_m, const double* __restrict inv_i,
                  const double* __restrict mass, double mg, double gx, double* const PF[6],
                  const double* const X0[3], const double* const X1[3], size_t a, size_t b,
                  double dt, double& m2_out, double& m1_out) {
  double m2 = m2_out, m1 = m1_out;  // (in registers: the references may alias the arrays)
  const __m256d h4 = _mm256_set1_pd(0.5 * dt), dt4 = _mm256_set1_pd(dt);
  // (F -= m g4: -z gravity mg, and +x gravity gx of a tilted chute; a +0 lane without it)
  const __m256d g4 = _mm256_setr_pd(gx != 0 ? -gx : 0.0, 0.0, mg, 0.0), zero = _mm256_setzero_pd();
  for (size_t i = a; i < b; ++i) {
    double* f = FA + kAcc * (i & mask);
    __m256d F = _mm256_load_pd(f);
    const __m256d T = _mm256_load_pd(f + 4);
    _mm256_store_pd(f, zero);
    _mm256_store_pd(f + 4, zero);
    F = _mm256_sub_pd(F, _mm256_mul_pd(_mm256_set1_pd(mass[i]), g4));
    if (PF) {
      alignas(32) double s[8];
      _mm256_store_pd(s, F);
      _mm256_store_pd(s + 4, T);
      for (int c = 0; c < 3; ++c) {
        PF[c][i] = s[c];
        PF[3 + c][i] = s[4 + c];
      }
    }
    double* q = rec + kHot * i;
    if (Kicks > 0) {
      const __m256d im = _mm256_set1_pd(inv_m[i]), ii = _mm256_set1_pd(inv_i[i]);
      __m256d v = _mm256_load_pd(q + 4), w = _mm256_load_pd(q + 8);
      const __m256d dv = _mm256_mul_pd(h4, F), dw = _mm256_mul_pd(h4, T);
      for (int k = 0; k < Kicks; ++k) {
        v = _mm256_fmadd_pd(dv, im, v);
        w = _mm256_fmadd_pd(dw, ii, w);
      }
      _mm256_store_pd(q + 4, v);
      _mm256_store_pd(q + 8, w);
      if (Drift) {
        const __m256d x = _mm256_fmadd_pd(dt4, _mm256_blend_pd(v, zero, 0x8), _mm256_load_pd(q));
        _mm256_store_pd(q, x);
        const double dx = q[0] - X0[0][i], dy = q[1] - X0[1][i], dz = q[2] - X0[2][i];
        const double d2 = dx * dx + dy * dy + dz * dz;
        m2 = d2 > m2 ? d2 : m2;
        const double ex = q[0] - X1[0][i], ey = q[1] - X1[1][i], ez = q[2] - X1[2][i];
        const double e2 = ex * ex + ey * ey + ez * ez;
        m1 = e2 > m1 ? e2 : m1;
      }
    }
  }
  m2_out = m2;
  m1_out = m1;
}
}  // namespace
#endif

// The last pass of the force pass over rows [a, b) of a thread, from the accumulators: each
// row's sums (and gravity) become its force and torque, the tail kicks it, and its
// accumulator is zeroed for the next evaluation (the accumulators are all zeros between
// evaluations, so no pass clears them before the sums). The particles' force arrays are
// written only where something reads them after the step (the last step of a call, or no
// tail): at 160,000 particles that spares two streams of 48 bytes per row through memory.
// With rec, the rows' state is in their records (hot_fresh_): the kicks read and write
// those, one row's three blocks at a time from its accumulator's line (kick_records; on a
// machine without AVX2 through verlet, from blocks of 64 rows), and a tail that ends the
// call writes the state back to the arrays. Else from blocks of 64 rows in L1 into verlet.
void Engine::finish_rows(Tail tail, double* FA, size_t mask, size_t a, size_t b, double& m2,
                         double& m1, double* rec) {
#ifdef __AVX2__
  if (rec) {  // (the rows' state in their records: each row's blocks as vectors)
    const Particles& P = p_;
    const double mg = gravity_ ? prm_.gravity : 0.0, gx = gravity_ ? prm_.gravity_x : 0.0;
    double* const PF[6] = {p_.fx.data(), p_.fy.data(), p_.fz.data(),
                           p_.tx.data(), p_.ty.data(), p_.tz.data()};
    const double* const X0[3] = {x0_.data(), y0_.data(), z0_.data()};
    const double* const X1[3] = {x1_.data(), y1_.data(), z1_.data()};
    const double *im = P.inv_mass.data(), *ii = P.inv_inertia.data(), *ms = P.mass.data();
    const double dt = prm_.dt;
    if (tail == Tail::KickDrift)
      kick_records<2, true>(rec, FA, mask, im, ii, ms, mg, gx, nullptr, X0, X1, a, b, dt, m2, m1);
    else if (tail == Tail::Kick)
      kick_records<1, false>(rec, FA, mask, im, ii, ms, mg, gx, PF, X0, X1, a, b, dt, m2, m1);
    else  // (None: the sums only; Start is drift_kick's)
      kick_records<0, false>(rec, FA, mask, im, ii, ms, mg, gx, PF, X0, X1, a, b, dt, m2, m1);
    if (tail != Tail::KickDrift) records_to_arrays(a, b);
    return;
  }
#endif
  alignas(64) double sf[6][kKickBlock];
  const double* const F[6] = {sf[0], sf[1], sf[2], sf[3], sf[4], sf[5]};
  const double* __restrict MASS = p_.mass.data();
  const double mg = prm_.gravity, gx = prm_.gravity_x;
  const bool keep = tail != Tail::KickDrift;
  double* const PF[6] = {p_.fx.data(), p_.fy.data(), p_.fz.data(),
                         p_.tx.data(), p_.ty.data(), p_.tz.data()};
  for (size_t r0 = a; r0 < b; r0 += kKickBlock) {
    const size_t r1 = std::min(b, r0 + kKickBlock), m = r1 - r0;
    for (size_t k = 0; k < m; ++k) {
      double* f = FA + kAcc * ((r0 + k) & mask);
      sf[0][k] = f[0];
      sf[1][k] = f[1];
      sf[2][k] = f[2];
      sf[3][k] = f[4];
      sf[4][k] = f[5];
      sf[5][k] = f[6];
      std::fill(f, f + kAcc, 0.0);
    }
    if (gravity_)
      for (size_t k = 0; k < m; ++k) sf[2][k] -= MASS[r0 + k] * mg;
    if (gx != 0)
      for (size_t k = 0; k < m; ++k) sf[0][k] += MASS[r0 + k] * gx;
    if (keep)
      for (int c = 0; c < 6; ++c) std::copy(sf[c], sf[c] + m, PF[c] + r0);
    kick_rows(tail, F, r0, r0, r1, m2, m1, rec);
  }
}

bool Engine::need_rebuild(double disp2, double time) const {
  // A pair within the list cutoff minus the skin cannot have come into contact unsighted as
  // long as the two largest displacements sum to less than the skin: 2 max|dx| < skin.
  // For a wall, the particle moves by at most max|dx| and a rotating non-axisymmetric wall
  // surface by |omega| (t - t_build) arm.
  const double d = std::sqrt(disp2);
  if (2.0 * d > prm_.skin) return ghosts_ ? ghosts_->any(true) : true;
  double sweep = 0;
  for (const auto& w : walls_)
    if (w.sweeps())
      sweep = std::max(sweep, std::fabs(w.omega) * (time - t_build_) * w.sweep_arm(rho_max_build_));
  // The ghosts are the particles within 2 r_max + skin of a seam at the rebuild; a seam that
  // turns with the vane moves by |omega| (t - t_build) rho_max relative to particles at rest,
  // which eats into the same skin (found by the wedge-vs-full-cell statistics test: without
  // it the slow outer region of a wedge packed 2% denser than the full cell).
  if (ghosts_) sweep = std::max(sweep, ghosts_->image_drift(time - t_build_, rho_max_build_));
  const bool local = d + sweep > prm_.skin;
  return ghosts_ ? ghosts_->any(local) : local;
}

}  // namespace vc::sim
