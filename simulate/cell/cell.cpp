#include "simulate/cell/cell.hpp"

#include <cmath>

#include "error.hpp"
#include "format.hpp"
#include "simulate/cell/chute.hpp"
#include "simulate/cell/rng.hpp"
#include "simulate/cell/shear.hpp"
#include "simulate/cell/vane.hpp"

namespace vc::sim {

void CellGeometry::same_cell(const Scene&, const Scene&, const std::string&) const {}

void CellGeometry::pack(const Scene&, const std::string&, const PackOptions&) const {
  throw Error(
      std::string("simulate pack supports geometry.kind = box, shear, chute or vane (got ") +
      kind() + ")");
}

namespace {

[[noreturn]] void made_for_another(const std::string& source, const std::string& key,
                                   const std::string& here, const std::string& there) {
  throw Error(source + " was made for another scene: " + key + " = " + there + " there, " + here +
              " here (run simulate pack for this scene)");
}
void differ(const std::string& source, const std::string& key, double here, double there) {
  if (here != there) made_for_another(source, key, fmt("%.10g", here), fmt("%.10g", there));
}

// d split into columns x layers in [zlo, zhi], every part 2 cutoffs wide and high: with the
// least halo (a cell filled to zhi), else with the fewest layers (a bed whose height is not
// known in advance: the box's pour); throws naming what the cell can hold when none works
Decomposition checked(Decomposition d, double zlo, double zhi, bool least_halo) {
  const int K = d.parts;
  d.zlo = zlo;
  d.zhi = zhi;
  // of the splits whose parts are all wide enough, the one with the least halo per part
  int best = 0;
  double least = 0;
  for (int L = 1; L <= K; ++L) {
    if (K % L) continue;
    d.layers = L;
    if (!d.check().empty()) continue;
    const double a = d.halo_surface();
    if (best == 0 || (least_halo && a < least * (1 - 1e-12))) {
      best = L;
      least = a;
    }
  }
  if (best > 0) {
    d.layers = best;
    return d;
  }
  d.layers = 1;
  const std::string why = d.check();
  const int max_layers = std::max(1, static_cast<int>(std::floor((zhi - zlo) / (2 * d.cutoff))));
  throw Error("cannot split the cell between " + std::to_string(K) + " MPI ranks: " + why +
              ", and at most " + std::to_string(max_layers) +
              " layers in z (the rank count must be columns x layers)");
}

// spheres of diameter d at solid fraction phi in a volume
long particles_for(double phi, double volume, double d) {
  if (!(phi > 0 && phi < 0.75)) throw Error("plan: --phi must be in (0, 0.75)");
  return std::lround(phi * volume / (kPi / 6 * d * d * d));
}

// A box of six planes, walls at 0 and at geometry.box (in d) along x, y, z.
class BoxCell final : public CellGeometry {
 public:
  const char* kind() const override { return "box"; }
  void place_initial(InitState& in, const Scene& s) const override {
    const double d = s.particles.d_mean;
    const double L[3] = {s.geometry.box[0] * d, s.geometry.box[1] * d, s.geometry.box[2] * d};
    for (size_t i = 0; i < in.size(); ++i) {
      const double p[3] = {in.x[i], in.y[i], in.z[i]};
      for (int c = 0; c < 3; ++c)
        if (!(p[c] > 0 && p[c] < L[c]))
          throw Error("particle " + std::to_string(i) + " lies outside the box of the scene (" +
                      "geometry.box = " + fmt("%g", s.geometry.box[0]) + " x " +
                      fmt("%g", s.geometry.box[1]) + " x " + fmt("%g", s.geometry.box[2]) + " d)");
    }
  }
  void add_walls(Engine& e, const Scene& s, double, double) const override {
    const double d = s.particles.d_mean;
    const double Lx = s.geometry.box[0] * d, Ly = s.geometry.box[1] * d, Lz = s.geometry.box[2] * d;
    Wall w[6] = {Wall::plane("x0", 0, 0, 0, 1, 0, 0),     Wall::plane("x1", Lx, 0, 0, -1, 0, 0),
                 Wall::plane("y0", 0, 0, 0, 0, 1, 0),     Wall::plane("y1", 0, Ly, 0, 0, -1, 0),
                 Wall::plane("bottom", 0, 0, 0, 0, 0, 1), Wall::plane("top", 0, 0, Lz, 0, 0, -1)};
    for (auto& x : w) {
      x.friction = s.material.wall_friction;
      e.add_wall(x);
    }
  }
  void same_cell(const Scene& here, const Scene& there, const std::string& source) const override {
    same_box(here, there, source);
  }
  void pack(const Scene& s, const std::string& scene_toml, const PackOptions& o) const override {
    pack_box(s, scene_toml, o);
  }
  Decomposition domains(const Scene& s, double, double r_max, int parts) const override {
    Decomposition d;
    d.kind = Decomposition::Kind::Slabs;
    d.parts = parts;
    d.lo = 0;
    d.hi = s.geometry.box[0] * s.particles.d_mean;
    d.cutoff = 2 * r_max + s.run.skin * s.particles.d_mean;
    d.depth = s.geometry.box[1] * s.particles.d_mean;
    // layers only when slabs run out: the bed fills the box's bottom, not its height
    return checked(d, 0, s.geometry.box[2] * s.particles.d_mean, false);
  }
  void fill_uniform(const Scene& s, double phi, uint64_t seed, std::vector<double>& x,
                    std::vector<double>& y, std::vector<double>& z) const override {
    fill_box(s, phi, seed, x, y, z);
  }
};

// The vane cell (vane.hpp): bottom, outer cylinder, shaft and blades turning at Omega, and
// the periodic wedge's ghost layer when wedge_blades < blades.
class VaneCell final : public CellGeometry {
 public:
  const char* kind() const override { return "vane"; }
  void check_scene(const Scene& s) const override { check_vane_scene(s); }
  void place_initial(InitState& in, const Scene& s) const override {
    place_vane_init(in, s, in.vane_angle);
  }
  void add_walls(Engine& e, const Scene& s, double speed, double r_max) const override {
    add_vane_walls(e, s, omega_from_speed(s, speed));
    add_vane_wedge(e, s, omega_from_speed(s, speed), r_max);
  }
  void attrs(SampleAttrs& a, const Scene& s, double speed) const override {
    vane_attrs(a, s, speed);
  }
  void same_cell(const Scene& here, const Scene& there, const std::string& source) const override {
    const auto &g = here.geometry, &h = there.geometry;
    differ(source, "geometry.Ri", g.Ri, h.Ri);
    differ(source, "geometry.Ro", g.Ro, h.Ro);
    differ(source, "geometry.height", g.height, h.height);
    differ(source, "geometry.blades", g.blades, h.blades);
    differ(source, "geometry.blade_thickness", g.blade_thickness, h.blade_thickness);
    differ(source, "geometry.shaft_radius", g.shaft_radius, h.shaft_radius);
    differ(source, "geometry.blade_phase", g.blade_phase, h.blade_phase);
    differ(source, "geometry.wedge_blades", g.wedge_blades, h.wedge_blades);
  }
  void pack(const Scene& s, const std::string& scene_toml, const PackOptions& o) const override {
    pack_vane(s, scene_toml, o);
  }
  bool has_vane() const override { return true; }
  Decomposition domains(const Scene& s, double speed, double r_max, int parts) const override {
    const auto& g = s.geometry;
    const double d_mean = s.particles.d_mean;
    Decomposition d;
    d.kind = Decomposition::Kind::Sectors;
    d.parts = parts;
    // the wedge's seams are the first boundary (WedgeGhosts: beta0 = 0, turning with the vane)
    d.beta0 = 0;
    d.omega = omega_from_speed(s, speed);
    d.period = wedge_period(s);
    d.span = 2 * kPi / d.period;
    d.arc_radius = g.Ri * d_mean;
    d.cutoff = 2 * r_max + s.run.skin * d_mean;
    d.r_in = g.shaft_radius * d_mean;
    d.r_out = g.Ro * d_mean;
    return checked(d, 0, g.height * d_mean, true);  // the bed is cut at the height
  }
  void fill_uniform(const Scene& s, double phi, uint64_t seed, std::vector<double>& x,
                    std::vector<double>& y, std::vector<double>& z) const override {
    // the annulus from the shaft to the outer wall over the bed height, of the wedge or the
    // full circle (blades ignored: 1-2 % of the volume)
    const auto& g = s.geometry;
    const double d = s.particles.d_mean, r0 = g.shaft_radius * d, r1 = g.Ro * d;
    const double span = 2 * kPi / wedge_period(s);
    const long n = particles_for(phi, 0.5 * span * (r1 * r1 - r0 * r0) * g.height * d, d);
    Rng rng(seed);
    for (long k = 0; k < n; ++k) {
      const double r = std::sqrt(r0 * r0 + (r1 * r1 - r0 * r0) * rng.uniform());  // r^2 uniform
      const double a = span * rng.uniform();
      x.push_back(r * std::cos(a));
      y.push_back(r * std::sin(a));
      z.push_back(g.height * d * rng.uniform());
    }
  }
};

// No walls: particles in free space (tests, clusters).
class FreeCell final : public CellGeometry {
 public:
  const char* kind() const override { return "none"; }
};

}  // namespace

Decomposition CellGeometry::domains(const Scene&, double, double, int) const {
  throw Error(std::string("geometry.kind = ") + kind() +
              " cannot be split between MPI ranks (box and vane can); run it on one rank");
}

void CellGeometry::fill_uniform(const Scene&, double, uint64_t, std::vector<double>&,
                                std::vector<double>&, std::vector<double>&) const {
  throw Error(std::string("geometry.kind = ") + kind() + " has no volume to fill (box or vane)");
}

void same_box(const Scene& here, const Scene& there, const std::string& source) {
  for (int c = 0; c < 3; ++c)
    differ(source, "geometry.box", here.geometry.box.at(c), there.geometry.box.at(c));
}

void fill_box(const Scene& s, double phi, uint64_t seed, std::vector<double>& x,
              std::vector<double>& y, std::vector<double>& z) {
  const double d = s.particles.d_mean;
  const double L[3] = {s.geometry.box[0] * d, s.geometry.box[1] * d, s.geometry.box[2] * d};
  const long n = particles_for(phi, L[0] * L[1] * L[2], d);
  Rng rng(seed);
  for (long k = 0; k < n; ++k) {
    x.push_back(L[0] * rng.uniform());
    y.push_back(L[1] * rng.uniform());
    z.push_back(L[2] * rng.uniform());
  }
}

std::unique_ptr<CellGeometry> make_cell(const Scene& s) {
  const std::string& k = s.geometry.kind;
  if (k == "vane") return std::make_unique<VaneCell>();
  if (k == "box") return std::make_unique<BoxCell>();
  if (k == "shear") return std::make_unique<ShearCell>();
  if (k == "chute") return std::make_unique<ChuteCell>();
  if (k == "none") return std::make_unique<FreeCell>();
  throw Error("geometry.kind = '" + k + "' is not a cell (vane | box | shear | chute | none)");
}

void check_init_scene(const Scene& s, const std::string& stored, const std::string& source) {
  if (stored.empty()) return;
  Scene o;
  try {
    o = parse_scene(stored);
  } catch (const std::exception& e) {
    throw Error(source + ": stored scene is unreadable: " + e.what());
  }
  if (s.geometry.kind != o.geometry.kind)
    made_for_another(source, "geometry.kind", s.geometry.kind, o.geometry.kind);
  make_cell(s)->same_cell(s, o, source);
  differ(source, "particles.d_mean", s.particles.d_mean, o.particles.d_mean);
  differ(source, "particles.polydispersity", s.particles.polydispersity,
         o.particles.polydispersity);
}

}  // namespace vc::sim
