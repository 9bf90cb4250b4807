#include "vane.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "atomic.hpp"
#include "error.hpp"
#include "format.hpp"
#include "wedge.hpp"

namespace vc::sim {

namespace {

double r_max_of(const Scene& s) {
  return 0.5 * s.particles.d_mean * (1 + s.particles.polydispersity);
}

// Blade k of the wedge at t = 0 (seam beta0 = 0): midway placement, see vane.hpp.
double blade_angle(const Scene& s, int k) {
  return wedge_angle(s) * (k + 0.5) / s.geometry.wedge_blades;
}

}  // namespace

std::vector<Wall> vane_blades(const Scene& s) {
  const auto& g = s.geometry;
  const double d = s.particles.d_mean;
  std::vector<Wall> blades;
  for (int k = 0; k < g.wedge_blades; ++k)
    blades.push_back(Wall::plate("blade" + std::to_string(k), blade_angle(s, k), g.shaft_radius * d,
                                 g.Ri * d, g.blade_thickness * d, 0.0, blade_top(s)));
  return blades;
}

void check_vane_scene(const Scene& s) {
  const auto& g = s.geometry;
  const double d = s.particles.d_mean, dmax = 2 * r_max_of(s) / d;  // in d
  if (!(g.height > 0)) throw Error("geometry.height must be > 0");
  if (!(g.Hm > 0)) throw Error("geometry.Hm must be > 0");
  if (!(g.blade_thickness > 0)) throw Error("geometry.blade_thickness must be > 0");
  if (!(g.Ri > g.shaft_radius))
    throw Error("geometry.shaft_radius must be smaller than geometry.Ri");
  if (!(g.Ro - g.Ri >= 2 * dmax))
    throw Error("geometry.Ro - geometry.Ri = " + fmt("%g", g.Ro - g.Ri) +
                " d leaves no gap for the particles (needs >= 2 largest diameters)");
  // blades must not overlap each other at the shaft: half-thickness within half the spacing
  if (g.blade_thickness / 2 >= std::max(g.shaft_radius, 1e-12) * std::sin(kPi / g.blades))
    throw Error("geometry.blade_thickness = " + fmt("%g", g.blade_thickness) +
                " d: neighbouring blades overlap at the shaft (enlarge geometry.shaft_radius)");
  if (g.wedge_blades < g.blades) {
    // the image set of the wedge is complete only if no contact passes the axis
    const double cut = 2 * dmax / 2 + s.run.skin;  // 2 r_max + skin, in d
    if (g.shaft_radius < cut)
      throw Error(
          "a periodic wedge (geometry.wedge_blades < geometry.blades) needs geometry.shaft_radius "
          ">= " +
          fmt("%g", cut) + " d (2 r_max + skin) so that no contact reaches across the axis");
  }
}

double blade_top(const Scene& s) { return 8.0 * s.geometry.height * s.particles.d_mean; }

void add_vane_walls(Engine& e, const Scene& s, double omega) {
  const auto& g = s.geometry;
  const double d = s.particles.d_mean, mu = s.material.wall_friction;
  auto add = [&](Wall w, bool vane) {
    w.friction = mu;
    w.vane = vane;
    if (vane) w.omega = omega;
    e.add_wall(w);
  };
  add(Wall::plane("bottom", 0, 0, 0, 0, 0, 1), false);
  add(Wall::cylinder("outer", g.Ro * d, true), false);
  if (g.shaft_radius > 0) add(Wall::cylinder("shaft", g.shaft_radius * d, false), true);
  for (const Wall& b : vane_blades(s)) add(b, true);
}

void add_vane_wedge(Engine& e, const Scene& s, double omega, double r_max) {
  const auto& g = s.geometry;
  if (g.wedge_blades >= g.blades) return;  // full cell: no seams
  const double cutoff = 2 * r_max + s.run.skin * s.particles.d_mean;
  e.set_ghost_layer(std::make_unique<WedgeGhosts>(g.blades / g.wedge_blades, omega, 0.0, cutoff));
}

void place_vane_init(InitState& in, const Scene& s, double angle) {
  const auto& g = s.geometry;
  const double d = s.particles.d_mean;
  if (angle != 0) {
    const double c = std::cos(-angle), sn = std::sin(-angle);
    auto rot = [&](std::vector<double>& x, std::vector<double>& y) {
      for (size_t i = 0; i < x.size(); ++i) {
        const double a = c * x[i] - sn * y[i], b = sn * x[i] + c * y[i];
        x[i] = a;
        y[i] = b;
      }
    };
    rot(in.x, in.y);
    rot(in.vx, in.vy);
    rot(in.wx, in.wy);
  }
  // every centre inside the cell: above the bottom, between shaft and outer wall, not deep
  // inside a blade (an overlap beyond 10 % of the radius would stop the run anyway)
  const std::vector<Wall> blades = vane_blades(s);
  for (size_t i = 0; i < in.size(); ++i) {
    const double rho = std::hypot(in.x[i], in.y[i]), r = in.radius[i], tol = 0.1 * r;
    std::string why;
    if (in.z[i] < r - tol)
      why = "below the bottom";
    else if (rho > g.Ro * d - r + tol)
      why = "outside the outer wall (r = " + fmt("%.4g", rho / d) + " d)";
    else if (rho < g.shaft_radius * d + r - tol)
      why = "inside the shaft";
    else
      for (const auto& b : blades) {
        const double th = b.theta0;
        const WallHit h =
            wall_query(b, WallPose{std::cos(th), std::sin(th), 0}, in.x[i], in.y[i], in.z[i]);
        if (h.D < r - tol) {
          why = "inside a blade";
          break;
        }
      }
    if (!why.empty())
      throw Error("particle " + std::to_string(i) + " of the initial state lies " + why +
                  " of the vane cell of the scene (a packing of another cell?)");
  }
}

void vane_attrs(SampleAttrs& a, const Scene& s, double speed) {
  const double d = s.particles.d_mean;
  a.speed = speed;
  a.omega = omega_from_speed(s, speed);
  a.Ri = s.geometry.Ri * d;
  a.Ro = s.geometry.Ro * d;
  a.blades = s.geometry.blades;
  a.wedge_angle = wedge_angle(s);
}

double bulk_packing_fraction(const Particles& p, const Scene& s, double z0, double z1) {
  const double d = s.particles.d_mean;
  const double r0 = (s.geometry.Ri + 2) * d, r1 = (s.geometry.Ro - 2) * d;
  if (!(r1 > r0) || !(z1 > z0)) return 0;
  double v = 0;
  for (size_t i = 0; i < p.n_real; ++i) {
    const double rho = std::hypot(p.x[i], p.y[i]);
    if (rho >= r0 && rho < r1 && p.z[i] >= z0 && p.z[i] < z1)
      v += 4.0 / 3.0 * kPi * std::pow(p.radius[i], 3);
  }
  return v / (0.5 * wedge_angle(s) * (r1 * r1 - r0 * r0) * (z1 - z0));
}

namespace {

// Loose polar lattice in the wedge [0, alpha): rings of radial spacing sp, sites on a ring
// at angular steps whose chord is >= sp (periodic across the seams), layers sp apart; odd
// layers use rings offset by sp/2 and sites offset by half a step, so that no sphere lands
// on the one below it (stacked columns are metastable); sites closer than sp/2 to a blade are
// skipped. Random lateral jitter and small random velocities break the remaining symmetry.
// Filled layer by layer until n sites.
InitState fill_lattice(const Scene& s, long n) {
  const auto& g = s.geometry;
  const double d = s.particles.d_mean, p = s.particles.polydispersity;
  const double dmax = d * (1 + p), sp = 1.1 * dmax, alpha = wedge_angle(s);
  const double Rs = g.shaft_radius * d, Ro = g.Ro * d;
  const std::vector<Wall> blades = vane_blades(s);
  std::vector<double> sx[2], sy[2];
  for (int parity = 0; parity < 2; ++parity)
    for (double rho = Rs + (0.5 + 0.5 * parity) * sp; rho <= Ro - 0.5 * sp; rho += sp) {
      const double step = 2 * std::asin(std::min(1.0, sp / (2 * rho)));
      const long m = static_cast<long>(std::floor(alpha / step));
      if (m < 1) continue;
      for (long q = 0; q < m; ++q) {
        const double th = alpha * (q + 0.5 + 0.5 * parity) / m, x = rho * std::cos(th),
                     y = rho * std::sin(th);
        bool free = true;
        for (const auto& b : blades) {
          const WallHit h =
              wall_query(b, WallPose{std::cos(b.theta0), std::sin(b.theta0), 0}, x, y, 0.5 * sp);
          if (h.D < 0.5 * sp) {
            free = false;
            break;
          }
        }
        if (free) {
          sx[parity].push_back(x);
          sy[parity].push_back(y);
        }
      }
    }
  if (sx[0].empty() || sx[1].empty())
    throw Error("the vane cell has no room for a particle (check geometry)");
  Rng rng(static_cast<uint64_t>(s.run.seed));
  InitState in;
  const double jit = 0.04 * dmax, v0 = 0.1 * std::sqrt(s.run.gravity * d);
  long layer = 0;
  size_t site = 0;
  for (long k = 0; k < n; ++k) {
    const int par = layer % 2;
    in.x.push_back(sx[par][site] + jit * (2 * rng.uniform() - 1));
    in.y.push_back(sy[par][site] + jit * (2 * rng.uniform() - 1));
    in.z.push_back(0.5 * sp + layer * sp + jit * (2 * rng.uniform() - 1));
    in.radius.push_back(0.5 * d * (1 - p + 2 * p * rng.uniform()));
    for (auto* v : {&in.vx, &in.vy, &in.vz}) v->push_back(v0 * (2 * rng.uniform() - 1));
    for (auto* v : {&in.wx, &in.wy, &in.wz}) v->push_back(0.0);
    if (++site == sx[par].size()) {
      site = 0;
      ++layer;
    }
  }
  if (in.z.back() + dmax > blade_top(s))
    throw Error("internal: pack lattice higher than the blades");
  return in;
}

InitState state_of(const Engine& e, double zcut) {
  const Particles& P = e.particles();
  // keep id order: the rows are sorted spatially, the ids are the stable order
  std::vector<size_t> row(P.n_real);
  for (size_t i = 0; i < P.n_real; ++i) row[P.id[i]] = i;
  InitState in;
  for (size_t k = 0; k < P.n_real; ++k) {
    const size_t i = row[k];
    if (P.z[i] > zcut) continue;
    in.x.push_back(P.x[i]);
    in.y.push_back(P.y[i]);
    in.z.push_back(P.z[i]);
    in.vx.push_back(P.vx[i]);
    in.vy.push_back(P.vy[i]);
    in.vz.push_back(P.vz[i]);
    in.wx.push_back(P.wx[i]);
    in.wy.push_back(P.wy[i]);
    in.wz.push_back(P.wz[i]);
    in.radius.push_back(P.radius[i]);
  }
  return in;
}

}  // namespace

void pack_vane(const Scene& s, const std::string& scene_toml, const PackOptions& o) {
  if (!(s.run.gravity > 0)) throw Error("simulate pack needs run.gravity > 0 to settle a bed");
  const auto& g = s.geometry;
  const double d = s.particles.d_mean, p = s.particles.polydispersity, H = g.height * d;
  const double alpha = wedge_angle(s);
  // particles for a settled bed of about 1.35 H at a solid fraction of 0.59 (minus blades)
  const double vcell = 0.5 * alpha * (g.Ro * g.Ro - g.shaft_radius * g.shaft_radius) -
                       g.wedge_blades * (g.Ri - g.shaft_radius) * g.blade_thickness;  // / d^2
  const double vmean = kPi / 6 * (1 + p * p);                                         // / d^3
  const long n_fill = static_cast<long>(std::ceil(0.59 * vcell * 1.35 * g.height / vmean));
  InitState init = fill_lattice(s, n_fill);
  const double omega = omega_from_speed(s, kPackSpeed);
  Progress prog(o.quiet);
  std::vector<MonitorRow> mon;
  bool warned = false;
  long steps = 0;

  // settle: kinetic energy below settle_ke * M g d plus the kinetic energy of rigid rotation
  // with the vane of the particles inside the blade radius (the slow turning never stops),
  // after at least t_min
  auto settle_phase = [&](Engine& e, double t_min, const char* phase) {
    SettleSpec spec;
    spec.t_min = t_min;
    spec.phase = phase;
    spec.row = [&](const MonitorRow& m) { mon.push_back(m); };
    spec.extra_tolerance = [&](const Engine& en) {
      const Particles& P = en.particles();
      double krot = 0;
      for (size_t i = 0; i < P.n_real; ++i) {
        const double rho = std::hypot(P.x[i], P.y[i]);
        if (rho < g.Ri * d) krot += 0.5 * P.mass[i] * omega * omega * rho * rho;
      }
      return krot;
    };
    settle(e, s, o, spec, prog, &steps, &warned);
  };

  // 1. pour from the lattice, settle with the vane turning slowly
  auto e = make_engine(s, init, kPackSpeed);
  e->setup();
  double ztop = 0;
  for (double z : init.z) ztop = std::max(ztop, z);
  settle_phase(*e, std::sqrt(2 * ztop / s.run.gravity), "pour");
  const size_t n_poured = e->particles().n_real;
  const double bed_poured = bed_height(e->particles());
  if (bed_poured < H)
    throw Error("pack: the settled bed (" + fmt("%.3g", bed_poured / d) +
                " d) is lower than geometry.height = " + fmt("%g", g.height) +
                " d (internal: fill too small)");
  // 2. cut: delete the particles whose centre lies above H. The clock of the file starts at
  //    the cut (the pour has negative monitor times): the kept state, taken at vane angle
  //    omega t_cut, is turned back to the pose of t = 0 and settles again from there, so
  //    the snapshot's vane angle is omega times its time, as in every particle file.
  InitState cut = state_of(*e, H);
  const double t_cut = e->time();
  for (auto& m : mon) m.time -= t_cut;
  cut.vane_angle = omega * t_cut;
  e = make_engine(s, cut, kPackSpeed);
  e->setup();
  settle_phase(*e, 0.01, "after cut");
  e->record_next();
  e->step(1);
  ++steps;
  check_stability(*e, s, &warned);
  mon.push_back(monitor_row(*e));
  const Particles& P = e->particles();
  const double bed = bed_height(P);
  const double zlo = 2 * d, zhi = bed - 2 * d;  // away from the bottom layering and the surface
  const double phi = bulk_packing_fraction(P, s, zlo, zhi);
  double vol = 0;
  for (size_t i = 0; i < P.n_real; ++i) vol += 4.0 / 3.0 * kPi * std::pow(P.radius[i], 3);
  const double phi_mean = vol / (bed * vcell * d * d);
  const double wall = prog.elapsed();
  if (!o.quiet)
    std::fprintf(stderr,
                 "simulate: packed %zu particles (%zu poured, %zu cut) in %.3g s simulated (%ld "
                 "steps, %.1f s): "
                 "bed height %.4g m = %.2f d, bulk packing fraction %.3f (r in [Ri+2d, Ro-2d], z "
                 "in [%.3g, %.3g] d), "
                 "mean %.3f\n",
                 P.n_real, n_poured, n_poured - P.n_real, e->time(), steps, wall, bed, bed / d, phi,
                 zlo / d, zhi / d, phi_mean);
  SampleAttrs a;
  a.kind = g.kind;
  vane_attrs(a, s, kPackSpeed);
  a.d_mean = d;
  a.rho_p = s.particles.density;
  a.gravity = s.run.gravity;
  a.dt = e->dt();
  AtomicOutput out(o.out);
  auto writer = std::make_unique<SampleWriter>(out.tmp_path(), scene_toml, *e, a);
  for (const auto& m : mon) writer->monitor(m);
  writer->snapshot(*e);
  writer->finish(bed, {{"steps", double(steps)},
                       {"packing_fraction", phi},
                       {"packing_fraction_mean", phi_mean},
                       {"packing_zmin", zlo},
                       {"packing_zmax", zhi},
                       {"n_poured", double(n_poured)},
                       {"wall_seconds", wall}});
  writer.reset();
  out.commit();
}

}  // namespace vc::sim
