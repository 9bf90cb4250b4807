// The steps of the contact pipeline over batches of contacts (Engine::forces runs them).
//
// One contact kernel for every partner (particle, seam ghost, wall): contact geometry ->
// the law (ContactModel::eval) -> accumulation of forces, torques, wall loads, statistics
// and contact records. Pairs go through it in passes per thread and tile of rows, so that
// the law runs over a contiguous batch of touching pairs without branches or gathers:
//   0. build_candidates() (now and then): the list entries that may touch before any
//      particle has moved by half the inner skin;
//   1. touching(): the candidates whose spheres overlap, compacted; pack(): a copy of what
//      the law reads of them (from the per-row records, kHot);
//   2. eval_pairs(): sphere-sphere geometry and the law for the whole batch (vectorised),
//      forces and torques into the batch's arrays; 3. the history back beside the list;
//   4. accumulate: force on i and -force on j (Newton's third law; a ghost partner is the
//      image of a real particle that gets its share from its own image pair across the
//      other seam, so only i is accumulated), torques, records.
// Walls: a closest-point query per entry (a switch on the kind of wall), then the same law
// over a batch of the touching ones (eval_walls, vectorised: one by one it cost ~34 ns per
// contact, 14 % of the small wedge's run at 1 thread), then the sums and the walls' loads.

#pragma once
#ifdef __AVX2__
#include <immintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstring>
#include <type_traits>

#include "simulate/engine/engine.hpp"
#include "simulate/engine/tuning.hpp"

