// Writer of particle files (docs/DESIGN.md §2, schema vanecell.samples/1) from plain arrays.
// Used by the tests and the benchmark generator of `average` to build synthetic inputs whose
// fields are known exactly; any stage may use it to make a valid particle file. Streams one
// snapshot at a time (extendable datasets), so a file far larger than memory can be written.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "h5.hpp"

namespace vc::average {

/// Root attributes of a particle file (SI units, docs/DESIGN.md §2).
struct SamplesHeader {
  double speed = 0.0;                      // dimensionless vane speed V (Eq. 2)
  double omega = 0.0;                      // vane angular speed / rad s-1
  double d_mean = 1e-3;                    // mean diameter / m
  double rho_p = 2400.0;                   // particle density / kg m-3
  double gravity = 9.81;                   // m s-2
  double Ri = 0.0275;                      // blade tip radius / m
  double Ro = 0.0575;                      // outer wall radius / m
  double bed_height = 0.038;               // m
  double wedge_angle = 6.283185307179586;  // rad
  int64_t blades = 6;
  double dt = 1e-6;   // DEM time step / s
  std::string scene;  // resolved TOML (empty: the default scene with d_mean, rho_p)
};

/// One snapshot: flat arrays, x y z per row. Contacts: each pair once, j = -(k+1) for wall k,
/// force on i from j, branch from the centre of i to the centre of j (wall: to the point).
struct SnapshotData {
  double time = 0.0;
  std::vector<double> position, velocity, angular_velocity;  // [N*3]
  std::vector<int64_t> ci, cj;                               // [C]
  std::vector<double> force, branch, point;                  // [C*3]
};

class SamplesWriter {
 public:
  /// Creates the file (truncating) and writes the header, radii, ids and wall names.
  SamplesWriter(const std::string& path, const SamplesHeader& h, const std::vector<double>& radius,
                const std::vector<std::string>& walls = {"bottom", "outer", "vane"});
  ~SamplesWriter();
  void add(const SnapshotData& s);
  /// Writes the contact offsets and a short monitor series; the file is complete after this.
  void close();

 private:
  std::unique_ptr<h5::File> f_;
  size_t n_ = 0, snaps_ = 0;
  std::vector<uint64_t> offset_{0};
  std::vector<double> times_;
};

/// Writes a whole particle file at once.
void write_samples(const std::string& path, const SamplesHeader& h,
                   const std::vector<double>& radius, const std::vector<SnapshotData>& snaps);

}  // namespace vc::average
