// Initial tables (simulate run --init) shared by the simulate tests.
#pragma once
#include <cstdint>
#include <sstream>
#include <string>

#include "simulate/cell/rng.hpp"

namespace vc::testing {

/// A polydisperse bed of n spheres of d = 1 mm (radii 0.4-0.6 mm) on a loose lattice `width`
/// sites square and as high as needed, with small random horizontal velocities: falling
/// into a box, it makes many contacts, rebuilds and wall springs. One table row per sphere.
inline std::string lattice_bed(int n, int width, uint64_t seed) {
  vc::sim::Rng rng(seed);
  std::ostringstream o;
  o.precision(17);
  const double d = 1e-3;
  for (int k = 0; k < n; ++k) {
    const int ix = k % width, iy = (k / width) % width, iz = k / (width * width);
    const double r = 0.5 * d * (0.8 + 0.4 * rng.uniform());
    o << (ix + 0.8) * 1.15 * d << " " << (iy + 0.8) * 1.15 * d << " " << (iz + 0.6) * 1.15 * d
      << " " << 0.1 * (rng.uniform() - 0.5) << " " << 0.1 * (rng.uniform() - 0.5) << " 0  0 0 0  "
      << r << "\n";
  }
  return o.str();
}

}  // namespace vc::testing