namespace vc::sim::batch {

using namespace tuning;

#ifdef __AVX2__
// The 4 x 4 transpose of four 32-byte vectors: out[k] holds element k of a, b, c and d (the
// step between four records' blocks and four columns, both ways; pure data movement).
inline void transpose4(__m256d a, __m256d b, __m256d c, __m256d d, __m256d out[4]) {
  const __m256d t0 = _mm256_unpacklo_pd(a, b), t1 = _mm256_unpackhi_pd(a, b);
  const __m256d t2 = _mm256_unpacklo_pd(c, d), t3 = _mm256_unpackhi_pd(c, d);
  out[0] = _mm256_permute2f128_pd(t0, t2, 0x20);
  out[1] = _mm256_permute2f128_pd(t1, t3, 0x20);
  out[2] = _mm256_permute2f128_pd(t0, t2, 0x31);
  out[3] = _mm256_permute2f128_pd(t1, t3, 0x31);
}
#endif

struct ThreadAcc {
  double max_overlap = 0, max_approach = 0;
  long pair_contacts = 0, wall_contacts = 0, ghost_contacts = 0;
  ThreadRecords rec;
  std::vector<WallLoad> loads;
  char pad[64];
};

// Pass 0 (now and then): the contact candidates of rows [a, b) of list L, the entries whose
// gap r_ij - r_i - r_j is below s_in now, in list order, with the start of each tile of
// kTile rows. Between two builds no particle moves by s_in / 2 (Engine::forces checks it),
// so no other entry of the list can come into contact: with the large skins that make
// rebuilds of the list rare (0.5 d: ~8 entries per particle, ~3 touching), the pass that
// finds the touching pairs at every step reads ~4 candidates per particle instead. Positions
// and radii are read at pos + stride * row (+0, +1, +2: x, y, z; +3: r): the per-row records
// (kHot) in a force pass, the particle arrays (stride 1, one pointer each) at a rebuild.
// The history of C (the previous candidates of the same list) follows its entries: a
// touching one keeps its spring and rolling torque; a new candidate, and every one that was
// apart, starts from zero (the history is born at first contact). Which entries are
// candidates does not change any force, only which entries are read.
struct RowPos {
  const double *x, *y, *z, *r;
  size_t stride;
};

inline void build_candidates(const PairList& L, size_t a, size_t b, size_t lo_in, size_t jend,
                             size_t tile, RowPos q, double s_in, int H, Candidates& C) {
  Candidates N;
  const size_t guess = C.k.size() + C.k.size() / 8 + 64;
  N.i.reserve(guess);
  N.j.reserve(guess);
  N.k.reserve(guess);
  auto scan = [&](size_t i, size_t j0) {  // the candidates of row i with partners in [j0, jend)
    const size_t si = q.stride * i;
    for (uint32_t k = L.start[i]; k < L.start[i + 1]; ++k) {
      const uint32_t j = L.j[k];
      if (j < j0 || j >= jend) continue;
      const size_t sj = q.stride * j;
      const double dx = q.x[si] - q.x[sj], dy = q.y[si] - q.y[sj], dz = q.z[si] - q.z[sj],
                   rs = q.r[si] + q.r[sj] + s_in;
      if (dx * dx + dy * dy + dz * dz < rs * rs) {
        N.i.push_back(static_cast<uint32_t>(i));
        N.j.push_back(j);
        N.k.push_back(k);
      }
    }
  };
  for (size_t i = a; i < b; ++i) {
    if ((i - a) % tile == 0) N.tile.push_back(N.i.size());
    scan(i, 0);
  }
  N.tile.push_back(N.i.size());
  N.in0 = N.i.size();
  for (size_t i = lo_in; i < a; ++i) scan(i, a);
  N.reach.assign(N.tile.size() - 1, 0);
  for (size_t q = 0; q + 1 < N.tile.size(); ++q)
    for (size_t e = N.tile[q]; e < N.tile[q + 1]; ++e) N.reach[q] = std::max(N.reach[q], N.j[e]);
  for (size_t e = N.in0; e < N.j.size(); ++e) N.in_reach = std::max(N.in_reach, N.j[e]);
  // (first build of a list: the vectors grew by doubling, up to twice what they hold)
  if (N.i.capacity() > N.i.size() + N.i.size() / 4 + 64)
    for (auto* v : {&N.i, &N.j, &N.k}) v->shrink_to_fit();
  // the old rows are not needed to carry the history: freed before the new history is
  // allocated, so that a build holds ~1.8 sets of candidates at its peak, not 2
  std::vector<uint32_t>().swap(C.i);
  std::vector<uint32_t>().swap(C.j);
  const size_t m = N.k.size();
  N.h.assign(size_t(H) * m, 0.0);
  N.touch.assign(m, 0);
  // (each of the two parts in list order; the rows keep their threads between two builds
  // of the lists, so an entry stays in its part)
  auto carry = [&](size_t e0, size_t e1, size_t o0, size_t o1) {
    for (size_t e = e0, o = o0; e < e1; ++e) {
      while (o < o1 && C.k[o] < N.k[e]) ++o;
      if (o < o1 && C.k[o] == N.k[e] && C.touch[o]) {
        N.touch[e] = 1;
        for (int c = 0; c < H; ++c) N.h[size_t(H) * e + c] = C.h[size_t(H) * o + c];
      }
    }
  };
  const size_t cin0 = std::min(C.in0, C.k.size());
  carry(0, N.in0, 0, cin0);
  carry(N.in0, m, cin0, C.k.size());
  C = std::move(N);
}

#ifdef __AVX2__
// For each 4-bit mask, the byte shuffle that moves the 32-bit lanes set in it to the front
// (lanes beyond are don't-care: the compaction writes four entries and keeps popcount).
struct CompactTable {
  alignas(16) uint8_t s[16][16];
  constexpr CompactTable() : s() {
    for (int c = 0; c < 16; ++c) {
      int o = 0;
      for (int k = 0; k < 4; ++k)
        if (c & (1 << k)) {
          for (int b = 0; b < 4; ++b) s[c][4 * o + b] = uint8_t(4 * k + b);
          ++o;
        }
      for (; o < 4; ++o)
        for (int b = 0; b < 4; ++b) s[c][4 * o + b] = uint8_t(b);
    }
  }
};
constexpr CompactTable kCompactTable{};
constexpr const uint8_t (&kCompact)[16][16] = kCompactTable.s;
#endif

// Pass 1: the touching candidates [e0, e1) of C, compacted into B as (i, j, candidate);
// returns their number. Touching: the centres closer than r_i + r_j, plus the normal part's
// reach where it has one (Reaches). A candidate that was apart at the last evaluation starts
// with a zero history: its spring and rolling torque are born at first contact.
template <int H, bool Reaches = false>
size_t touching(Candidates& C, size_t e0, size_t e1, const double* __restrict hot, ContactBatch& B,
                double reach = 0) {
  const size_t cap = e1 - e0;
  if (B.i.size() < cap) B.reserve(cap + cap / 4 + 64);
  uint32_t* __restrict BI = B.i.data();
  uint32_t* __restrict BJ = B.j.data();
  uint32_t* __restrict BK = B.k.data();
  const uint32_t* __restrict CI = C.i.data();
  const uint32_t* __restrict CJ = C.j.data();
  uint8_t* __restrict touch = C.touch.data();
  double* __restrict hist = C.h.data();
  size_t m = 0;
  size_t e = e0;
#ifdef __AVX2__
  // Four candidates at a time: the x y z r blocks of the four i and four j, i - j and the
  // sum of the radii as 4 x 4 transposes, the test in one vector (the scalar loop's
  // operations, fused multiply-adds included: the same decision bit for bit), and the
  // touching ones compacted to the front of four lanes by one byte shuffle from a table.
  for (; e + 4 <= e1; e += 4) {
    for (size_t k = 0; k < 4; ++k)
      if (e + k + kAhead < e1) __builtin_prefetch(hot + kHot * size_t(CJ[e + k + kAhead]));
    if (H > 0 && e + kAheadH < e1) {
      __builtin_prefetch(hist + size_t(H) * (e + kAheadH), 1);
      __builtin_prefetch(hist + size_t(H) * (e + kAheadH) + 8, 1);
    }
    const __m128i ci = _mm_loadu_si128(reinterpret_cast<const __m128i*>(CI + e));
    const __m128i cj = _mm_loadu_si128(reinterpret_cast<const __m128i*>(CJ + e));
    __m256d d[4], s[4];
    for (int k = 0; k < 4; ++k) {
      const __m256d pi = _mm256_load_pd(hot + kHot * size_t(CI[e + k]));
      const __m256d pj = _mm256_load_pd(hot + kHot * size_t(CJ[e + k]));
      d[k] = _mm256_sub_pd(pi, pj);  // dx dy dz -
      s[k] = _mm256_add_pd(pi, pj);  // - - - r_i + r_j
    }
    __m256d D[4], S[4];  // (the unused lanes' shuffles are dead code)
    transpose4(d[0], d[1], d[2], d[3], D);
    transpose4(s[0], s[1], s[2], s[3], S);
    const __m256d dx = D[0], dy = D[1], dz = D[2];
    const __m256d rs = Reaches ? _mm256_add_pd(S[3], _mm256_set1_pd(reach)) : S[3];
    const __m256d d2 = _mm256_fmadd_pd(dz, dz, _mm256_fmadd_pd(dx, dx, _mm256_mul_pd(dy, dy)));
    const unsigned c =
        unsigned(_mm256_movemask_pd(_mm256_cmp_pd(d2, _mm256_mul_pd(rs, rs), _CMP_LT_OQ)));
    uint32_t was;  // the four touch flags (0 or 1 per byte)
    std::memcpy(&was, touch + e, 4);
    const unsigned old = (was & 1u) | (was >> 7 & 2u) | (was >> 14 & 4u) | (was >> 21 & 8u);
    if (H > 0 && (c & ~old))
      for (int k = 0; k < 4; ++k)
        if (c & ~old & (1u << k))
          for (int q = 0; q < H; ++q) hist[size_t(H) * (e + k) + q] = 0.0;
    const uint32_t now = (c & 1u) | (c & 2u) << 7 | (c & 4u) << 14 | (c & 8u) << 21;
    std::memcpy(touch + e, &now, 4);
    const __m128i sel = _mm_load_si128(reinterpret_cast<const __m128i*>(kCompact[c]));
    const __m128i ck = _mm_add_epi32(_mm_set1_epi32(int(e)), _mm_setr_epi32(0, 1, 2, 3));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(BI + m), _mm_shuffle_epi8(ci, sel));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(BJ + m), _mm_shuffle_epi8(cj, sel));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(BK + m), _mm_shuffle_epi8(ck, sel));
    m += size_t(__builtin_popcount(c));
  }
