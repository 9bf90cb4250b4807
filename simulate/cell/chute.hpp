// The chute cell (geometry.kind = chute): an inclined layer of grains flowing down a rough
// base, periodic in x (the flow) and y (across it), gravity tilted by chute.angle towards +x,
// a free surface above. The base is a slab of the pour's own grains held fixed.
#pragma once
#include "simulate/cell/cell.hpp"

namespace vc::sim {

class ChuteCell final : public CellGeometry {
 public:
  const char* kind() const override { return "chute"; }
  /// The periodic lengths x and y at least two ghost cut-offs.
  void check_scene(const Scene& s) const override;
  /// Refuses a state without a fixed base; brings the centres into the periodic box.
  void place_initial(InitState& in, const Scene& s) const override;
  /// Periodic images in x and y (no shear, z open); no walls.
  void add_walls(Engine& e, const Scene& s, double speed, double r_max) const override;
  /// g cos(angle) along -z and g sin(angle) along +x.
  void gravity(const Scene& s, double& gz, double& gx) const override;
  void same_cell(const Scene& here, const Scene& there, const std::string& source) const override;
  /// Pours particles.count grains upright onto a floor, then fixes those whose centres lie
  /// below chute.base as the base (their ids 0 .. fixed_particles - 1) and takes the floor away.
  void pack(const Scene& s, const std::string& scene_toml, const PackOptions& o) const override;
  Decomposition domains(const Scene& s, double speed, double r_max, int parts) const override;
  void fill_uniform(const Scene& s, double phi, uint64_t seed, std::vector<double>& x,
                    std::vector<double>& y, std::vector<double>& z) const override;
};

}  // namespace vc::sim
