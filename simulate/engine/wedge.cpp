#include "simulate/engine/wedge.hpp"

#include <algorithm>
#include <cmath>

#include "error.hpp"

namespace vc::sim {

namespace {
constexpr double kTwoPi = 6.28318530717958647692;
// The image of the horizontal part (x, y) of a position or vector, turned by the angle of
// cosine c and sine s: the one expression both ways of moving the images use (the arrays,
// update_ghosts, and the engine's records, update_ghost_records), so that they agree bit for
// bit.
inline void turn(double c, double s, double x, double y, double& ox, double& oy) {
  ox = c * x - s * y;
  oy = s * x + c * y;
}
}  // namespace

WedgeGhosts::WedgeGhosts(int period, double omega, double beta0, double cutoff)
    : period_(period), alpha_(kTwoPi / period), omega_(omega), beta0_(beta0), cutoff_(cutoff) {
  if (period < 2) throw Error("wedge: a periodic wedge needs at least 2 periods in the full cell");
  if (!(cutoff > 0)) throw Error("wedge: ghost cutoff must be > 0");
  c_[0] = std::cos(alpha_);
  s_[0] = std::sin(alpha_);
  c_[1] = c_[0];
  s_[1] = -s_[0];
}

void WedgeGhosts::transform_vector(int s, double* v) const {
  const double a = s * alpha_, c = std::cos(a), sn = std::sin(a);
  const double x = c * v[0] - sn * v[1], y = sn * v[0] + c * v[1];
  v[0] = x;
  v[1] = y;
}

void WedgeGhosts::wrap(Particles& p, double time, std::vector<int>& shift) {
  const size_t n = p.n_real;
  shift.assign(n, 0);
  const double beta = seam_angle(time);
  for (size_t i = 0; i < n; ++i) {
    // angle relative to the seam, reduced to [0, 2 pi)
    double phi = std::atan2(p.y[i], p.x[i]) - beta;
    phi -= kTwoPi * std::floor(phi / kTwoPi);
    const long k =
        static_cast<long>(std::floor(phi / alpha_));  // 0 .. period-1 (k = period on rounding)
    if (k == 0) continue;
    // rotate by -k alpha: image shift -k (mod period)
    int s = static_cast<int>(((-k) % period_ + period_) % period_);
    if (s == 0) continue;  // phi rounded to 2 pi: already the seam at beta
    const double a = s * alpha_, c = std::cos(a), sn = std::sin(a);
    auto rot = [&](double& x, double& y) {
      const double xx = c * x - sn * y, yy = sn * x + c * y;
      x = xx;
      y = yy;
    };
    rot(p.x[i], p.y[i]);
    rot(p.vx[i], p.vy[i]);
    rot(p.wx[i], p.wy[i]);
    shift[i] = s;
  }
}

void WedgeGhosts::build(Particles& p, std::vector<uint64_t>& keys, double time) {
  const size_t n = p.n_real;
  owner_.clear();
  which_.clear();
  keys.clear();
  const double beta = seam_angle(time);
  const double ray[2][2] = {{std::cos(beta), std::sin(beta)},
                            {std::cos(beta + alpha_), std::sin(beta + alpha_)}};
  for (size_t i = 0; i < n; ++i) {
    bool near[2];
    for (int q = 0; q < 2; ++q) {
      // distance to the seam half-plane {along >= 0}: |perpendicular| beside it, else the
      // distance to the axis
      const double along = p.x[i] * ray[q][0] + p.y[i] * ray[q][1];
      const double perp = -p.x[i] * ray[q][1] + p.y[i] * ray[q][0];
      const double dist = along >= 0 ? std::fabs(perp) : std::hypot(p.x[i], p.y[i]);
      near[q] = dist < cutoff_;
    }
    // near the seam at beta: image +alpha; near the seam at beta + alpha: image -alpha
    if (near[0]) {
      owner_.push_back(static_cast<uint32_t>(i));
      which_.push_back(0);
    }
    if (near[1] && !(period_ == 2 && near[0])) {  // P = 2: +alpha and -alpha coincide
      owner_.push_back(static_cast<uint32_t>(i));
      which_.push_back(period_ == 2 ? 0 : 1);
    }
  }
  const size_t ng = owner_.size();
  p.resize(n + ng);
  for (size_t g = 0; g < ng; ++g) {
    const size_t o = owner_[g], r = n + g;
    p.copy_sphere(o, r);
    p.z[r] = p.z[o];
    p.vz[r] = p.vz[o];
    p.wz[r] = p.wz[o];
    const uint64_t s = which_[g] == 0 ? 1 : static_cast<uint64_t>(period_ - 1);
    keys.push_back((s << 32) | p.id[o]);
  }
  update(p, time);
}

void WedgeGhosts::update(Particles& p, double time) { update_ghosts(p, 0, owner_.size(), time); }

// (build() appends the ghosts in the order of their owners)
size_t WedgeGhosts::ghosts_below(size_t row) const {
  return static_cast<size_t>(std::lower_bound(owner_.begin(), owner_.end(), row) - owner_.begin());
}

void WedgeGhosts::update_ghosts(Particles& p, size_t g0, size_t g1, double) {
  const size_t n = p.n_real;
  for (size_t g = g0; g < g1; ++g) {
    const size_t o = owner_[g], r = n + g;
    const double c = c_[which_[g]], s = s_[which_[g]];
    turn(c, s, p.x[o], p.y[o], p.x[r], p.y[r]);
    p.z[r] = p.z[o];
    turn(c, s, p.vx[o], p.vy[o], p.vx[r], p.vy[r]);
    p.vz[r] = p.vz[o];
    turn(c, s, p.wx[o], p.wy[o], p.wx[r], p.wy[r]);
    p.wz[r] = p.wz[o];
  }
}

// (update_ghosts on the records: x y z r | vx vy vz m | wx wy wz 0, row r at rec + stride r)
bool WedgeGhosts::update_ghost_records(double* rec, size_t stride, size_t n, size_t g0, size_t g1,
                                       double) const {
  for (size_t g = g0; g < g1; ++g) {
    const double* q = rec + stride * owner_[g];
    double* d = rec + stride * (n + g);
    const double c = c_[which_[g]], s = s_[which_[g]];
    for (int b = 0; b < 12; b += 4) {  // (each 32-byte block: x, y turned, the other two kept)
      turn(c, s, q[b], q[b + 1], d[b], d[b + 1]);
      d[b + 2] = q[b + 2];
      d[b + 3] = q[b + 3];
    }
  }
  return true;
}

}  // namespace vc::sim
