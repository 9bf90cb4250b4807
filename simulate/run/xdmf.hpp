// XDMF sidecar of a particle file (docs/DESIGN.md §2, docs/reading-outputs.md "ParaView"):
// samples.xdmf beside samples.h5 opens in ParaView's three XDMF readers as a temporal
// collection of point clouds (one vertex cell per particle) with the arrays radius, id,
// velocity and angular_velocity. Snapshot s reads the views /snapshot_views/<s>/... that
// SampleWriter::finish writes (common/xdmf_sidecar.hpp: why not slabs of the [S,N,3] sets); a file
// without them (written before they existed) gets slabs, which only the XDMF reader opens.
#pragma once
#include <string>
#include <vector>

namespace vc::sim {

/// Path of the sidecar: "x.h5" -> "x.xdmf" (any other name gets ".xdmf" appended).
std::string xdmf_path(const std::string& h5_path);
/// Reads the shapes and times of the particle file and writes its sidecar atomically
/// (sidecar.tmp, then rename). Returns the sidecar's path.
std::string write_xdmf(const std::string& h5_path);
/// The sidecar text for a file of S snapshots of N particles at the given times (views:
/// whether the file has /snapshot_views).
std::string xdmf_text(const std::string& h5_name, size_t S, size_t N,
                      const std::vector<double>& times, bool views = true);

}  // namespace vc::sim
