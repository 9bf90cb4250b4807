// The bins of an average and what one snapshot hands to them: the axisymmetric (r, z) grid of
// the vane cell and the planar layers of the shear box (planar.cpp), the coarse-graining
// context, the particle and contact inputs.
#pragma once
#include <algorithm>
#include <cstdint>
#include <vector>

#include "average.hpp"
#include "field_sets.hpp"

namespace vc::average {

// Running sums of one bin (one block of snapshots): those of every field set.
using Std = sets::Standard;
using Acc = Std::Sums;

// Axisymmetric: r bins (edges re) by z bins (ze) of a wedge of angle alpha. Planar (the shear
// box, the chute): the field's r is the gradient direction (y in the shear box, z, the
// height, in the chute), theta the flow direction x, z the vorticity direction (z, y); layers
// across the gradient (re), each the whole box along x (alpha = Lx) and the vorticity
// direction (one z bin).
struct Grid {
  std::vector<double> re, ze;  // edges
  size_t nr = 0, nz = 0;
  double alpha = 0, delta = 0;
  bool planar = false;
  size_t nbins() const { return nr * nz; }
  // Bin index of a coordinate, -1 outside.
  int rbin(double r) const {
    if (!(r >= re.front()) || r > re.back()) return -1;
    auto it = std::upper_bound(re.begin(), re.end(), r);
    return std::min<int>(static_cast<int>(it - re.begin()) - 1, static_cast<int>(nr) - 1);
  }
  int zbin(double z) const {
    if (!(z >= ze.front()) || z > ze.back()) return -1;
    int k = static_cast<int>(z / delta);
    return std::min(k, static_cast<int>(nz) - 1);
  }
  double rc(size_t i) const { return 0.5 * (re[i] + re[i + 1]); }
  double zc(size_t i) const { return 0.5 * (ze[i] + ze[i + 1]); }
  double volume(size_t ir, size_t iz) const {
    if (planar) return alpha * (re[ir + 1] - re[ir]) * (ze[iz + 1] - ze[iz]);
    return alpha * 0.5 * (re[ir + 1] * re[ir + 1] - re[ir] * re[ir]) * (ze[iz + 1] - ze[iz]);
  }
};

// Fraction of a sphere's volume below the plane at offset s from its centre (cap volume).
inline double cap_fraction(double s, double R) {
  if (s <= -R) return 0.0;
  if (s >= R) return 1.0;
  const double a = R + s;
  return a * a * (2.0 * R - s) / (4.0 * R * R * R);
}

struct Weight {
  int bin;
  double w;
};

struct Ctx {
  Grid g;
  Kernel kernel = Kernel::box;
  double sigma_k = 0;  // Gaussian standard deviation (m)
  double d = 0;        // d_mean
  // planar: the box's lengths (m) and the speed of its copy above, gamma_dot Ly (m/s); the
  // gradient axis (1: y, the shear box's; 2: z, the chute's depth), periodic or not (the
  // chute's base below and free surface above); the vorticity axis is the third
  double L[3] = {0, 0, 0};
  double shear_velocity = 0;
  int grad = 1;
  bool periodic_grad = true;
};

struct Particle {
  double r, th, z, vr, vt, vz, R;
  int bin;  // bin of the centre (box), -1 outside
};

// One snapshot into `acc` (already sized). Threads accumulate privately, then add.
struct SnapshotInput {
  const std::vector<double>* pos;
  const std::vector<double>* vel;
  const std::vector<int64_t>* ci;
  const std::vector<int64_t>* cj;
  const std::vector<double>* force;
  const std::vector<double>* branch;
  double time = 0;  // s (planar: the images' offset D = shear_velocity time)
};

/// One snapshot of the shear box or the chute into `acc` (planar grid; planar.cpp).
void accumulate_planar(const Ctx& cx, const std::vector<double>& radius, const SnapshotInput& in,
                       std::vector<std::vector<Acc>>& tacc, std::vector<Acc>& acc, long& outside);

}  // namespace vc::average
