// The shear cell (geometry.kind = shear): a triply periodic box in simple shear, Lees-Edwards
// images (engine/lees_edwards.hpp), flow along x, gradient along y, no walls, no gravity.
#pragma once
#include "simulate/cell/cell.hpp"

namespace vc::sim {

class ShearCell final : public CellGeometry {
 public:
  const char* kind() const override { return "shear"; }
  /// Every box length at least two ghost cut-offs (a particle sees one image of another).
  void check_scene(const Scene& s) const override;
  /// Refuses particles outside the box; gives the flow the shear's mean profile.
  void place_initial(InitState& in, const Scene& s) const override;
  void add_walls(Engine& e, const Scene& s, double speed, double r_max) const override;
  /// shear_velocity = gamma_dot Ly: a particle file's images stand slid by it times the time.
  void attrs(SampleAttrs& a, const Scene& s, double speed) const override;
  void same_cell(const Scene& here, const Scene& there, const std::string& source) const override;
  void pack(const Scene& s, const std::string& scene_toml, const PackOptions& o) const override;
  Decomposition domains(const Scene& s, double speed, double r_max, int parts) const override;
  void fill_uniform(const Scene& s, double phi, uint64_t seed, std::vector<double>& x,
                    std::vector<double>& y, std::vector<double>& z) const override;
};

}  // namespace vc::sim
