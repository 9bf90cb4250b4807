#include "simulate/run/settle.hpp"

#include <cmath>
#include <cstdio>
#include <string>

#include "error.hpp"
#include "format.hpp"
#include "simulate/run/guards.hpp"

namespace vc::sim {

void settle(Engine& e, const Scene& s, const PackOptions& o, const SettleSpec& spec, Progress& prog,
            long* steps, bool* warned) {
  const Particles& P = e.particles();
  const double d = s.particles.d_mean;
  double msum = 0;
  for (size_t i = 0; i < P.n_real; ++i)
    if (!P.fixed(i)) msum += P.mass[i];
  const double t_end = e.time() + o.max_time, t_start = e.time();
  const long check_every = 500;
  // the drag acts every kDragEvery steps (a factor exp(-damping kDragEvery dt) of at most
  // 1 - 1e-2 for the damping rates of a pack, so the splitting error is negligible)
  const long kDragEvery = 10;
  const double drag = std::exp(-spec.damping * kDragEvery * e.dt());
  while (true) {
    if (spec.damping > 0)
      for (long k = 0; k < check_every; k += kDragEvery) {
        e.step(kDragEvery);
        e.scale_velocities(drag);
      }
    else
      e.step(check_every);
    *steps += check_every;
    check_stability(e, s, warned);
    const MonitorRow m = monitor_row(e);
    if (spec.row) spec.row(m);
    e.reset_stats();
    const double extra = spec.extra_tolerance ? spec.extra_tolerance(e) : 0.0;
    const double tol = o.settle_ke * msum * s.run.gravity * d + extra;
    if (prog.due()) {
      const double el = prog.elapsed();
      std::fprintf(stderr,
                   "simulate: pack %s t = %.4g s  KE / tolerance = %.3g  %.3g particle-steps/s\n",
                   spec.phase, e.time(), m.kinetic_energy / tol,
                   el > 0 ? double(*steps) * P.n_real / el : 0.0);
    }
    if (e.time() - t_start >= spec.t_min && m.kinetic_energy < tol) return;
    if (e.time() > t_end)
      throw Error(
          std::string("pack did not settle (") + spec.phase + ") within " + fmt("%g", o.max_time) +
          " s of simulated time (kinetic energy still above the tolerance; raise --max-time)");
  }
}

}  // namespace vc::sim