#endif
  for (; e < e1; ++e) {
    // the partner's record is the load that misses the cache in a large bed (partners lie
    // up to a plane of cells away in memory): ask for it kAhead candidates early (+11 to
    // +16 % on the 72,000-particle paper wedge, +4 to +9 % on the small beds: docs/DESIGN.md
    // §13 "Prefetch distances")
    if (e + kAhead < e1) __builtin_prefetch(hot + kHot * size_t(CJ[e + kAhead]));
    const uint32_t i = CI[e], j = CJ[e];
    const double* pi = hot + kHot * size_t(i);
    const double* pj = hot + kHot * size_t(j);  // one 32-byte block: x, y, z, r
    const double dx = pi[0] - pj[0], dy = pi[1] - pj[1], dz = pi[2] - pj[2];
    const double rs = Reaches ? pi[3] + pj[3] + reach : pi[3] + pj[3];
    const unsigned c = dx * dx + dy * dy + dz * dz < rs * rs;
    // (bitwise, not &&: whether a candidate touches is a coin toss for the branch
    // predictor; a fresh contact is rare)
    if (H > 0 && (c & ~unsigned(touch[e]) & 1u))
      for (int q = 0; q < H; ++q) hist[size_t(H) * e + q] = 0.0;
    touch[e] = static_cast<uint8_t>(c);
    // branch-free compaction: the entry is written always, kept only if touching
    BI[m] = i;
    BJ[m] = j;
    BK[m] = static_cast<uint32_t>(e);
    m += c;
  }
  return m;
}

// The per-row records (kHot) of rows [r0, r1) from the particle arrays: x y z r | vx vy vz m
// | wx wy wz 0. On AVX2 four rows at a time, each group of four columns transposed into the
// four rows' 32-byte blocks (12 vector loads and stores where there were 48 scalar stores).
inline void fill_records(const Particles& P, double* __restrict hot, size_t r0, size_t r1) {
  const double* const col[12] = {P.x.data(),  P.y.data(),  P.z.data(),  P.radius.data(),
                                 P.vx.data(), P.vy.data(), P.vz.data(), P.mass.data(),
                                 P.wx.data(), P.wy.data(), P.wz.data(), nullptr};
  size_t r = r0;
#ifdef __AVX2__
  for (; r + 4 <= r1; r += 4) {
    for (int g = 0; g < 3; ++g) {
      const __m256d a = _mm256_loadu_pd(col[4 * g] + r), b = _mm256_loadu_pd(col[4 * g + 1] + r);
      const __m256d c = _mm256_loadu_pd(col[4 * g + 2] + r);
      const __m256d d = g < 2 ? _mm256_loadu_pd(col[4 * g + 3] + r) : _mm256_setzero_pd();
      __m256d row[4];
      transpose4(a, b, c, d, row);
      for (int k = 0; k < 4; ++k) _mm256_store_pd(hot + kHot * (r + k) + 4 * g, row[k]);
    }
  }
#endif
  for (; r < r1; ++r) {
    double* h = hot + kHot * r;
    for (int c = 0; c < 11; ++c) h[c] = col[c][r];
    h[11] = 0.0;
  }
}

