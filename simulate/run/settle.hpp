// The settling loop of `simulate pack` (every cell's pour).
#pragma once
#include <functional>

#include "scene.hpp"
#include "simulate/engine/engine.hpp"
#include "simulate/run/io.hpp"
#include "simulate/run/options.hpp"

namespace vc::sim {

/// What settle() needs besides the engine.
struct SettleSpec {
  double t_min = 0;        // s of simulated time to run at least (from the engine's time now)
  const char* phase = "";  // named in progress lines and errors (pour, after cut)
  // J added to the kinetic-energy tolerance (the vane pack: the rigid rotation that the slow
  // vane keeps up); empty: none
  std::function<double(const Engine&)> extra_tolerance;
  std::function<void(const MonitorRow&)> row;  // receives every monitor row
  // background drag / s-1: velocities and spins decay as exp(-damping t) on top of the
  // contact forces; 0: none
  double damping = 0;
};

/// The settling loop of `simulate pack`: steps in chunks of 500 (guards and a monitor row
/// after each) until, after at least t_min, the kinetic energy is below
/// o.settle_ke * (total mass) g d_mean plus the extra tolerance; vc::Error after o.max_time
/// of simulated time. Adds the steps taken to *steps (progress rates count them).
void settle(Engine& e, const Scene& s, const PackOptions& o, const SettleSpec& spec, Progress& prog,
            long* steps, bool* warned);

}  // namespace vc::sim
