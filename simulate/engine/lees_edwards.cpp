#include "simulate/engine/lees_edwards.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>

#include "error.hpp"

namespace vc::sim {

namespace {
constexpr int kMaxKx = 16383;  // the 15 bits of kx in a shift code

// The x offset of image (kx, ky) at offset D: the one expression of every path that moves
// images (the arrays, update_ghosts, and the engine's records, update_ghost_records), so
// that they agree bit for bit.
inline double image_x(int kx, int ky, double Lx, double D) { return kx * Lx + ky * D; }
}  // namespace

int LeesEdwardsGhosts::code(int kx, int ky, int kz) {
  return ((kx & 0x7fff) << 8) | ((ky & 0xf) << 4) | (kz & 0xf);
}

void LeesEdwardsGhosts::components(int c, int& kx, int& ky, int& kz) {
  kx = (c >> 8) & 0x7fff;
  if (kx > kMaxKx) kx -= 0x8000;
  ky = (c >> 4) & 0xf;
  if (ky >= 8) ky -= 16;
  kz = c & 0xf;
  if (kz >= 8) kz -= 16;
}

LeesEdwardsGhosts::LeesEdwardsGhosts(const double L[3], double gamma_dot, double cutoff,
                                     bool periodic_z)
    : L_{L[0], L[1], L[2]}, gamma_dot_(gamma_dot), cutoff_(cutoff), periodic_z_(periodic_z) {
  if (!(cutoff > 0)) throw Error("shear: ghost cutoff must be > 0");
  const char* axis[3] = {"x", "y", "z"};
  for (int a = 0; a < (periodic_z ? 3 : 2); ++a)
    if (!(L[a] >= 2 * cutoff))
      throw Error(std::string("shear: the box is ") + std::to_string(L[a]) + " m along " + axis[a] +
                  ", less than two ghost cutoffs (" + std::to_string(2 * cutoff) +
                  " m; a cutoff is the largest diameter plus the skin); make it wider");
  if (!std::isfinite(gamma_dot)) throw Error("shear: the shear rate must be finite");
}

int LeesEdwardsGhosts::compose(int s, int wa, int wb) const {
  int k[3][3];
  components(s, k[0][0], k[0][1], k[0][2]);
  components(wa, k[1][0], k[1][1], k[1][2]);
  components(wb, k[2][0], k[2][1], k[2][2]);
  return code(k[0][0] + k[1][0] - k[2][0], k[0][1] + k[1][1] - k[2][1],
              k[0][2] + k[1][2] - k[2][2]);
}

// The neighbours of the box: one step in y and z; in x one step beside it, any number above
// and below it (they slide with D).
bool LeesEdwardsGhosts::adjacent(int s) const {
  int kx, ky, kz;
  components(s, kx, ky, kz);
  return s != 0 && std::abs(ky) <= 1 && std::abs(kz) <= 1 && (ky != 0 || std::abs(kx) <= 1);
}

// An image of the box above slides past its owner at gamma_dot Ly.
double LeesEdwardsGhosts::image_drift(double elapsed, double) const {
  return std::fabs(gamma_dot_) * L_[1] * elapsed;
}

void LeesEdwardsGhosts::wrap(Particles& p, double time, std::vector<int>& shift) {
  const size_t n = p.n_real;
  shift.assign(n, 0);
  const double D = offset(time), dv = gamma_dot_ * L_[1];
  for (size_t i = 0; i < n; ++i) {
    // across the sheared boundary first: it moves x (and remaps vx)
    int ky = -static_cast<int>(std::floor(p.y[i] / L_[1]));
    double y = p.y[i] + ky * L_[1];
    if (y >= L_[1]) {  // (y just below 0, rounded up to Ly)
      y -= L_[1];
      --ky;
    }
    const double xo = p.x[i] + ky * D;
    const double fx = std::floor(xo / L_[0]);
    if (!(std::fabs(fx) <= kMaxKx))
      throw Error("shear: the box has slid by more than 16,000 of its lengths (strain " +
                  std::to_string(D / L_[1]) + "): a run this long is not supported");
    int kx = -static_cast<int>(fx);
    double x = p.x[i] + image_x(kx, ky, L_[0], D);
    if (x >= L_[0]) {
      x -= L_[0];
      --kx;
    } else if (x < 0) {
      x += L_[0];
      ++kx;
    }
    int kz = periodic_z_ ? -static_cast<int>(std::floor(p.z[i] / L_[2])) : 0;
    double z = p.z[i] + kz * L_[2];
    if (periodic_z_ && z >= L_[2]) {
      z -= L_[2];
      --kz;
    }
    if (kx == 0 && ky == 0 && kz == 0) continue;
    p.x[i] = x;
    p.y[i] = y;
    p.z[i] = z;
    p.vx[i] += ky * dv;
    shift[i] = code(kx, ky, kz);
  }
}

void LeesEdwardsGhosts::build(Particles& p, std::vector<uint64_t>& keys, double time) {
  const size_t n = p.n_real;
  owner_.clear();
  kx_.clear();
  ky_.clear();
  kz_.clear();
  keys.clear();
  const double D = offset(time), c = cutoff_;
  for (size_t i = 0; i < n; ++i) {
    // the images within the ghost band around the box: one step in y and z where the row is
    // within the cutoff of a face, and in x those of the (slid) copy that fall in the band
    int ys[3] = {0}, zs[3] = {0}, ny = 1, nz = 1;
    if (p.y[i] < c) ys[ny++] = 1;
    if (p.y[i] >= L_[1] - c) ys[ny++] = -1;
    if (periodic_z_ && p.z[i] < c) zs[nz++] = 1;
    if (periodic_z_ && p.z[i] >= L_[2] - c) zs[nz++] = -1;
    for (int a = 0; a < ny; ++a) {
      const int ky = ys[a];
      const int kx0 = -static_cast<int>(std::floor((p.x[i] + ky * D) / L_[0]));
      for (int kx = kx0 - 1; kx <= kx0 + 1; ++kx) {
        const double xi = p.x[i] + image_x(kx, ky, L_[0], D);
        if (xi < -c || xi >= L_[0] + c) continue;
        for (int b = 0; b < nz; ++b) {
          const int kz = zs[b];
          if (kx == 0 && ky == 0 && kz == 0) continue;
          owner_.push_back(static_cast<uint32_t>(i));
          kx_.push_back(kx);
          ky_.push_back(ky);
          kz_.push_back(kz);
          keys.push_back((uint64_t(code(kx, ky, kz)) << 32) | p.id[i]);
        }
      }
    }
  }
  const size_t ng = owner_.size();
  p.resize(n + ng);
  for (size_t g = 0; g < ng; ++g) p.copy_sphere(owner_[g], n + g);
  update(p, time);
}

void LeesEdwardsGhosts::update(Particles& p, double time) {
  update_ghosts(p, 0, owner_.size(), time);
}

// (build() appends the ghosts in the order of their owners)
size_t LeesEdwardsGhosts::ghosts_below(size_t row) const {
  return static_cast<size_t>(std::lower_bound(owner_.begin(), owner_.end(), row) - owner_.begin());
}

void LeesEdwardsGhosts::update_ghosts(Particles& p, size_t g0, size_t g1, double time) {
  const size_t n = p.n_real;
  const double D = offset(time), dv = gamma_dot_ * L_[1];
  for (size_t g = g0; g < g1; ++g) {
    const size_t o = owner_[g], r = n + g;
    p.x[r] = p.x[o] + image_x(kx_[g], ky_[g], L_[0], D);
    p.y[r] = p.y[o] + ky_[g] * L_[1];
    p.z[r] = p.z[o] + kz_[g] * L_[2];
    p.vx[r] = p.vx[o] + ky_[g] * dv;
    for (auto* v : {&p.vy, &p.vz, &p.wx, &p.wy, &p.wz}) (*v)[r] = (*v)[o];
  }
}

// (update_ghosts on the records: x y z r | vx vy vz m | wx wy wz 0, row r at rec + stride r)
bool LeesEdwardsGhosts::update_ghost_records(double* rec, size_t stride, size_t n, size_t g0,
                                             size_t g1, double time) const {
  const double D = offset(time), dv = gamma_dot_ * L_[1];
  for (size_t g = g0; g < g1; ++g) {
    const double* q = rec + stride * owner_[g];
    double* d = rec + stride * (n + g);
    std::copy(q, q + 12, d);
    d[0] = q[0] + image_x(kx_[g], ky_[g], L_[0], D);
    d[1] = q[1] + ky_[g] * L_[1];
    d[2] = q[2] + kz_[g] * L_[2];
    d[4] = q[4] + ky_[g] * dv;
  }
  return true;
}

}  // namespace vc::sim