// The largest squared displacement of rows [r0, r1) since positions x1 y1 z1, from the rows'
// records (the seam images' positions, which the force pass writes there).
inline double record_displacement2(const double* __restrict hot, const double* __restrict x1,
                                   const double* __restrict y1, const double* __restrict z1,
                                   size_t r0, size_t r1) {
  double m2 = 0;
  for (size_t r = r0; r < r1; ++r) {
    const double* q = hot + kHot * r;
    const double dx = q[0] - x1[r], dy = q[1] - y1[r], dz = q[2] - z1[r];
    const double d2 = dx * dx + dy * dy + dz * dz;
    m2 = d2 > m2 ? d2 : m2;
  }
  return m2;
}

// Inputs of the law per touching pair, one contiguous array each (ContactBatch::in).
enum In { DX, DY, DZ, RI, RJ, MI, MJ, DVX, DVY, DVZ, WIX, WIY, WIZ, WJX, WJY, WJZ };
static_assert(WJZ + 1 == ContactBatch::kIn, "ContactBatch::kIn");
// Inputs and outputs of the law per touching wall contact (WallBatch::in, out): the normal
// (wall to particle), overlap, the particle's radius and mass, the relative velocity at the
// contact point, the particle's spin relative to the wall's, the wall's friction | force,
// its tangential part, rolling torque, normal velocity.
enum WIn { NX, NY, NZ, DELTA, RS, MS, VX, VY, VZ, WX, WY, WZ, MU };
enum WOut { FX, FY, FZ, FTX, FTY, FTZ, MX, MY, MZ, VN };
static_assert(MU + 1 == WallBatch::kIn && VN + 1 == WallBatch::kOut, "WallBatch::kIn, kOut");

// Contact m's history to and from its arrays by component (inlined into the batch loops,
// which keep one named pointer per array).
template <int H>
inline void hist_in(double* h, const double* h0, const double* h1, const double* h2,
                    const double* h3, const double* h4, const double* h5, size_t m) {
  static_assert(H <= 6, "kMaxHist");
  if (H > 0) h[0] = h0[m];
  if (H > 1) h[1] = h1[m];
  if (H > 2) h[2] = h2[m];
  if (H > 3) h[3] = h3[m];
  if (H > 4) h[4] = h4[m];
  if (H > 5) h[5] = h5[m];
}
template <int H>
inline void hist_out(const double* h, double* h0, double* h1, double* h2, double* h3, double* h4,
                     double* h5, size_t m) {
  if (H > 0) h0[m] = h[0];
  if (H > 1) h1[m] = h[1];
  if (H > 2) h2[m] = h[2];
  if (H > 3) h3[m] = h[3];
  if (H > 4) h4[m] = h[4];
  if (H > 5) h5[m] = h[5];
}

