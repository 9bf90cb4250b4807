// The stability guards of every run and pack: limits of the time step and the overlap, and
// the check made at every monitor row (docs/DESIGN.md §5 "Guards", §10).
#pragma once
#include "scene.hpp"
#include "simulate/engine/engine.hpp"

namespace vc::sim {

/// Stability limits (docs/DESIGN.md §5 "Guards", §10).
inline constexpr double kMaxDtFraction = 1.0;    // dt_fraction above this is refused
inline constexpr double kWarnDtFraction = 0.35;  // above this a warning
inline constexpr double kMaxOverlap = 0.10;      // overlap / smaller radius: runaway
// warn below this many dt per Hertz time: at ~13 steps per contact the energy error of one
// collision reaches ~4e-3 (docs/LIMITS.md); the default f = 0.2 gives 22 at 0.1 m/s
inline constexpr double kMinStepsPerCollision = 15;

/// Guards checked at every monitor row: non-finite state and overlap runaway throw a
/// one-line vc::Error; a short Hertz collision time warns once (sets *warned).
void check_stability(const Engine& e, const Scene& s, bool* warned);

}  // namespace vc::sim
