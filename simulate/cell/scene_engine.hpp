// A scene's engine: its law, time step, particles, the walls of its cell and, for a periodic
// wedge or a decomposed run, its ghost layer; fresh, resumed or rejoined.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "scene.hpp"
#include "simulate/engine/engine.hpp"
#include "simulate/run/io.hpp"

namespace vc::sim {

/// Validates the scene for simulate (vane cell checks of vane.hpp; dt_fraction limit).
void check_scene(const Scene& s);
/// An engine with the scene's physics, walls and the given particles (not yet set up).
/// speed: dimensionless vane speed V (Eq. 2) for kind vane. A particle file's state must
/// come from the same cell and particles (geometry and particle keys of its stored scene);
/// for kind vane it is turned back by its vane angle to the blade pose of t = 0 and the
/// periodic wedge is installed when wedge_blades < blades.
std::unique_ptr<Engine> make_engine(const Scene& s, const InitState& init, double speed = 0);
/// The engine of the scene with these particles (rows in the given order: rows 0 ..
/// init.fixed_count - 1 fixed), its gravity, walls and ghost layer, without a check of where
/// the particles lie: the callers do that (a fresh start against the cell at t = 0, a resume
/// against the cell at the checkpoint's time, a cell's own pack where it pours them).
/// replicated: every rank holds every particle (a decomposed run splits them at setup).
std::unique_ptr<Engine> build_engine(const Scene& s, const InitState& init, double speed,
                                     bool replicated = true);
/// An engine of the scene continuing from a checkpointed state (restore_state done, no
/// setup()). The state is checked against the cell as it stands at the state's time (blades
/// turned by omega t), not against the pose of t = 0 that a fresh start is checked with.
/// source names the checkpoint in errors.
std::unique_ptr<Engine> resume_engine(const Scene& s, const EngineState& st, double speed,
                                      const std::string& source);
/// An engine of the scene continuing from the states of a decomposed run's domains on
/// another rank count (Engine::setup_rejoined; decomposed afresh when this run has several).
std::unique_ptr<Engine> rejoin_engine(const Scene& s, const std::vector<EngineState>& pieces,
                                      double speed, const std::string& source);
/// Refuses a state with a particle centre deeper than 10 % of its radius inside any wall of
/// the engine at the engine's current time (one line naming source, the particle and wall).
void check_state_in_cell(const Engine& e, const std::string& source);
/// Adds the walls of the scene kind (box: six planes, x0 x1 y0 y1 bottom top; vane: bottom,
/// outer, shaft, blades turning at omega_from_speed(s, speed)).
void add_scene_walls(Engine& e, const Scene& s, double speed = 0);

/// The root attributes of a sample file of the scene's cell run by e at speed V.
SampleAttrs sample_attrs(const Scene& s, const Engine& e, double speed);

}  // namespace vc::sim
