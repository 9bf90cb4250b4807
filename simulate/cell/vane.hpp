// The vane shear cell of the paper (paper section 2; docs/DESIGN.md §3 scene keys, §5): flat
// bottom z = 0, a stationary outer cylinder Ro, and the vane (shaft cylinder plus `blades` radial
// plates from the shaft to Ri, z from 0 to blade_top) turning rigidly about z at Omega. Simulated
// whole (wedge_blades = blades) or as a rotational-periodic wedge of wedge_blades blades
// (wedge.hpp). Blade k sits at angle beta(t) + alpha (k + f) / wedge_blades, beta(t) = Omega t
// the seam, alpha = 2 pi wedge_blades / blades, f = blade_phase blades / 360: blade 0 at
// geometry.blade_phase at t = 0. A wedge needs f = 1/2 (blade_phase = 180 / blades, the
// default for 6 blades): its seams then lie midway between blades; the whole cell takes any
// phase (a LIGGGHTS vane has its blades at 0, 60, 120, ... degrees: blade_phase = 0).
#pragma once
#include <string>
#include <vector>

#include "simulate/engine/engine.hpp"
#include "simulate/run/io.hpp"
#include "simulate/run/options.hpp"
#include "simulate/run/settle.hpp"

namespace vc::sim {

/// Clean errors for a vane scene beyond validate(): sizes, blade and shaft fit, wedge.
void check_vane_scene(const Scene& s);
/// Height of the blade tops / m: well above any fill of simulate pack (8 x height).
double blade_top(const Scene& s);
/// The wedge's blades at the pose of t = 0 (plates blade0, blade1, ..., not turning): the
/// walls of add_vane_walls and the obstacles of the fill and of the initial-state check.
std::vector<Wall> vane_blades(const Scene& s);
/// Adds bottom, outer, shaft and the wedge's blades turning at omega (rad/s).
void add_vane_walls(Engine& e, const Scene& s, double omega);
/// Images of the periodic wedge in the full cell: blades / wedge_blades (1: the full cell).
int wedge_period(const Scene& s);
/// Installs the periodic wedge's ghost layer (nothing for the full cell). r_max: largest radius.
void add_vane_wedge(Engine& e, const Scene& s, double omega, double r_max);
/// Rotates an initial state about z by -angle (a particle file written at vane angle `angle`
/// is brought back to the pose of t = 0) and checks that every particle lies inside the cell.
void place_vane_init(InitState& init, const Scene& s, double angle);

/// Fills the vane fields of a particle file's root attributes (Ri, Ro in m, blades,
/// wedge_angle, speed, omega).
void vane_attrs(SampleAttrs& a, const Scene& s, double speed);

/// Bulk solid fraction: particle volume with centres in the gap r in [Ri + 2d, Ro - 2d],
/// z in [z0, z1], over the volume of that wedge sector.
double bulk_packing_fraction(const Particles& p, const Scene& s, double z0, double z1);

/// `simulate pack` for kind vane: fill, settle with the vane turning slowly, cut at height,
/// settle again, write one snapshot.
void pack_vane(const Scene& s, const std::string& scene_toml, const PackOptions& o);

/// Dimensionless vane speed of the packing stage (Eq. 2): "very slowly".
inline constexpr double kPackSpeed = 1e-4;

}  // namespace vc::sim
