// XDMF 3 sidecar of a particle file (docs/DESIGN.md §2): samples.xdmf beside samples.h5 lets
// ParaView (Xdmf3 reader) open the snapshots as a temporal collection of point clouds with
// the attributes radius, id, velocity and angular_velocity. Every snapshot is a HyperSlab of
// the [S,N,3] datasets; the HDF5 file is referenced by its base name, so the pair can move.
#pragma once
#include <string>
#include <vector>

namespace vc::sim {

/// Path of the sidecar: "x.h5" -> "x.xdmf" (any other name gets ".xdmf" appended).
std::string xdmf_path(const std::string& h5_path);
/// Reads the shapes and times of the particle file and writes its sidecar atomically
/// (sidecar.tmp, then rename). Returns the sidecar's path.
std::string write_xdmf(const std::string& h5_path);
/// The sidecar text for a file of S snapshots of N particles at the given times.
std::string xdmf_text(const std::string& h5_name, size_t S, size_t N,
                      const std::vector<double>& times);

}  // namespace vc::sim
