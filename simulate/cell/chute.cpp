// The chute cell: a layer of grains on a rough base of fixed grains, periodic in x and y,
// under gravity tilted by chute.angle (docs/chute.md).
#include "simulate/cell/chute.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "atomic.hpp"
#include "error.hpp"
#include "format.hpp"
#include "simulate/cell/scene_engine.hpp"
#include "simulate/engine/lees_edwards.hpp"
#include "simulate/run/guards.hpp"

namespace vc::sim {

namespace {

void box_of(const Scene& s, double L[3]) {
  for (int c = 0; c < 3; ++c) L[c] = s.geometry.box.at(c) * s.particles.d_mean;
}

// The ghost band of the periodic images: the largest diameter plus the skin.
double cutoff_of(const Scene& s, double r_max) {
  return 2 * r_max + s.run.skin * s.particles.d_mean;
}

}  // namespace

void ChuteCell::check_scene(const Scene& s) const {
  const double d = s.particles.d_mean;
  const double cutoff = cutoff_of(s, 0.5 * (1 + s.particles.polydispersity) * d);
  const char* axis[2] = {"x (down the slope)", "y (across the slope)"};
  for (int c = 0; c < 2; ++c)
    if (s.geometry.box[c] * d < 2 * cutoff)
      throw Error("invalid scene: geometry.box along " + std::string(axis[c]) + " is " +
                  fmt("%g", s.geometry.box[c]) + " d, less than two cut-offs (" +
                  fmt("%g", 2 * cutoff / d) +
                  " d; a cut-off is the largest diameter plus the skin)");
}

void ChuteCell::place_initial(InitState& in, const Scene& s) const {
  if (in.fixed_count == 0)
    throw Error(
        "the initial state has no fixed base (root attribute fixed_particles): a chute "
        "starts from `simulate pack` of a chute scene");
  if (in.fixed_count >= in.size())
    throw Error("the initial state is all base: no grain of it is free to flow");
  // (a periodic box: a centre beyond x or y is its image's, brought into [0, L))
  double L[3];
  box_of(s, L);
  for (size_t i = 0; i < in.size(); ++i)
    for (int c = 0; c < 2; ++c) {
      double& x = c == 0 ? in.x[i] : in.y[i];
      x -= L[c] * std::floor(x / L[c]);
      if (x >= L[c]) x -= L[c];
    }
}

void ChuteCell::add_walls(Engine& e, const Scene& s, double, double r_max) const {
  double L[3];
  box_of(s, L);
  e.set_ghost_layer(std::make_unique<LeesEdwardsGhosts>(L, 0.0, cutoff_of(s, r_max), false));
}

void ChuteCell::gravity(const Scene& s, double& gz, double& gx) const {
  const double a = s.chute.angle * kPi / 180;
  gz = s.run.gravity * std::cos(a);
  gx = s.run.gravity * std::sin(a);
}

void ChuteCell::same_cell(const Scene& here, const Scene& there, const std::string& source) const {
  same_box(here, there, source);
  if (here.chute.base != there.chute.base)
    throw Error(
        source + " was made for another scene: chute.base = " + fmt("%.10g", there.chute.base) +
        " there, " + fmt("%.10g", here.chute.base) + " here (run simulate pack for this scene)");
}

Decomposition ChuteCell::domains(const Scene&, double, double, int) const {
  throw Error("simulate: a chute runs in one domain (no MPI decomposition of kind chute)");
}

void ChuteCell::fill_uniform(const Scene& s, double phi, uint64_t seed, std::vector<double>& x,
                             std::vector<double>& y, std::vector<double>& z) const {
  fill_box(s, phi, seed, x, y, z);
}

// `simulate pack` for a chute: the box's lattice poured upright onto a floor in the periodic
// box and settled; the grains whose centres lie below chute.base become the fixed base (a
// random, rough slab of the same grains, as in Silbert et al. 2001), ids first; the rest,
// at rest on it, is the layer that flows once the run tilts gravity.
void ChuteCell::pack(const Scene& s, const std::string& scene_toml, const PackOptions& o) const {
  const double d = s.particles.d_mean;
  double L[3];
  box_of(s, L);
  InitState lattice = pour_lattice(s);
  auto e = build_engine(s, lattice, 0);
  e->set_gravity(s.run.gravity, 0);  // (poured upright)
  Wall floor = Wall::plane("floor", 0, 0, 0, 0, 0, 1);
  floor.friction = s.material.wall_friction;
  e->add_wall(floor);
  bool warned = false;
  long steps = 0;
  settle_pour(*e, s, o, nullptr, &steps, &warned);
  const Particles& P = e->particles();
  // the settled grains by id, the base first
  const size_t n = P.n_real;
  std::vector<size_t> row(n);
  for (size_t i = 0; i < n; ++i) row[P.id[i]] = i;
  std::vector<size_t> base, flow;
  for (size_t k = 0; k < n; ++k) (P.z[row[k]] < s.chute.base * d ? base : flow).push_back(row[k]);
  if (base.empty())
    throw Error("chute.base = " + fmt("%g", s.chute.base) +
                " d lies below every poured grain's centre: the base is empty (raise it)");
  if (flow.empty())
    throw Error("chute.base = " + fmt("%g", s.chute.base) +
                " d lies above every poured grain: nothing is left to flow (lower it, or pour "
                "more particles)");
  InitState init;
  for (const auto* part : {&base, &flow})
    for (size_t i : *part) {
      init.x.push_back(P.x[i]);
      init.y.push_back(P.y[i]);
      init.z.push_back(P.z[i]);
      init.radius.push_back(P.radius[i]);
      for (auto* v : {&init.vx, &init.vy, &init.vz, &init.wx, &init.wy, &init.wz}) v->push_back(0);
    }
  init.fixed_count = base.size();
  // the pack: its base fixed, no floor, still upright (the run tilts it)
  auto f = make_engine(s, init);
  f->set_gravity(s.run.gravity, 0);
  AtomicOutput out(o.out);
  auto writer =
      std::make_unique<SampleWriter>(out.tmp_path(), scene_toml, *f, sample_attrs(s, *f, 0));
  f->setup();
  f->record_next();
  f->step(1);
  check_stability(*f, s, &warned);
  writer->monitor(monitor_row(*f));
  writer->snapshot(*f);
  const Particles& Q = f->particles();
  const double bed = bed_height(Q);
  double vol = 0;
  for (size_t i = 0; i < Q.n_real; ++i)
    if (!Q.fixed(i) && Q.z[i] > s.chute.base * d + 2 * d && Q.z[i] < bed - 2 * d)
      vol += 4.0 / 3.0 * kPi * std::pow(Q.radius[i], 3);
  const double phi = vol / (L[0] * L[1] * std::max(0.0, bed - s.chute.base * d - 4 * d));
  if (!o.quiet)
    std::fprintf(stderr,
                 "simulate: packed a chute of %zu particles on a base of %zu fixed ones in %.3g s "
                 "simulated (%ld steps): bed height %.4g m = %.2f d, packing fraction %.3f of its "
                 "interior\n",
                 flow.size(), base.size(), e->time(), steps + 1, bed, bed / d, phi);
  writer->finish(bed, {{"steps", double(steps + 1)}, {"packing_fraction", phi}});
  writer.reset();
  out.commit();
}

}  // namespace vc::sim
