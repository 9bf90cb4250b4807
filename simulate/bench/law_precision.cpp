// What a float contact kernel could pay (docs/performance.md "What narrower arithmetic could
// pay"): the Hertz-Mindlin loop of eval_pairs (simulate/engine/contact_batch.hpp) as a
// stand-alone kernel, its arithmetic in T (float or double) and its springs in H, over 64
// batches of 256 random touching pairs held in L2: ns per contact of each, and their ratios.
// `make bench-precision`.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>
template <class S, class H>
struct Batch {  // the batch's arrays in S, its springs in H
  std::vector<S> in[16];
  std::vector<H> h[3];
  std::vector<S> f[9], ov, ap;
  explicit Batch(size_t n) {
    for (auto& v : in) v.resize(n);
    for (auto& v : h) v.resize(n);
    for (auto& v : f) v.resize(n);
    ov.resize(n);
    ap.resize(n);
  }
};
template <class T, class S, class H>
__attribute__((noinline)) void eval(Batch<S, H>& B, size_t nb, T kn43, T sqrt_2E, T c_damp, T kt8,
                                    T gt8, T mu, T dt, S& max_ov, S& max_ap) {
  const S* __restrict pdx = B.in[0].data();
  const S* __restrict pdy = B.in[1].data();
  const S* __restrict pdz = B.in[2].data();
  const S* __restrict pri = B.in[3].data();
  const S* __restrict prj = B.in[4].data();
  const S* __restrict pmi = B.in[5].data();
  const S* __restrict pmj = B.in[6].data();
  const S* __restrict pvx = B.in[7].data();
  const S* __restrict pvy = B.in[8].data();
  const S* __restrict pvz = B.in[9].data();
  const S* __restrict pwix = B.in[10].data();
  const S* __restrict pwiy = B.in[11].data();
  const S* __restrict pwiz = B.in[12].data();
  const S* __restrict pwjx = B.in[13].data();
  const S* __restrict pwjy = B.in[14].data();
  const S* __restrict pwjz = B.in[15].data();
  H* __restrict h0 = B.h[0].data();
  H* __restrict h1 = B.h[1].data();
  H* __restrict h2 = B.h[2].data();
  S* __restrict o[9];
  for (int k = 0; k < 9; ++k) o[k] = B.f[k].data();
  S* __restrict o0 = o[0];
  S* __restrict o1 = o[1];
  S* __restrict o2 = o[2];
  S* __restrict o3 = o[3];
  S* __restrict o4 = o[4];
  S* __restrict o5 = o[5];
  S* __restrict o6 = o[6];
  S* __restrict o7 = o[7];
  S* __restrict o8 = o[8];
  S* __restrict pov = B.ov.data();
  S* __restrict pap = B.ap.data();
#pragma GCC ivdep
  for (size_t m = 0; m < nb; ++m) {
    const T dx = pdx[m], dy = pdy[m], dz = pdz[m];
    const T r = std::sqrt(dx * dx + dy * dy + dz * dz), ir = T(1) / r;
    const T nx = dx * ir, ny = dy * ir, nz = dz * ir;
    const T ri = pri[m], rj = prj[m], rs = ri + rj;
    const T delta = rs - r;
    const T mi = pmi[m], mj = pmj[m], msum = mi + mj, inv = T(1) / (rs * msum);
    const T Rs = ri * rj * msum * inv, ms = mi * mj * rs * inv;
    const T a = std::sqrt(Rs * delta), q = std::sqrt(a * ms);
    const T ai = ri - T(0.5) * delta, aj = rj - T(0.5) * delta;
    const T sx = ai * pwix[m] + aj * pwjx[m], sy = ai * pwiy[m] + aj * pwjy[m],
            sz = ai * pwiz[m] + aj * pwjz[m];
    const T vx = pvx[m] - (sy * nz - sz * ny), vy = pvy[m] - (sz * nx - sx * nz),
            vz = pvz[m] - (sx * ny - sy * nx);
    const T vn = vx * nx + vy * ny + vz * nz;
    const T k_el = kn43 * a;
    T fn = k_el * delta - c_damp * sqrt_2E * q * vn;
    fn = fn > 0 ? fn : T(0);
    const T vtx = vx - vn * nx, vty = vy - vn * ny, vtz = vz - vn * nz;
    T s0 = T(h0[m]) + vtx * dt, s1 = T(h1[m]) + vty * dt, s2 = T(h2[m]) + vtz * dt;
    const T sn = s0 * nx + s1 * ny + s2 * nz;
    s0 -= sn * nx;
    s1 -= sn * ny;
    s2 -= sn * nz;
    const T kt = kt8 * a, gt = gt8 * q, fmax = mu * fn;
    const T s2n = s0 * s0 + s1 * s1 + s2 * s2;
    const bool slide = kt * kt * s2n > fmax * fmax;
    const T g = slide ? T(0) : gt;
    T ftx = -kt * s0 - g * vtx, fty = -kt * s1 - g * vty, ftz = -kt * s2 - g * vtz;
    const T ft2 = ftx * ftx + fty * fty + ftz * ftz;
    const bool capped = slide || ft2 > fmax * fmax;
    const T sc = capped && ft2 > 0 ? fmax / std::sqrt(ft2) : T(1);
    ftx *= sc;
    fty *= sc;
    ftz *= sc;
    const T ss = slide ? sc : T(1);
    h0[m] = H(s0 * ss);
    h1[m] = H(s1 * ss);
    h2[m] = H(s2 * ss);
    o0[m] = fn * nx + ftx;
    o1[m] = fn * ny + fty;
    o2[m] = fn * nz + ftz;
    const T cx = ny * ftz - nz * fty, cy = nz * ftx - nx * ftz, cz = nx * fty - ny * ftx;
    o3[m] = -ai * cx;
    o4[m] = -ai * cy;
    o5[m] = -ai * cz;
    o6[m] = -aj * cx;
    o7[m] = -aj * cy;
    o8[m] = -aj * cz;
    pov[m] = delta / (ri < rj ? ri : rj);
    pap[m] = -vn;
  }
  S mo = max_ov, ma = max_ap;
#pragma omp simd reduction(max : mo, ma)
  for (size_t m = 0; m < nb; ++m) {
    mo = pov[m] > mo ? pov[m] : mo;
    ma = pap[m] > ma ? pap[m] : ma;
  }
  max_ov = mo;
  max_ap = ma;
}
template <class T, class S, class H>
double run(const char* name) {
  const size_t nb = 256, NB = 64;
  std::vector<Batch<S, H>> bs(NB, Batch<S, H>(nb));
  std::mt19937 g(1);
  std::uniform_real_distribution<double> u(0, 1);
  for (auto& B : bs)
    for (size_t m = 0; m < nb; ++m) {
      const double r0 = 5e-4 * (0.8 + 0.4 * u(g)), r1 = 5e-4 * (0.8 + 0.4 * u(g));
      const double dist = (r0 + r1) * (1 - 0.002 * u(g));
      double x = u(g) - 0.5, y = u(g) - 0.5, z = u(g) - 0.5, n = std::sqrt(x * x + y * y + z * z);
      B.in[0][m] = S(dist * x / n);
      B.in[1][m] = S(dist * y / n);
      B.in[2][m] = S(dist * z / n);
      B.in[3][m] = S(r0);
      B.in[4][m] = S(r1);
      B.in[5][m] = S(2400 * 4.18879 * r0 * r0 * r0);
      B.in[6][m] = S(2400 * 4.18879 * r1 * r1 * r1);
      for (int k = 7; k < 10; ++k) B.in[k][m] = S(0.05 * (u(g) - 0.5));
      for (int k = 10; k < 16; ++k) B.in[k][m] = S(50 * (u(g) - 0.5));
      for (int k = 0; k < 3; ++k) B.h[k][m] = H(1e-7 * (u(g) - 0.5));
    }
  S mo = 0, ma = 0;
  const int reps = 3000;
  auto t0 = std::chrono::steady_clock::now();
  for (int r = 0; r < reps; ++r)
    for (auto& B : bs)
      eval<T, S, H>(B, nb, T(4.5e6), T(6.3e3), T(0.14), T(1.4e7), T(0.5), T(0.2), T(4.7e-6), mo,
                    ma);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double ns = s * 1e9 / (double(reps) * NB * nb);
  std::printf("%-28s %.3f ns/contact (checksum %g)\n", name, ns, double(mo + ma + bs[3].f[0][7]));
  return ns;
}
int main() {
  for (int k = 0; k < 2; ++k) {
    const double d = run<double, double, double>("double");
    const double f = run<float, float, float>("float, springs float");
    const double m = run<float, float, double>("float, springs double");
    // the law alone in float, the batch's arrays and springs double (converted at load and
    // store): what the law-only variant in the engine would be
    const double l = run<float, double, double>("float law, arrays double");
    std::printf("ratio double/float %.2f, double/mixed %.2f, double/law-only %.2f\n", d / f, d / m,
                d / l);
  }
}
