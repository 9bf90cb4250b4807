// The shear cell: simple shear of a triply periodic box with Lees-Edwards boundaries
// (engine/lees_edwards.hpp), volume-controlled at the solid fraction `simulate pack` makes.
#include "simulate/cell/shear.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "atomic.hpp"
#include "error.hpp"
#include "format.hpp"
#include "simulate/cell/rng.hpp"
#include "simulate/cell/scene_engine.hpp"
#include "simulate/engine/lees_edwards.hpp"
#include "simulate/run/guards.hpp"

namespace vc::sim {

namespace {

// The solid fraction the random placement reaches easily (random sequential addition jams
// at 0.38); the packing grows the spheres from there.
constexpr double kPlacePhi = 0.25;
// Growth: this many stages, each of kStageSteps steps after the radii grew by the same factor,
// the velocities then set to zero (the growth's elastic energy taken out).
constexpr int kStages = 60;
constexpr long kStageSteps = 300;

void box_of(const Scene& s, double L[3]) {
  for (int c = 0; c < 3; ++c) L[c] = s.geometry.box.at(c) * s.particles.d_mean;
}

// Spheres of the scene's radii at random positions without overlap in the periodic box, their
// radii times `scale`, until their full-size volume reaches phi of the box.
InitState random_fill(const Scene& s, double scale) {
  const double d = s.particles.d_mean, p = s.particles.polydispersity;
  double L[3];
  box_of(s, L);
  Rng rng(static_cast<uint64_t>(s.run.seed));
  std::vector<double> radius;
  const double target = s.shear.phi * L[0] * L[1] * L[2];
  for (double vol = 0; vol < target;) {
    const double r = 0.5 * d * (1 - p + 2 * p * rng.uniform());
    const double v = 4.0 / 3.0 * kPi * r * r * r;
    if (vol + 0.5 * v > target) break;  // (the nearest count to the target)
    radius.push_back(r);
    vol += v;
  }
  if (radius.size() < 2)
    throw Error("shear: the box holds fewer than 2 particles at shear.phi; make it larger");
  // a grid of cells at least one scaled diameter wide, for the overlap test
  const double rmax = 0.5 * d * (1 + p) * scale;
  int nc[3];
  for (int c = 0; c < 3; ++c) nc[c] = std::max(1, static_cast<int>(L[c] / (2 * rmax)));
  std::vector<std::vector<uint32_t>> cell(size_t(nc[0]) * nc[1] * nc[2]);
  auto cell_of = [&](const double x[3], int k[3]) {
    for (int c = 0; c < 3; ++c) k[c] = std::min(nc[c] - 1, static_cast<int>(x[c] / L[c] * nc[c]));
  };
  InitState in;
  for (size_t i = 0; i < radius.size(); ++i) {
    const double r = radius[i] * scale;
    bool placed = false;
    for (int attempt = 0; attempt < 10000 && !placed; ++attempt) {
      const double x[3] = {L[0] * rng.uniform(), L[1] * rng.uniform(), L[2] * rng.uniform()};
      int k[3];
      cell_of(x, k);
      bool free = true;
      for (int a = -1; a <= 1 && free; ++a)
        for (int b = -1; b <= 1 && free; ++b)
          for (int c = -1; c <= 1 && free; ++c) {
            const int q[3] = {(k[0] + a + nc[0]) % nc[0], (k[1] + b + nc[1]) % nc[1],
                              (k[2] + c + nc[2]) % nc[2]};
            for (uint32_t j : cell[(size_t(q[2]) * nc[1] + q[1]) * nc[0] + q[0]]) {
              const double o[3] = {in.x[j], in.y[j], in.z[j]};
              double d2 = 0;
              for (int e = 0; e < 3; ++e) {
                double dd = x[e] - o[e];
                dd -= L[e] * std::round(dd / L[e]);  // the nearest image
                d2 += dd * dd;
              }
              const double rs = r + in.radius[j];
              if (d2 < rs * rs) {
                free = false;
                break;
              }
            }
          }
      if (!free) continue;
      cell[(size_t(k[2]) * nc[1] + k[1]) * nc[0] + k[0]].push_back(uint32_t(i));
      in.x.push_back(x[0]);
      in.y.push_back(x[1]);
      in.z.push_back(x[2]);
      in.radius.push_back(r);
      for (auto* v : {&in.vx, &in.vy, &in.vz, &in.wx, &in.wy, &in.wz}) v->push_back(0.0);
      placed = true;
    }
    if (!placed)
      throw Error("shear: could not place particle " + std::to_string(i) +
                  " at random; the box is too small for its particles");
  }
  return in;
}

// Every real row's radius its full one (by id) times scale, its mass and moment of inertia
// with it.
void grow(Particles& P, const std::vector<double>& full, double scale, double rho) {
  for (size_t i = 0; i < P.n_real; ++i) {
    const double r = full[P.id[i]] * scale;
    P.radius[i] = r;
    P.mass[i] = rho * 4.0 / 3.0 * kPi * r * r * r;
    P.inertia[i] = 0.4 * P.mass[i] * r * r;
    P.inv_mass[i] = 1.0 / P.mass[i];
    P.inv_inertia[i] = 1.0 / P.inertia[i];
  }
}

void rest(Particles& P) {
  for (auto* v : {&P.vx, &P.vy, &P.vz, &P.wx, &P.wy, &P.wz}) std::fill(v->begin(), v->end(), 0.0);
}

}  // namespace

void ShearCell::check_scene(const Scene& s) const {
  const double d = s.particles.d_mean;
  // (the ghost band: the largest diameter plus the skin, as add_walls makes it)
  const double cutoff = (1 + s.particles.polydispersity) * d + s.run.skin * d;
  double L[3];
  box_of(s, L);
  const char* axis[3] = {"x (flow)", "y (gradient: the sheared boundary)", "z (vorticity)"};
  for (int c = 0; c < 3; ++c)
    if (L[c] < 2 * cutoff)
      throw Error("invalid scene: geometry.box along " + std::string(axis[c]) + " is " +
                  fmt("%g", s.geometry.box[c]) + " d, less than two cut-offs (" +
                  fmt("%g", 2 * cutoff / d) +
                  " d; a cut-off is the largest diameter plus the skin)");
}

void ShearCell::place_initial(InitState& in, const Scene& s) const {
  double L[3];
  box_of(s, L);
  // A sheared state's images stand slid by D along x; a fresh start's stand at D = 0, so it
  // would set particles across the sheared boundary onto each other. (A pack is made at rest:
  // D = 0.)
  const double slid = in.shear_offset - L[0] * std::round(in.shear_offset / L[0]);
  if (std::fabs(slid) > 1e-9 * L[0])
    throw Error("the initial state is a sheared box whose images stand slid by " +
                fmt("%.4g", slid / s.particles.d_mean) +
                " d: continue it with --checkpoint and --resume, or start from a pack");
  for (size_t i = 0; i < in.size(); ++i) {
    const double p[3] = {in.x[i], in.y[i], in.z[i]};
    for (int c = 0; c < 3; ++c)
      if (!(p[c] >= 0 && p[c] < L[c]))
        throw Error("particle " + std::to_string(i) + " lies outside the shear box of the scene (" +
                    "geometry.box = " + fmt("%g", s.geometry.box[0]) + " x " +
                    fmt("%g", s.geometry.box[1]) + " x " + fmt("%g", s.geometry.box[2]) + " d)");
  }
  // The flow starts with the shear's mean profile v_x = gamma_dot (y - Ly/2): the state's own
  // profile (its least-squares slope, zero for a pack at rest) is replaced by it, so that a
  // sheared state continues at the scene's rate rather than at the sum of both.
  const size_t n = in.size();
  double my = 0, mv = 0;
  for (size_t i = 0; i < n; ++i) {
    my += in.y[i];
    mv += in.vx[i];
  }
  my /= n;
  mv /= n;
  double syy = 0, syv = 0;
  for (size_t i = 0; i < n; ++i) {
    syy += (in.y[i] - my) * (in.y[i] - my);
    syv += (in.y[i] - my) * (in.vx[i] - mv);
  }
  const double slope = syy > 0 ? syv / syy : 0.0;
  for (size_t i = 0; i < n; ++i)
    in.vx[i] +=
        (s.shear.gamma_dot - slope) * (in.y[i] - my) - mv + s.shear.gamma_dot * (my - 0.5 * L[1]);
}

void ShearCell::attrs(SampleAttrs& a, const Scene& s, double) const {
  a.shear_velocity = s.shear.gamma_dot * s.geometry.box.at(1) * s.particles.d_mean;
}

void ShearCell::add_walls(Engine& e, const Scene& s, double, double r_max) const {
  double L[3];
  box_of(s, L);
  const double cutoff = 2 * r_max + s.run.skin * s.particles.d_mean;
  e.set_ghost_layer(std::make_unique<LeesEdwardsGhosts>(L, s.shear.gamma_dot, cutoff));
}

void ShearCell::same_cell(const Scene& here, const Scene& there, const std::string& source) const {
  same_box(here, there, source);
}

Decomposition ShearCell::domains(const Scene&, double, double, int) const {
  throw Error("simulate: a shear box runs in one domain (no MPI decomposition of kind shear)");
}

void ShearCell::fill_uniform(const Scene& s, double phi, uint64_t seed, std::vector<double>& x,
                             std::vector<double>& y, std::vector<double>& z) const {
  fill_box(s, phi, seed, x, y, z);
}

// `simulate pack` for a shear box: spheres placed at random at a solid fraction of 0.25 (their
// radii scaled down), then grown in stages to their full size, frictionless and at rest between
// stages, in the periodic box without shear: a random isotropic packing at shear.phi.
void ShearCell::pack(const Scene& s, const std::string& scene_toml, const PackOptions& o) const {
  const double scale0 = std::min(1.0, std::cbrt(kPlacePhi / s.shear.phi));
  InitState init = random_fill(s, scale0);
  std::vector<double> full(init.radius);  // (by id: the rows' initial order)
  for (double& r : full) r /= scale0;
  Scene g = s;  // the growth: frictionless, in the periodic box at rest (no shear)
  g.material.friction = 0;
  g.material.wall_friction = 0;
  auto e = make_engine(g, init);
  {
    double L[3];
    box_of(s, L);
    const double r_max = 0.5 * s.particles.d_mean * (1 + s.particles.polydispersity);
    e->set_ghost_layer(
        std::make_unique<LeesEdwardsGhosts>(L, 0.0, 2 * r_max + s.run.skin * s.particles.d_mean));
  }
  AtomicOutput out(o.out);
  e->setup();
  bool warned = false;
  long steps = 0;
  for (int k = 1; k <= kStages; ++k) {
    Particles& P = e->particles();
    // (geometric stages: each the same relative growth; the last exactly the full radii)
    grow(P, full, k == kStages ? 1.0 : std::pow(scale0, 1.0 - double(k) / kStages),
         s.particles.density);
    rest(P);
    e->setup();
    e->step(kStageSteps);
    steps += kStageSteps;
    check_stability(*e, g, &warned);
  }
  // the last stage's grains at rest, then a relaxation at full size
  rest(e->particles());
  e->setup();
  e->step(kStageSteps);
  steps += kStageSteps;
  rest(e->particles());
  e->setup();
  // (the writer stores the particles' radii: made once they have their full size)
  SampleAttrs attrs = sample_attrs(s, *e, 0);
  attrs.shear_velocity = 0;  // (grown at rest: the images stand unslid)
  auto writer = std::make_unique<SampleWriter>(out.tmp_path(), scene_toml, *e, attrs);
  e->record_next();
  e->step(1);
  check_stability(*e, g, &warned);
  writer->monitor(monitor_row(*e));
  writer->snapshot(*e);
  const Particles& P = e->particles();
  double vol = 0, L[3];
  box_of(s, L);
  for (size_t i = 0; i < P.n_real; ++i) vol += 4.0 / 3.0 * kPi * std::pow(P.radius[i], 3);
  const double phi = vol / (L[0] * L[1] * L[2]);
  if (!o.quiet)
    std::fprintf(stderr,
                 "simulate: packed %zu particles in a periodic box of %g x %g x %g d by growth "
                 "(%ld steps): solid fraction %.4f\n",
                 P.n_real, s.geometry.box[0], s.geometry.box[1], s.geometry.box[2], steps + 1, phi);
  writer->finish(L[2], {{"steps", double(steps + 1)}, {"packing_fraction", phi}});
  writer.reset();
  out.commit();
}

}  // namespace vc::sim