// Pass 1b: copy what the law reads of each touching pair (x_i - x_j, radii, masses,
// v_i - v_j, both spins, the history) from the per-row records into the batch. This copy is
// the only place that follows the row indices: the law itself then reads contiguous arrays
// and vectorises without gathers (GCC does not emit the 22 gathers per pair that evaluating
// the law straight from the rows would need, and they are slow on some CPUs). (Copying
// within pass 1, for every candidate, measured 5-10% slower: a third of the candidates do
// not touch.)
template <int H>
void pack(ContactBatch& B, size_t nb, const double* hist, const double* __restrict hot) {
  const uint32_t* __restrict BI = B.i.data();
  const uint32_t* __restrict BJ = B.j.data();
  const uint32_t* __restrict BK = B.k.data();
  double* __restrict pdx = B.in[DX].data();
  double* __restrict pdy = B.in[DY].data();
  double* __restrict pdz = B.in[DZ].data();
  double* __restrict pri = B.in[RI].data();
  double* __restrict prj = B.in[RJ].data();
  double* __restrict pmi = B.in[MI].data();
  double* __restrict pmj = B.in[MJ].data();
  double* __restrict pvx = B.in[DVX].data();
  double* __restrict pvy = B.in[DVY].data();
  double* __restrict pvz = B.in[DVZ].data();
  double* __restrict pwix = B.in[WIX].data();
  double* __restrict pwiy = B.in[WIY].data();
  double* __restrict pwiz = B.in[WIZ].data();
  double* __restrict pwjx = B.in[WJX].data();
  double* __restrict pwjy = B.in[WJY].data();
  double* __restrict pwjz = B.in[WJZ].data();
  double* __restrict h0 = B.h[0].data();
  double* __restrict h1 = B.h[1].data();
  double* __restrict h2 = B.h[2].data();
  double* __restrict h3 = B.h[3].data();
  double* __restrict h4 = B.h[4].data();
  double* __restrict h5 = B.h[5].data();
  auto copy_history = [&](size_t m) {
    hist_out<H>(hist + size_t(H) * BK[m], h0, h1, h2, h3, h4, h5, m);
  };
  size_t m0 = 0;
#ifdef __AVX2__
  // Four pairs at a time: each 32-byte block of their two records (x y z r | v m | w -) is
  // loaded whole and the 4 x 4 blocks transposed into the batch's arrays, 16 vector stores
  // instead of 64 scalar ones; the differences are the same subtractions, so the batch is
  // bit for bit the scalar loop's.
  // (columns: the 4 x 4 transpose of one 32-byte block, doubles off .. off + 3, of four
  // records)
  auto columns = [](const double* const r[4], int off, __m256d c[4]) {
    transpose4(_mm256_load_pd(r[0] + off), _mm256_load_pd(r[1] + off), _mm256_load_pd(r[2] + off),
               _mm256_load_pd(r[3] + off), c);
  };
  // a block whose first three columns enter as i - j (x y z, v) and whose fourth as it is,
  // for i and for j (r, m)
  auto differences = [&](const double* const a[4], const double* const b[4], int off, size_t m,
                         double* dx, double* dy, double* dz, double* ai, double* bj) {
    __m256d A[4], B[4];
    columns(a, off, A);
    columns(b, off, B);
    _mm256_storeu_pd(dx + m, _mm256_sub_pd(A[0], B[0]));
    _mm256_storeu_pd(dy + m, _mm256_sub_pd(A[1], B[1]));
    _mm256_storeu_pd(dz + m, _mm256_sub_pd(A[2], B[2]));
    _mm256_storeu_pd(ai + m, A[3]);
    _mm256_storeu_pd(bj + m, B[3]);
  };
  for (; m0 + 4 <= nb; m0 += 4) {
    const double* a[4] = {hot + kHot * size_t(BI[m0]), hot + kHot * size_t(BI[m0 + 1]),
                          hot + kHot * size_t(BI[m0 + 2]), hot + kHot * size_t(BI[m0 + 3])};
    const double* b[4] = {hot + kHot * size_t(BJ[m0]), hot + kHot * size_t(BJ[m0 + 1]),
                          hot + kHot * size_t(BJ[m0 + 2]), hot + kHot * size_t(BJ[m0 + 3])};
    differences(a, b, 0, m0, pdx, pdy, pdz, pri, prj);  // x y z r
    differences(a, b, 4, m0, pvx, pvy, pvz, pmi, pmj);  // vx vy vz m
    __m256d A[4], B[4];                                 // wx wy wz -
    columns(a, 8, A);
    columns(b, 8, B);
    _mm256_storeu_pd(pwix + m0, A[0]);
    _mm256_storeu_pd(pwiy + m0, A[1]);
    _mm256_storeu_pd(pwiz + m0, A[2]);
    _mm256_storeu_pd(pwjx + m0, B[0]);
    _mm256_storeu_pd(pwjy + m0, B[1]);
    _mm256_storeu_pd(pwjz + m0, B[2]);
    for (size_t m = m0; m < m0 + 4; ++m) copy_history(m);
  }
#endif
  for (size_t m = m0; m < nb; ++m) {
    const double* __restrict a = hot + kHot * size_t(BI[m]);
    const double* __restrict b = hot + kHot * size_t(BJ[m]);
    pdx[m] = a[0] - b[0];
    pdy[m] = a[1] - b[1];
    pdz[m] = a[2] - b[2];
    pri[m] = a[3];
    prj[m] = b[3];
    pvx[m] = a[4] - b[4];
    pvy[m] = a[5] - b[5];
    pvz[m] = a[6] - b[6];
    pmi[m] = a[7];
    pmj[m] = b[7];
    pwix[m] = a[8];
    pwiy[m] = a[9];
    pwiz[m] = a[10];
    pwjx[m] = b[8];
    pwjy[m] = b[9];
    pwjz[m] = b[10];
    copy_history(m);
  }
}

// Pass 3: the updated history back beside the candidates.
template <int H>
void unpack_history(const ContactBatch& B, size_t nb, double* hist) {
  const uint32_t* __restrict BK = B.k.data();
  const double* __restrict h0 = B.h[0].data();
  const double* __restrict h1 = B.h[1].data();
  const double* __restrict h2 = B.h[2].data();
  const double* __restrict h3 = B.h[3].data();
  const double* __restrict h4 = B.h[4].data();
  const double* __restrict h5 = B.h[5].data();
  for (size_t m = 0; m < nb; ++m) hist_in<H>(hist + size_t(H) * BK[m], h0, h1, h2, h3, h4, h5, m);
}

