// Domain decomposition of a cell between MPI ranks (docs/DESIGN.md §5 "Domains"): the
// geometry only, without MPI, so that `simulate plan` and the tests can build a
// decomposition of any size on one process. The exchange itself is domain_mpi.hpp.
//
// - Box: slabs of equal width in x between the side walls.
// - Vane cell: angular sectors of equal angle, which balance the load because the cell is
//   axisymmetric. The sectors turn with the vane (their first boundary is at
//   beta(t) = beta0 + Omega t, the wedge's seam when the cell is a periodic wedge), so a
//   blade never crosses a sector boundary, and the boundaries sweep past particles at rest
//   like the wedge's seams (Engine::need_rebuild, GhostLayer::seam_omega).
// - A part needs as ghosts every particle within the cutoff 2 r_max + skin of it: of the
//   other parts, and, in a periodic wedge, the images (rotations by +-alpha) of the parts
//   at the other seam. The distance is measured to the part's region, not to a neighbour's
//   boundary, so the ghost set is complete however narrow the parts are near the axis;
//   parts must still be 2 cutoffs wide (at the vane tip radius for sectors) for the halo to
//   stay a small fraction of the particles (check()).
#pragma once
#include <string>
#include <utility>
#include <vector>

namespace vc::sim {

struct Decomposition {
  enum class Kind { Slabs, Sectors };
  Kind kind = Kind::Slabs;
  int parts = 1;
  // slabs: the x range [lo, hi) / m split evenly (the outermost parts extend to infinity)
  double lo = 0, hi = 0;
  // sectors: angle of the first boundary at t = 0 / rad, its rotation rate / rad s-1, the
  // angle split evenly / rad (the wedge angle, or 2 pi), images of a periodic wedge (1: none)
  double beta0 = 0, omega = 0, span = 0;
  int period = 1;
  double arc_radius = 0;  // sectors: radius at which check() measures a sector's width / m
  double cutoff = 0;      // halo width: 2 r_max + skin / m
  // each slab or sector may be cut into layers of equal height in z between zlo and zhi (the
  // outermost extend to infinity): part q = layer * (parts / layers) + slab or sector
  int layers = 1;
  double zlo = 0, zhi = 0;
  // the cell's extent across the columns, for halo_surface(): sectors: radii of the annulus
  // the particles fill / m; slabs: the box's depth in y / m
  double r_in = 0, r_out = 0, depth = 0;

  /// Slabs or sectors per layer.
  int columns() const { return parts / layers; }
  /// Width of one slab (m) or sector (rad).
  double width() const;
  /// Empty if every part is at least 2 cutoffs wide, else why not (one line).
  std::string check() const;
  /// Boundary area of one inner part with other parts / m^2: its halo is about cutoff times
  /// this, the quantity a split into columns x layers minimises.
  double halo_surface() const;
  /// The part holding a particle at (x, y, z) at the given time.
  int owner(double x, double y, double z, double time) const;
  /// Distance from (x, y, z) to part q's region at the given time / m (0 inside).
  double distance(int q, double x, double y, double z, double time) const;
  /// Image shifts of the periodic wedge that can reach across a seam: {0}, {0, 1} (period
  /// 2: +alpha and -alpha are one rotation) or {0, 1, period - 1}.
  std::vector<int> shifts() const;
  /// Rotates (x, y) in place by image shift s (s alpha about z).
  void image(int s, double& x, double& y) const;
  /// The (part, shift) pairs that need a particle of part `self` at (x, y, z) as a ghost:
  /// its image s lies within the cutoff of part q ((self, 0), the particle itself, excluded).
  void halo_targets(int self, double x, double y, double z, double time,
                    std::vector<std::pair<int, int>>& out) const;

 private:
  int column_of(double x, double y, double time) const;
  double column_distance(int a, double x, double y, double time) const;
  double layer_height() const { return (zhi - zlo) / layers; }
};

/// Ranks of the MPI run this process belongs to (1 when MPI was not initialised, or in a
/// build without MPI).
int mpi_ranks();
/// Ranks an MPI launcher (mpirun, srun) says it started, from its environment; 1 without
/// one. A build without MPI refuses to run as one of several ranks.
int launcher_ranks();

}  // namespace vc::sim
