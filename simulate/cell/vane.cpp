#include "simulate/cell/vane.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "atomic.hpp"
#include "error.hpp"
#include "format.hpp"
#include "simulate/cell/rng.hpp"
#include "simulate/cell/scene_engine.hpp"
#include "simulate/engine/wedge.hpp"
#include "simulate/run/guards.hpp"

namespace vc::sim {

namespace {

double r_max_of(const Scene& s) {
  return 0.5 * s.particles.d_mean * (1 + s.particles.polydispersity);
}

// Blade k's offset from the seam as a fraction of the blade spacing (1/2: midway, vane.hpp).
double blade_fraction(const Scene& s) { return s.geometry.blade_phase * s.geometry.blades / 360.0; }
// Blade k of the wedge at t = 0 (seam beta0 = 0), see vane.hpp.
double blade_angle(const Scene& s, int k) {
  return wedge_angle(s) * (k + blade_fraction(s)) / s.geometry.wedge_blades;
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
  // (without a shaft they meet at the axis, as the plates of a cross-shaped vane do)
  if (g.shaft_radius > 0 && g.blade_thickness / 2 >= g.shaft_radius * std::sin(kPi / g.blades))
    throw Error("geometry.blade_thickness = " + fmt("%g", g.blade_thickness) +
                " d: neighbouring blades overlap at the shaft (enlarge geometry.shaft_radius)");
  if (g.wedge_blades < g.blades && std::fabs(blade_fraction(s) - 0.5) > 1e-9)
    throw Error("geometry.blade_phase = " + fmt("%g", g.blade_phase) +
                " degrees: a periodic wedge (geometry.wedge_blades < geometry.blades) has its "
                "blades midway between its seams, blade_phase = 180 / blades = " +
                fmt("%g", 180.0 / g.blades) +
                " degrees; another phase needs the whole cell (wedge_blades = blades)");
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

int wedge_period(const Scene& s) {
  const auto& g = s.geometry;
  return g.wedge_blades < g.blades ? g.blades / g.wedge_blades : 1;
}

void add_vane_wedge(Engine& e, const Scene& s, double omega, double r_max) {
  const int period = wedge_period(s);
  if (period == 1) return;  // full cell: no seams
  const double cutoff = 2 * r_max + s.run.skin * s.particles.d_mean;
  e.set_ghost_layer(std::make_unique<WedgeGhosts>(period, omega, 0.0, cutoff));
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
    // the wall the particle is deepest in (-3 bottom, -2 outer cylinder, -1 shaft, k >= 0
    // blade k) and D, its centre to that wall's surface (< r: overlap)
    int wall = 0;
    double D = r;
    auto consider = [&](int w, double dist) {
      if (dist < D) {
        wall = w;
        D = dist;
      }
    };
    consider(-3, in.z[i]);
    consider(-2, g.Ro * d - rho);
    if (g.shaft_radius > 0) consider(-1, rho - g.shaft_radius * d);
    for (size_t k = 0; k < blades.size(); ++k) {
      const double th = blades[k].theta0;
      consider(static_cast<int>(k), wall_query(blades[k], WallPose{std::cos(th), std::sin(th), 0},
                                               in.x[i], in.y[i], in.z[i])
                                        .D);
    }
    if (!(D < r - tol)) continue;
    const std::string who =
        in.id.empty() ? "particle " + std::to_string(i) + " (row " + std::to_string(i) + ")"
                      : "particle id " + std::to_string(in.id[i]);
    const std::string name = wall == -3   ? "the bottom"
                             : wall == -2 ? "the outer cylinder"
                             : wall == -1 ? "the shaft"
                                          : "blade " + std::to_string(wall);
    // what to check: the state's origin, the outer wall, or where the vane stands
    const std::string check =
        wall == -3 ? "the state's z origin (the bottom is z = 0)"
        : wall == -2
            ? "geometry.Ro (" + fmt("%g", g.Ro) + " d) and particles.d_mean"
            : "geometry.blade_phase (" + fmt("%g", g.blade_phase) + " degrees: blade k at " +
                  fmt("%g", g.blade_phase) + " + " + fmt("%g", 360.0 / g.blades) +
                  " k), geometry.blade_thickness (" + fmt("%g", g.blade_thickness) +
                  " d), geometry.shaft_radius (" + fmt("%g", g.shaft_radius) +
                  " d; 0: no shaft), and --speed and --dt (the vane has turned by " +
                  fmt("%.4g", angle * 180 / kPi) + " degrees at the state's time)";
    throw Error(who + " of the initial state lies inside " + name + " of the vane cell by " +
                fmt("%.3g", (r - D) / r) + " radii (centre at r = " + fmt("%.4g", rho / d) +
                " d, theta = " + fmt("%.4g", std::atan2(in.y[i], in.x[i]) * 180 / kPi) +
                " degrees, z = " + fmt("%.4g", in.z[i] / d) +
                " d at the vane's pose of t = 0): " + "a state of another cell? check " + check);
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

// True when a sphere of radius `clear` centred at (x, y) misses every blade at the pose of
// t = 0 (the fills skip sites closer than that to a blade).
bool clear_of_blades(const std::vector<Wall>& blades, double x, double y, double clear) {
  for (const auto& b : blades) {
    const WallHit h =
        wall_query(b, WallPose{std::cos(b.theta0), std::sin(b.theta0), 0}, x, y, clear);
    if (h.D < clear) return false;
  }
  return true;
}

// One particle of a fill at site (x, y, z): jitter of +-jit on each coordinate, a diameter
// uniform in d (1 -+ p), a small random velocity of +-v0 per component, no spin (the random
// draws in this order, so a seed gives the same fill).
void add_fill_particle(InitState& in, Rng& rng, double x, double y, double z, double jit, double d,
                       double p, double v0) {
  in.x.push_back(x + jit * (2 * rng.uniform() - 1));
  in.y.push_back(y + jit * (2 * rng.uniform() - 1));
  in.z.push_back(z + jit * (2 * rng.uniform() - 1));
  in.radius.push_back(0.5 * d * (1 - p + 2 * p * rng.uniform()));
  for (auto* v : {&in.vx, &in.vy, &in.vz}) v->push_back(v0 * (2 * rng.uniform() - 1));
  for (auto* v : {&in.wx, &in.wy, &in.wz}) v->push_back(0.0);
}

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
        if (clear_of_blades(blades, x, y, 0.5 * sp)) {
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
    add_fill_particle(in, rng, sx[par][site], sy[par][site], 0.5 * sp + layer * sp, jit, d, p, v0);
    if (++site == sx[par].size()) {
      site = 0;
      ++layer;
    }
  }
  if (in.z.back() + dmax > blade_top(s))
    throw Error("internal: pack lattice higher than the blades");
  return in;
}

// Dense fill (pack.fill = "fcc"): a face-centred cubic lattice of nearest-neighbour distance
// sp = 1.06 d_max, stacked as (001) planes (square lattice of spacing sp, every other plane
// shifted by (sp/2, sp/2), planes sp/sqrt(2) apart: each site sits in a hollow of the plane
// below), cut to the cell: sites inside the annulus and at least sp/2 from the walls and
// blades, with polar angle in [0, alpha). Across a seam of the periodic wedge the lattice does
// not continue, so a site within sp of a seam is dropped when it comes closer than sp to the
// rotated image of a kept site (only sites near a seam can: any other site's image lies more
// than sp outside the wedge). Solid fraction ~0.37 at polydispersity 0.2 against ~0.24 of the
// polar lattice: the top of the fill falls about a third as far and lands at ~0.6 of the
// speed. Sites are used bottom plane first; jitter and small random velocities as in the polar
// fill break the symmetry.
InitState fill_fcc(const Scene& s, long n) {
  const auto& g = s.geometry;
  const double d = s.particles.d_mean, p = s.particles.polydispersity;
  const double dmax = d * (1 + p), sp = 1.06 * dmax, dz = sp / std::sqrt(2.0);
  const double alpha = wedge_angle(s), Rs = g.shaft_radius * d, Ro = g.Ro * d;
  const bool wedge = g.wedge_blades < g.blades;
  const std::vector<Wall> blades = vane_blades(s);
  // distance of (x, y) to the seam at polar angle a (the half-line from the axis)
  auto seam_distance = [](double x, double y, double a) {
    const double ca = std::cos(a), sa = std::sin(a), along = x * ca + y * sa;
    return along > 0 ? std::fabs(-x * sa + y * ca) : std::hypot(x, y);
  };
  // the in-plane sites of an even and an odd plane, ordered by angle then radius (the seam
  // test below needs the kept near-seam sites of one plane before the next)
  std::vector<double> px[2], py[2];
  std::vector<char> near[2];
  const long m = static_cast<long>(std::ceil(Ro / sp)) + 1;
  for (int par = 0; par < 2; ++par)
    for (long i = -m; i <= m; ++i)
      for (long j = -m; j <= m; ++j) {
        const double x = (i + 0.5 * par) * sp, y = (j + 0.5 * par) * sp, rho = std::hypot(x, y);
        if (rho < Rs + 0.5 * sp || rho > Ro - 0.5 * sp) continue;
        double th = std::atan2(y, x);
        if (th < 0) th += 2 * kPi;
        if (wedge && th >= alpha) continue;
        if (!clear_of_blades(blades, x, y, 0.5 * sp)) continue;
        px[par].push_back(x);
        py[par].push_back(y);
        near[par].push_back(wedge &&
                            (seam_distance(x, y, 0) < sp || seam_distance(x, y, alpha) < sp));
      }
  if (px[0].empty() || px[1].empty())
    throw Error("the vane cell has no room for a particle (check geometry)");
  Rng rng(static_cast<uint64_t>(s.run.seed));
  const double jit = 0.02 * dmax, v0 = 0.1 * std::sqrt(s.run.gravity * d);
  const double ca = std::cos(alpha), sa = std::sin(alpha);
  InitState in;
  // kept near-seam sites of the previous and the current plane (x, y, z)
  std::vector<std::array<double, 3>> prev, cur;
  for (long layer = 0; static_cast<long>(in.size()) < n; ++layer) {
    const int par = layer % 2;
    const double z = 0.5 * sp + layer * dz;
    prev.swap(cur);
    cur.clear();
    for (size_t k = 0; k < px[par].size() && static_cast<long>(in.size()) < n; ++k) {
      const double x = px[par][k], y = py[par][k];
      if (near[par][k]) {
        bool ok = true;
        for (int sgn = -1; sgn <= 1 && ok; sgn += 2) {
          // the image of this site in the neighbouring copy of the wedge
          const double ix = ca * x - sgn * sa * y, iy = sgn * sa * x + ca * y;
          for (const auto* list : {&prev, &cur})
            for (const auto& q : *list)
              if (std::pow(ix - q[0], 2) + std::pow(iy - q[1], 2) + std::pow(z - q[2], 2) <
                  sp * sp) {
                ok = false;
                break;
              }
        }
        if (!ok) continue;
        cur.push_back({x, y, z});
      }
      add_fill_particle(in, rng, x, y, z, jit, d, p, v0);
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

namespace {
constexpr double kFreeRelax = 0.03;  // s
}

void pack_vane(const Scene& s, const std::string& scene_toml, const PackOptions& o) {
  if (!(s.run.gravity > 0)) throw Error("simulate pack needs run.gravity > 0 to settle a bed");
  const auto& g = s.geometry;
  const double d = s.particles.d_mean, p = s.particles.polydispersity, H = g.height * d;
  const double alpha = wedge_angle(s);
  // particles for a settled bed of about 1.35 H (fcc: 1.2 H) at a solid fraction of 0.59
  // (minus blades)
  const double vcell = 0.5 * alpha * (g.Ro * g.Ro - g.shaft_radius * g.shaft_radius) -
                       g.wedge_blades * (g.Ri - g.shaft_radius) * g.blade_thickness;  // / d^2
  const double vmean = kPi / 6 * (1 + p * p);                                         // / d^3
  const bool fcc = s.pack.fill == "fcc";
  const double over = fcc ? 1.2 : 1.35;
  const long n_fill = static_cast<long>(std::ceil(0.59 * vcell * over * g.height / vmean));
  InitState init = fcc ? fill_fcc(s, n_fill) : fill_lattice(s, n_fill);
  const double omega = omega_from_speed(s, kPackSpeed);
  Progress prog(o.quiet);
  std::vector<MonitorRow> mon;
  bool warned = false;
  long steps = 0;

  // settle: kinetic energy below settle_ke * M g d plus the kinetic energy of rigid rotation
  // with the vane of the particles inside the blade radius (the slow turning never stops),
  // after at least t_min
  std::vector<std::pair<std::string, double>> phase_steps;  // steps of each phase (attributes)
  auto settle_phase = [&](Engine& e, const Scene& sc, double t_min, const char* phase,
                          double damping = 0) {
    SettleSpec spec;
    spec.t_min = t_min;
    spec.phase = phase;
    spec.damping = damping;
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
    const long before = steps;
    settle(e, sc, o, spec, prog, &steps, &warned);
    phase_steps.emplace_back(std::string("steps_") + phase, double(steps - before));
  };

  // A new engine continues from the state of e (particles above zcut deleted) with the
  // physics of scene sc. The kept state, taken at vane angle omega t, is turned back to the
  // pose of t = 0 and continues from there, so the clock of the file starts at the last
  // restart (earlier phases have negative monitor times) and the snapshot's vane angle is
  // omega times its time, as in every particle file. Contact springs start afresh.
  std::unique_ptr<Engine> e;
  auto restart = [&](const Scene& sc, double zcut) {
    InitState st = state_of(*e, zcut);
    const double t = e->time();
    for (auto& m : mon) m.time -= t;
    st.vane_angle = omega * t;
    e = make_engine(sc, st, kPackSpeed);
    e->setup();
  };

  // 1. pour from the lattice, settle with the vane turning slowly. With pack.soften = F > 1
  //    the pour runs on a material F times softer: the Hertz collision time, and with it the
  //    time step, grows as F^(2/5) while the fall, the collapse and the creep of the bed take the
  //    same simulated time, so the pour costs F^(2/5) times fewer steps. The peak overlap of an
  //    impact grows as F^(2/5) and a static overlap as F^(2/3) (at the bottom of a bed of
  //    height H about (rho g H / Y*)^(2/3) d), so F is bounded by the overlap guard; the drag
  //    pack.damping = gamma, on from the start, caps the fall at the terminal speed g / gamma
  //    (0.33 m/s at 30 s-1, where the real material's impact overlap is 2 % of a radius) and
  //    damps the long, weakly damped vertical modes of a deep bed; creep at mm/s is hardly
  //    slowed (gamma v << g).
  const double F = s.pack.soften;
  Scene pour = s;
  pour.material.young = s.material.young / F;
  // the time step follows the Rayleigh time (x F^(1/2)), a collision lasts F^(2/5) longer:
  // keep the real material's steps per collision
  pour.run.dt_fraction = s.run.dt_fraction * std::pow(F, -0.1);
  e = make_engine(pour, init, kPackSpeed);
  e->setup();
  double ztop = 0;
  for (double z : init.z) ztop = std::max(ztop, z);
  const double t_fall = std::sqrt(2 * ztop / s.run.gravity), damping = s.pack.damping;
  settle_phase(*e, pour, t_fall, "pour", damping);
  const double dt_pour = e->dt();
  if (F > 1) {
    // 1b. the real material from the soft bed: the stored elastic energy (F^(2/3) times
    //     that of the stiff bed at the same load) is released as the contacts stiffen and
    //     dissipated by the real restitution; the bed rises by the difference of the
    //     overlaps, which is why it is relaxed before the cut.
    restart(s, std::numeric_limits<double>::infinity());
    settle_phase(*e, s, 0.01, "stiffen", s.pack.quench);
  }
  const size_t n_poured = e->particles().n_real;
  const double bed_poured = bed_height(e->particles());
  if (bed_poured < H)
    throw Error("pack: the settled bed (" + fmt("%.3g", bed_poured / d) +
                " d) is lower than geometry.height = " + fmt("%g", g.height) +
                " d (internal: fill too small)");
  // 2. cut: delete the particles whose centre lies above H, settle again. The overburden
  //    removed, the bed expands elastically and rings; the structure is made, so a strong
  //    drag (pack.quench, as in the stiffening) only takes the elastic energy out
  restart(s, H);
  settle_phase(*e, s, 0.01, "after_cut", s.pack.quench);
  // 3. with a drag, the bed must also be at rest under the real dynamics alone: relaxed
  //    without it for at least kFreeRelax (about one period of the lowest vertical mode of
  //    the paper's 38 d bed, estimated at ~30 ms) until the same criterion holds
  if (damping > 0 || s.pack.quench > 0) settle_phase(*e, s, kFreeRelax, "without_drag");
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
  std::vector<std::pair<std::string, double>> extra{
      {"steps", double(steps)}, {"packing_fraction", phi}, {"packing_fraction_mean", phi_mean},
      {"packing_zmin", zlo},    {"packing_zmax", zhi},     {"n_poured", double(n_poured)},
      {"dt_pour", dt_pour},     {"wall_seconds", wall}};
  extra.insert(extra.end(), phase_steps.begin(), phase_steps.end());
  writer->finish(bed, extra);
  writer.reset();
  out.commit();
}

}  // namespace vc::sim