// Pass 4: Newton's third law into the per-row accumulators (Engine::Buffer; row i at slot
// i & mask of the thread's ring): 8 doubles per row,
// fx fy fz - | tx ty tz -, one cache line, so that a pair adds to its two rows in four
// 32-byte read-modify-writes instead of twelve scalar ones in six arrays (the partner's row
// is the random access of the pass: one line to fetch instead of six). i gets +F and its
// torque, j gets -F and its own torque (Pair = false: a seam ghost, whose real particle gets
// its share from its own image pair, so only i). With Back (inbound pairs: i in an earlier
// thread's rows) row i's share goes to the thread's buffer, `back` + kAcc * i (its base
// shifted). The pairs are added one after the other in batch order, each component the same
// additions as a scalar loop: the sums are bit for bit the same, whatever the vector width.
template <bool Torque, bool Pair, bool Back>
void accumulate(const ContactBatch& B, size_t nb, double* __restrict acc, size_t mask,
                double* back) {
  const uint32_t* __restrict BI = B.i.data();
  const uint32_t* __restrict BJ = B.j.data();
  const double *o0 = B.f[0].data(), *o1 = B.f[1].data(), *o2 = B.f[2].data();
  const double *o3 = B.f[3].data(), *o4 = B.f[4].data(), *o5 = B.f[5].data();
  const double *o6 = B.f[6].data(), *o7 = B.f[7].data(), *o8 = B.f[8].data();
  auto row_i = [&](uint32_t i) { return Back ? back + kAcc * i : acc + kAcc * (i & mask); };
  auto row_j = [&](uint32_t j) { return acc + kAcc * (j & mask); };
  size_t m0 = 0;
#ifdef __AVX2__
  // four pairs at a time: the batch's columns transposed into one (x, y, z, 0) vector per
  // pair (columns() of pack, the other way round)
  auto rows = [](const double* a, const double* b2, const double* c, size_t m, __m256d r[4]) {
    transpose4(_mm256_loadu_pd(a + m), _mm256_loadu_pd(b2 + m), _mm256_loadu_pd(c + m),
               _mm256_setzero_pd(), r);
  };
  for (; m0 + 4 <= nb; m0 += 4) {
    __m256d f[4], ti[4], tj[4];
    rows(o0, o1, o2, m0, f);
    if (Torque) rows(o3, o4, o5, m0, ti);
    if (Torque && Pair) rows(o6, o7, o8, m0, tj);
    for (int k = 0; k < 4; ++k) {
      double* pi = row_i(BI[m0 + k]);
      _mm256_store_pd(pi, _mm256_add_pd(_mm256_load_pd(pi), f[k]));
      if (Torque) _mm256_store_pd(pi + 4, _mm256_add_pd(_mm256_load_pd(pi + 4), ti[k]));
      if (Pair) {
        double* pj = row_j(BJ[m0 + k]);
        _mm256_store_pd(pj, _mm256_sub_pd(_mm256_load_pd(pj), f[k]));
        if (Torque) _mm256_store_pd(pj + 4, _mm256_add_pd(_mm256_load_pd(pj + 4), tj[k]));
      }
    }
  }
#endif
  for (size_t m = m0; m < nb; ++m) {
    double* pi = row_i(BI[m]);
    pi[0] += o0[m];
    pi[1] += o1[m];
    pi[2] += o2[m];
    if (Torque) {
      pi[4] += o3[m];
      pi[5] += o4[m];
      pi[6] += o5[m];
    }
    if (Pair) {
      double* pj = row_j(BJ[m]);
      pj[0] -= o0[m];
      pj[1] -= o1[m];
      pj[2] -= o2[m];
      if (Torque) {
        pj[4] += o6[m];
        pj[5] += o7[m];
        pj[6] += o8[m];
      }
    }
  }
}

// The same sums straight into the particles' six arrays F (fx fy fz tx ty tz), for an
// evaluation that records its contacts (Engine::forces); the inbound pairs' share of
// earlier threads' rows into the buffer as above. Each component gets the same additions in
// the same order as accumulate().
template <bool Torque, bool Pair, bool Back>
void accumulate_direct(const ContactBatch& B, size_t nb, double* const F[6], double* back) {
  const uint32_t* __restrict BI = B.i.data();
  const uint32_t* __restrict BJ = B.j.data();
  const double* const o[9] = {B.f[0].data(), B.f[1].data(), B.f[2].data(),
                              B.f[3].data(), B.f[4].data(), B.f[5].data(),
                              B.f[6].data(), B.f[7].data(), B.f[8].data()};
  for (size_t m = 0; m < nb; ++m) {
    const uint32_t i = BI[m];
    if (Back) {
      double* pi = back + kAcc * i;
      for (int c = 0; c < 3; ++c) pi[c] += o[c][m];
      if (Torque)
        for (int c = 0; c < 3; ++c) pi[4 + c] += o[3 + c][m];
    } else {
      for (int c = 0; c < 3; ++c) F[c][i] += o[c][m];
      if (Torque)
        for (int c = 0; c < 3; ++c) F[3 + c][i] += o[3 + c][m];
    }
    if (Pair) {
      const uint32_t j = BJ[m];
      for (int c = 0; c < 3; ++c) F[c][j] -= o[c][m];
      if (Torque)
        for (int c = 0; c < 3; ++c) F[3 + c][j] += o[6 + c][m];
    }
  }
}

