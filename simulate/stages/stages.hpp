// The stages of `simulate`: `simulate run` (the run loop of run/run.hpp with the hooks of
// the scene's cell and, under MPI, of a decomposed run) and `simulate pack`.
#pragma once
#include <string>

#include "scene.hpp"
#include "simulate/run/options.hpp"

namespace vc::sim {

/// `simulate run`: returns the number of snapshots written.
long run_stage(const Scene& s, const std::string& scene_toml, const RunOptions& o);
/// `simulate pack`: kind box pours particles.count spheres from a loose lattice and settles
/// them; kind vane fills the cell, settles, cuts at height, settles again (vane.hpp).
void pack_stage(const Scene& s, const std::string& scene_toml, const PackOptions& o);

}  // namespace vc::sim
