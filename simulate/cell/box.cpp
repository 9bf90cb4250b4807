// The box cell's pour (`simulate pack` for kind box) and the lattice it pours from.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "atomic.hpp"
#include "error.hpp"
#include "simulate/cell/cell.hpp"
#include "simulate/cell/rng.hpp"
#include "simulate/cell/scene_engine.hpp"
#include "simulate/run/guards.hpp"
#include "simulate/run/settle.hpp"

namespace vc::sim {

InitState pour_lattice(const Scene& s) {
  const double d = s.particles.d_mean, p = s.particles.polydispersity;
  const double Lx = s.geometry.box[0] * d, Ly = s.geometry.box[1] * d, Lz = s.geometry.box[2] * d;
  const double dmax = d * (1 + p);
  // loose lattice: spacing 1.1 d_max, a random jitter of +-0.04 d_max keeps spheres apart
  const double sp = 1.1 * dmax;
  const long nx = static_cast<long>(std::floor(Lx / sp)),
             ny = static_cast<long>(std::floor(Ly / sp));
  const long nz = static_cast<long>(std::floor(Lz / sp));
  if (nx < 1 || ny < 1 || nz < 1) throw Error("geometry.box is smaller than one particle");
  const long capacity = nx * ny * nz;
  const long N = s.particles.count > 0 ? s.particles.count : capacity;
  if (N > capacity)
    throw Error("particles.count = " + std::to_string(N) +
                " does not fit the pour lattice of the box (" + std::to_string(capacity) +
                " sites; enlarge geometry.box[2])");
  Rng rng(static_cast<uint64_t>(s.run.seed));
  InitState init;
  const double ox = 0.5 * (Lx - nx * sp) + 0.5 * sp, oy = 0.5 * (Ly - ny * sp) + 0.5 * sp;
  for (long k = 0; k < N; ++k) {
    const long ix = k % nx, iy = (k / nx) % ny, iz = k / (nx * ny);
    const double j = 0.04 * dmax;
    init.x.push_back(ox + ix * sp + j * (2 * rng.uniform() - 1));
    init.y.push_back(oy + iy * sp + j * (2 * rng.uniform() - 1));
    init.z.push_back(0.5 * sp + iz * sp + j * (2 * rng.uniform() - 1));
    init.radius.push_back(0.5 * d * (1 - p + 2 * p * rng.uniform()));
    for (auto* v : {&init.vx, &init.vy, &init.vz, &init.wx, &init.wy, &init.wz}) v->push_back(0.0);
  }
  return init;
}

void settle_pour(Engine& e, const Scene& s, const PackOptions& o,
                 const std::function<void(const MonitorRow&)>& row, long* steps, bool* warned) {
  e.setup();
  const Particles& P = e.particles();
  double ztop = 0;
  for (size_t i = 0; i < P.n_real; ++i) ztop = std::max(ztop, P.z[i]);
  // settled after at least the time the top layer needs to fall to the floor
  Progress prog(o.quiet);
  SettleSpec spec;
  spec.t_min = std::sqrt(2 * ztop / s.run.gravity);
  spec.phase = "pour";
  spec.row = row;
  settle(e, s, o, spec, prog, steps, warned);
}

void pack_box(const Scene& s, const std::string& scene_toml, const PackOptions& o) {
  if (!(s.run.gravity > 0)) throw Error("simulate pack needs run.gravity > 0 to pour a bed");
  const double d = s.particles.d_mean;
  const double Lx = s.geometry.box[0] * d, Ly = s.geometry.box[1] * d;
  const InitState init = pour_lattice(s);
  auto e = make_engine(s, init);
  AtomicOutput out(o.out);
  auto writer =
      std::make_unique<SampleWriter>(out.tmp_path(), scene_toml, *e, sample_attrs(s, *e, 0));
  bool warned = false;
  long st = 0;
  settle_pour(
      *e, s, o, [&](const MonitorRow& m) { writer->monitor(m); }, &st, &warned);
  const Particles& P = e->particles();
  e->record_next();
  e->step(1);
  check_stability(*e, s, &warned);
  writer->monitor(monitor_row(*e));
  writer->snapshot(*e);
  const double bed = bed_height(e->particles());
  double vol = 0;
  for (size_t i = 0; i < P.n_real; ++i) vol += 4.0 / 3.0 * kPi * std::pow(P.radius[i], 3);
  const double phi = vol / (Lx * Ly * bed);
  if (!o.quiet)
    std::fprintf(stderr,
                 "simulate: packed %zu particles in %.3g s simulated (%ld steps): bed height %.4g "
                 "m = %.2f d, mean packing fraction %.3f\n",
                 P.n_real, e->time(), st + 1, bed, bed / d, phi);
  writer->finish(bed, {{"steps", double(st + 1)}, {"packing_fraction", phi}});
  writer.reset();
  out.commit();
}

}  // namespace vc::sim