// Pass 2: sphere-sphere geometry and the law over the batch, contiguous (vectorised).
// Geometry: n from j to i, overlap delta = r_i + r_j - |x_i - x_j|, R* and m*, the arms
// a = R - delta/2 from each centre to the contact point, and the relative surface velocity
// v_i - v_j - (a_i w_i + a_j w_j) x n there. Torques: the tangential force acts at the
// contact point, -a_i n from i's centre and +a_j n from j's, where j feels -Ft: both
// (-a n) x Ft; the rolling torque M acts on i and -M on j.
template <class Model>
void eval_pairs(const Model& M, ContactBatch& B, size_t nb, double mu, double dt, double& max_ov,
                double& max_app) {
  constexpr int H = Model::kHist;
  static_assert(H <= kMaxHist, "kMaxHist: the largest history of any law");
  // one named pointer per array (an array of pointers would be reloaded every iteration
  // once the loop stores to the history, and the loop would not vectorise)
  const double* __restrict pdx = B.in[DX].data();
  const double* __restrict pdy = B.in[DY].data();
  const double* __restrict pdz = B.in[DZ].data();
  const double* __restrict pri = B.in[RI].data();
  const double* __restrict prj = B.in[RJ].data();
  const double* __restrict pmi = B.in[MI].data();
  const double* __restrict pmj = B.in[MJ].data();
  const double* __restrict pvx = B.in[DVX].data();
  const double* __restrict pvy = B.in[DVY].data();
  const double* __restrict pvz = B.in[DVZ].data();
  const double* __restrict pwix = B.in[WIX].data();
  const double* __restrict pwiy = B.in[WIY].data();
  const double* __restrict pwiz = B.in[WIZ].data();
  const double* __restrict pwjx = B.in[WJX].data();
  const double* __restrict pwjy = B.in[WJY].data();
  const double* __restrict pwjz = B.in[WJZ].data();
  double* __restrict h0 = B.h[0].data();
  double* __restrict h1 = B.h[1].data();
  double* __restrict h2 = B.h[2].data();
  double* __restrict h3 = B.h[3].data();
  double* __restrict h4 = B.h[4].data();
  double* __restrict h5 = B.h[5].data();
  double* __restrict o0 = B.f[0].data();
  double* __restrict o1 = B.f[1].data();
  double* __restrict o2 = B.f[2].data();
  double* __restrict o3 = B.f[3].data();
  double* __restrict o4 = B.f[4].data();
  double* __restrict o5 = B.f[5].data();
  double* __restrict o6 = B.f[6].data();
  double* __restrict o7 = B.f[7].data();
  double* __restrict o8 = B.f[8].data();
  double* __restrict pov = B.overlap.data();
  double* __restrict pap = B.approach.data();
  // (`GCC ivdep`, not `omp simd`: GCC 12 does not vectorise an `omp simd` loop whose body
  // keeps a local history array, and the max reductions are a loop of their own below,
  // since a max reduction inside this loop keeps it scalar without -ffast-math)
#pragma GCC ivdep
  for (size_t m = 0; m < nb; ++m) {
    ContactIn c;
    const double dx = pdx[m], dy = pdy[m], dz = pdz[m];
    const double r = std::sqrt(dx * dx + dy * dy + dz * dz), ir = 1.0 / r;
    c.nx = dx * ir;
    c.ny = dy * ir;
    c.nz = dz * ir;
    const double ri = pri[m], rj = prj[m], rs = ri + rj;
    c.delta = rs - r;
    // R* = ri rj / (ri + rj) and m* = mi mj / (mi + mj) with one division
    const double mi = pmi[m], mj = pmj[m], msum = mi + mj, inv = 1.0 / (rs * msum);
    c.Rs = ri * rj * msum * inv;
    c.ms = mi * mj * rs * inv;
    Model::geometry(c);
    // the circle where the undeformed spheres intersect: a^2 = delta (2(ri+rj) - delta)
    // (2ri - delta)(2rj - delta) / (4 r^2)
    if constexpr (Model::kLens)
      c.lens2 =
          c.delta * (2 * rs - c.delta) * (2 * ri - c.delta) * (2 * rj - c.delta) * (0.25 * ir * ir);
    const double ai = ri - 0.5 * c.delta, aj = rj - 0.5 * c.delta;
    const double wix = pwix[m], wiy = pwiy[m], wiz = pwiz[m];
    const double wjx = pwjx[m], wjy = pwjy[m], wjz = pwjz[m];
    const double sx = ai * wix + aj * wjx, sy = ai * wiy + aj * wjy, sz = ai * wiz + aj * wjz;
    c.vx = pvx[m] - (sy * c.nz - sz * c.ny);
    c.vy = pvy[m] - (sz * c.nx - sx * c.nz);
    c.vz = pvz[m] - (sx * c.ny - sy * c.nx);
    if (Model::kRolling) {
      c.wx = wix - wjx;
      c.wy = wiy - wjy;
      c.wz = wiz - wjz;
    } else
      c.wx = c.wy = c.wz = 0;
    double h[kMaxHist];
    hist_in<H>(h, h0, h1, h2, h3, h4, h5, m);
    const ContactOut o = M.eval(c, mu, h, dt);
    hist_out<H>(h, h0, h1, h2, h3, h4, h5, m);
    o0[m] = o.fx;
    o1[m] = o.fy;
    o2[m] = o.fz;
    const double cx = c.ny * o.ftz - c.nz * o.fty, cy = c.nz * o.ftx - c.nx * o.ftz,
                 cz = c.nx * o.fty - c.ny * o.ftx;
    o3[m] = o.mx - ai * cx;
    o4[m] = o.my - ai * cy;
    o5[m] = o.mz - ai * cz;
    o6[m] = -o.mx - aj * cx;
    o7[m] = -o.my - aj * cy;
    o8[m] = -o.mz - aj * cz;
    pov[m] = c.delta / (ri < rj ? ri : rj);
    pap[m] = -o.vn;
  }
  double mo = max_ov, ma = max_app;
#pragma omp simd reduction(max : mo, ma)
  for (size_t m = 0; m < nb; ++m) {
    mo = pov[m] > mo ? pov[m] : mo;
    ma = pap[m] > ma ? pap[m] : ma;
  }
  max_ov = mo;
  max_app = ma;
}

