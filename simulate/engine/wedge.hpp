// Rotational-periodic wedge (docs/DESIGN.md §5, scene key geometry.wedge_blades §3): the
// axisymmetric vane cell simulated as a wedge of angle alpha = 2 pi m / B holding m of the B
// blades, with periodic seams.
//
// Design:
// - The primary cell is the wedge phi in [beta(t), beta(t) + alpha), beta(t) = beta0 + Omega t:
//   the seams turn with the vane, so the blades (centred at beta + alpha (k + 1/2)/m) always
//   lie midway between the seams and never cross one. The outer cylinder and the bottom are
//   axisymmetric, so where the seams lie is a free choice: any half-plane pair alpha apart
//   bounds one period of the same periodic system.
// - Images: shift s (mod P = B/m) is the rotation by s alpha about z. At a rebuild every real
//   particle within the cutoff 2 r_max + skin of the seam at beta gets the image s = +1 (just
//   beyond the seam at beta + alpha), every one within the cutoff of the seam at beta + alpha
//   the image s = -1 (P = 2: both are the same rotation, one image). A real particle i and an
//   image of j within contact range are joined by a segment that crosses a seam, so j is
//   within the cutoff of it: the image set is complete (particles keep off the axis: the
//   shaft radius check of the vane scene). Ghost positions, velocities and angular velocities
//   are the owners' rotated by s alpha, refreshed every step; forces act on real particles
//   only (the engine's full-style ghost list).
// - Wrapping: at every rebuild a particle whose phi left [beta, beta + alpha) is rotated by
//   the multiple of alpha that brings it back (position, velocity, angular velocity); the
//   engine re-keys and rotates the springs of its contacts (Engine::rebuild). Between
//   rebuilds a particle may lie slightly outside the wedge; the lists stay exact.
// - Conserved: z-angular momentum (orbital + spin) is invariant under the rotations, linear
//   momentum is not.
#pragma once
#include <cstdint>
#include <vector>

#include "simulate/engine/engine.hpp"

namespace vc::sim {

class WedgeGhosts : public GhostLayer {
 public:
  /// alpha: wedge angle (rad) = 2 pi / period; omega: seam rotation rate (the vane's, rad/s);
  /// beta0: seam angle at t = 0; cutoff: ghost band width (2 r_max + skin, m).
  WedgeGhosts(int period, double omega, double beta0, double cutoff);
  void wrap(Particles& p, double time, std::vector<int>& shift) override;
  void build(Particles& p, std::vector<uint64_t>& keys, double time) override;
  void update(Particles& p, double time) override;
  bool splits() const override { return true; }
  size_t ghosts_below(size_t row) const override;
  void update_ghosts(Particles& p, size_t g0, size_t g1, double time) override;
  bool update_ghost_records(double* rec, size_t stride, size_t n_real, size_t g0, size_t g1,
                            double time) const override;
  size_t owner(size_t g) const override { return owner_[g]; }
  int period() const override { return period_; }
  double seam_omega() const override { return omega_; }
  void transform_vector(int s, double* v) const override;

  double alpha() const { return alpha_; }
  double seam_angle(double time) const { return beta0_ + omega_ * time; }
  size_t ghosts() const { return owner_.size(); }

 private:
  int period_;
  double alpha_, omega_, beta0_, cutoff_;
  double c_[2], s_[2];           // cos, sin of +alpha (index 0) and -alpha (index 1)
  std::vector<uint32_t> owner_;  // owner row of each ghost
  std::vector<uint8_t> which_;   // 0: +alpha, 1: -alpha
};

}  // namespace vc::sim
