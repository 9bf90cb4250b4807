#include "simulate/run/guards.hpp"

#include <algorithm>

#include "error.hpp"
#include "format.hpp"

namespace vc::sim {

void check_stability(const Engine& e, const Scene& s, bool* warned) {
  if (!e.state_finite())
    throw Error("unstable run at t = " + fmt("%.6g", e.time()) +
                " s: non-finite positions or velocities (reduce run.dt_fraction)");
  const double ov = e.stats().max_overlap;
  if (ov > kMaxOverlap)
    throw Error("unstable run at t = " + fmt("%.6g", e.time()) + " s: overlap of " +
                fmt("%.3g", 100 * ov) + "% of a radius exceeds the " +
                fmt("%g", 100 * kMaxOverlap) +
                "% limit (overlap runaway: reduce run.dt_fraction, raise material.young or slow "
                "the impacts)");
  const double v = e.stats().max_approach;
  if (warned && !*warned && v > 0) {
    // a typical pair: two spheres of the mean radius and mass of the run
    const Particles& p = e.particles();
    double rsum = 0, msum = 0;
    size_t mobile = 0;
    for (size_t i = 0; i < p.n_real; ++i)
      if (!p.fixed(i)) {  // (a chute's base grains have no mass of their own: kFixedMass)
        rsum += p.radius[i];
        msum += p.mass[i];
        ++mobile;
      }
    const double rm = rsum / std::max<size_t>(1, mobile), mm = msum / std::max<size_t>(1, mobile);
    const double tc = e.params().law.collision_time(0.5 * mm, 0.5 * rm, v);
    if (tc < kMinStepsPerCollision * e.dt()) {
      warn("simulate", "collision time of the " + e.params().law.name() +
                           " law at the fastest impact seen (" + fmt("%.3g", v) + " m/s) is only " +
                           fmt("%.1f", tc / e.dt()) + " time steps (< " +
                           fmt("%g", kMinStepsPerCollision) +
                           "): contacts are poorly resolved; reduce run.dt_fraction");
      *warned = true;
    }
  }
  (void)s;
}

}  // namespace vc::sim