// The law over a batch of touching wall contacts (the wall: infinite radius and mass, so
// R* = R_i and m* = m_i), vectorised like eval_pairs.
template <class Model>
void eval_walls(const Model& M, WallBatch& B, size_t nb, double dt) {
  constexpr int H = Model::kHist;
  const double* __restrict pnx = B.in[NX].data();
  const double* __restrict pny = B.in[NY].data();
  const double* __restrict pnz = B.in[NZ].data();
  const double* __restrict pde = B.in[DELTA].data();
  const double* __restrict prs = B.in[RS].data();
  const double* __restrict pms = B.in[MS].data();
  const double* __restrict pvx = B.in[VX].data();
  const double* __restrict pvy = B.in[VY].data();
  const double* __restrict pvz = B.in[VZ].data();
  const double* __restrict pwx = B.in[WX].data();
  const double* __restrict pwy = B.in[WY].data();
  const double* __restrict pwz = B.in[WZ].data();
  const double* __restrict pmu = B.in[MU].data();
  double* __restrict h0 = B.h[0].data();
  double* __restrict h1 = B.h[1].data();
  double* __restrict h2 = B.h[2].data();
  double* __restrict h3 = B.h[3].data();
  double* __restrict h4 = B.h[4].data();
  double* __restrict h5 = B.h[5].data();
  double* __restrict o0 = B.out[FX].data();
  double* __restrict o1 = B.out[FY].data();
  double* __restrict o2 = B.out[FZ].data();
  double* __restrict o3 = B.out[FTX].data();
  double* __restrict o4 = B.out[FTY].data();
  double* __restrict o5 = B.out[FTZ].data();
  double* __restrict o6 = B.out[MX].data();
  double* __restrict o7 = B.out[MY].data();
  double* __restrict o8 = B.out[MZ].data();
  double* __restrict o9 = B.out[VN].data();
#pragma GCC ivdep
  for (size_t m = 0; m < nb; ++m) {
    ContactIn c;
    c.nx = pnx[m];
    c.ny = pny[m];
    c.nz = pnz[m];
    c.delta = pde[m];
    c.Rs = prs[m];
    c.ms = pms[m];
    Model::geometry(c);
    // the circle where the undeformed sphere meets the wall's surface: delta (2 R_i - delta)
    if constexpr (Model::kLens) c.lens2 = c.delta * (2 * c.Rs - c.delta);
    c.vx = pvx[m];
    c.vy = pvy[m];
    c.vz = pvz[m];
    c.wx = pwx[m];
    c.wy = pwy[m];
    c.wz = pwz[m];
    double h[kMaxHist];
    hist_in<H>(h, h0, h1, h2, h3, h4, h5, m);
    const ContactOut o = M.eval(c, pmu[m], h, dt);
    hist_out<H>(h, h0, h1, h2, h3, h4, h5, m);
    o0[m] = o.fx;
    o1[m] = o.fy;
    o2[m] = o.fz;
    o3[m] = o.ftx;
    o4[m] = o.fty;
    o5[m] = o.ftz;
    o6[m] = o.mx;
    o7[m] = o.my;
    o8[m] = o.mz;
    o9[m] = o.vn;
  }
}

inline ContactRecord pair_record(const Particles& P, uint32_t i, uint32_t j, double fx, double fy,
                                 double fz) {
  const double dx = P.x[i] - P.x[j], dy = P.y[i] - P.y[j], dz = P.z[i] - P.z[j];
  const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
  const double ai = P.radius[i] - 0.5 * (P.radius[i] + P.radius[j] - r);
  ContactRecord c;
  c.i = static_cast<int32_t>(P.id[i]);
  c.j = static_cast<int32_t>(P.id[j]);
  c.f[0] = fx;
  c.f[1] = fy;
  c.f[2] = fz;
  c.branch[0] = -dx;
  c.branch[1] = -dy;
  c.branch[2] = -dz;
  c.point[0] = P.x[i] - ai * dx / r;
  c.point[1] = P.y[i] - ai * dy / r;
  c.point[2] = P.z[i] - ai * dz / r;
  return c;
}

}  // namespace vc::sim::batch
