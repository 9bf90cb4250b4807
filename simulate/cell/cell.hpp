// The cell a scene simulates, behind one interface: what walls (and periodic images) it has,
// how an initial state is placed and checked at a fresh start, what it writes as file
// attributes, how `simulate pack` fills it, and whether the automatic schedule (shear next to
// a vane) applies. make_cell() is the one place that reads geometry.kind; everything else
// asks the cell.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "simulate/engine/engine.hpp"
#include "simulate/parallel/domain.hpp"
#include "simulate/run/io.hpp"
#include "simulate/run/options.hpp"

namespace vc::sim {

class CellGeometry {
 public:
  virtual ~CellGeometry() = default;
  /// geometry.kind of the scene ("box", "vane", "shear", "chute", "none").
  virtual const char* kind() const = 0;
  /// Checks beyond validate() for this kind (one-line vc::Error).
  virtual void check_scene(const Scene&) const {}
  /// Fresh start: brings an initial state into the cell's pose of t = 0 and refuses particles
  /// outside the cell (a resume is checked by check_state_in_cell at its own time instead).
  virtual void place_initial(InitState&, const Scene&) const {}
  /// Walls and periodic images of a run at dimensionless speed V; r_max: largest radius.
  virtual void add_walls(Engine&, const Scene&, double speed, double r_max) const {
    (void)speed;
    (void)r_max;
  }
  /// The gravity of the cell's frame / m s-2: along -z (gz) and along +x (gx); run.gravity
  /// straight down, but for the chute's, tilted by its angle.
  virtual void gravity(const Scene& s, double& gz, double& gx) const {
    gz = s.run.gravity;
    gx = 0;
  }
  /// The cell's fields of a particle file's root attributes.
  virtual void attrs(SampleAttrs&, const Scene&, double speed) const { (void)speed; }
  /// Whether a stored scene describes the same cell: throws naming the first key that differs.
  virtual void same_cell(const Scene& here, const Scene& there, const std::string& source) const;
  /// `simulate pack`.
  virtual void pack(const Scene&, const std::string& scene_toml, const PackOptions&) const;
  /// Whether the automatic schedule (spin-up to steady state, a window sized from the shear
  /// next to the vane) applies.
  virtual bool has_vane() const { return false; }
  /// How the cell splits into `parts` domains of an MPI run (domain.hpp): slabs in x for the
  /// box, sectors turning with the vane for the vane cell; r_max: largest radius. Throws a
  /// one-line vc::Error for a kind that cannot be split or parts too narrow.
  virtual Decomposition domains(const Scene& s, double speed, double r_max, int parts) const;
  /// Random positions filling the cell at solid fraction phi with its mean particle, for
  /// `simulate plan` without a particle file. Throws for a kind without a volume.
  virtual void fill_uniform(const Scene& s, double phi, uint64_t seed, std::vector<double>& x,
                            std::vector<double>& y, std::vector<double>& z) const;
};

/// The cells of a box of geometry.box (box, shear): the same box lengths as a stored scene's
/// (same_cell), random positions in it at solid fraction phi (fill_uniform).
void same_box(const Scene& here, const Scene& there, const std::string& source);
void fill_box(const Scene& s, double phi, uint64_t seed, std::vector<double>& x,
              std::vector<double>& y, std::vector<double>& z);

/// The cell of the scene's geometry.kind.
std::unique_ptr<CellGeometry> make_cell(const Scene& s);

/// The geometry and particle keys of a stored scene must equal the run's (a packing is only
/// valid for the cell and particles it was made for); material and run keys may differ.
/// Throws naming the first key that differs; an empty stored scene is accepted.
void check_init_scene(const Scene& s, const std::string& stored_toml, const std::string& source);

/// The loose lattice a pour starts from: particles.count spheres (0: as many as fit) of the
/// scene's sizes at rest on a jittered cubic lattice of spacing 1.1 d_max filling geometry.box
/// from its floor up (box.cpp; one-line vc::Error when they do not fit).
InitState pour_lattice(const Scene& s);

/// The pour of a pack: sets e up, then steps it until it has settled under gravity, after at
/// least the time its highest particle needs to fall to the floor (settle.hpp); row (may be
/// empty) receives every monitor row; the steps taken are added to *steps.
void settle_pour(Engine& e, const Scene& s, const PackOptions& o,
                 const std::function<void(const MonitorRow&)>& row, long* steps, bool* warned);

/// `simulate pack` for kind box: pours particles.count spheres from a loose lattice and
/// settles them (the box cell's pack, cell.hpp).
void pack_box(const Scene& s, const std::string& scene_toml, const PackOptions& o);

}  // namespace vc::sim
