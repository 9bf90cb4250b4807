// Lees-Edwards images: simple shear of a triply periodic box (the `shear` cell).
#pragma once
#include <cstdint>
#include <vector>

#include "simulate/engine/engine.hpp"

namespace vc::sim {

/// The images of a triply periodic box [0, Lx) x [0, Ly) x [0, Lz) in simple shear at rate
/// gamma_dot: flow along x, gradient along y (Lees and Edwards 1972). The copies of the box
/// above and below, across y = Ly and y = 0, slide along x with the mean flow: the image of
/// a particle across the sheared boundary (ky = +1) is displaced by D(t) = gamma_dot Ly t
/// along x and moves faster by gamma_dot Ly (the velocity remap of a particle that crosses
/// it); x and z are plainly periodic. Image k = (kx, ky, kz) is the translation
/// (kx Lx + ky D(t), ky Ly, kz Lz) with velocity (ky gamma_dot Ly, 0, 0); translations
/// compose by adding k, so a spring (a lab-frame vector) is carried unchanged. Its shift code
/// holds kx in 15 bits and ky, kz in 4 bits each, two's complement (D is not reduced modulo Lx,
/// so kx grows with the strain: the box refuses to go on beyond a strain of 16,000 Lx / Ly).
/// With z open (the chute: gamma_dot = 0, a base below and a free surface above) the layer is
/// periodic in x and y only: no image across z, no wrap, any height.
class LeesEdwardsGhosts : public GhostLayer {
 public:
  /// L: the box lengths (m); cutoff: the ghost band (2 r_max + skin, m), every periodic length
  /// at least twice it (a particle then sees one image of any other, never its own).
  LeesEdwardsGhosts(const double L[3], double gamma_dot, double cutoff, bool periodic_z = true);
  void wrap(Particles& p, double time, std::vector<int>& shift) override;
  void build(Particles& p, std::vector<uint64_t>& keys, double time) override;
  void update(Particles& p, double time) override;
  bool splits() const override { return true; }
  size_t ghosts_below(size_t row) const override;
  void update_ghosts(Particles& p, size_t g0, size_t g1, double time) override;
  bool update_ghost_records(double* rec, size_t stride, size_t n_real, size_t g0, size_t g1,
                            double time) const override;
  size_t owner(size_t g) const override { return owner_[g]; }
  int period() const override { return 1; }
  int compose(int s, int wa, int wb) const override;
  bool adjacent(int s) const override;
  double image_drift(double elapsed, double) const override;
  void transform_vector(int, double*) const override {}

  /// The x offset of the box above at time t, D(t) = gamma_dot Ly t.
  double offset(double time) const { return gamma_dot_ * L_[1] * time; }
  /// The shift code of image k and back.
  static int code(int kx, int ky, int kz);
  static void components(int code, int& kx, int& ky, int& kz);

 private:
  double L_[3], gamma_dot_, cutoff_;
  bool periodic_z_;
  std::vector<uint32_t> owner_;  // owner row of each ghost, non-decreasing
  std::vector<int> kx_, ky_, kz_;
};

}  // namespace vc::sim
