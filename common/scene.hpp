// The scene: one plain parameter struct, the single source of truth for a simulation's
// physics (docs/DESIGN.md §3). It is read from a TOML file by CLI11, every key is
// also a command-line option (--geometry.Ri 30), and the resolved scene is stored in every
// output file as provenance. Lengths of the cell are in units of the mean diameter d; all
// other values are SI.
#pragma once
#include <cmath>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace vc {

struct GeometryParams {
  std::string kind = "vane";     // vane | box | shear | chute | none
  double Ri = 27.5;              // blade tip radius / d
  double Ro = 57.5;              // outer wall radius / d
  double height = 38.0;          // bed height after cutting / d
  double Hm = 25.0;              // reference depth / d (Eq. 2 and Pm)
  int blades = 6;                // number of vane blades
  double blade_thickness = 1.0;  // / d
  double shaft_radius = 2.0;     // / d (0: no shaft)
  // angle of blade 0 at t = 0 / degrees; blade k at blade_phase + 360 k / blades. The default
  // puts the 6 blades midway between the seams of any periodic wedge (30 + 60 k).
  double blade_phase = 30.0;
  int wedge_blades = 6;  // blades in the simulated wedge (= blades: full cell)
  // kind = box: walls at 0 and at these / d; kind = shear: the periodic box's lengths / d;
  // kind = chute: its periodic lengths x, y and the height of its pour / d
  std::vector<double> box{20.0, 20.0, 40.0};
};

struct ParticleParams {
  double d_mean = 1.0e-3;       // m
  double polydispersity = 0.2;  // diameters uniform in d_mean*(1 -+ this)
  double density = 2400.0;      // kg/m3
  long count = 0;               // kind = box: particles to pour (0: fill by volume)
};

struct MaterialParams {
  double young = 2.0e7;        // Pa
  double poisson = 0.22;       // -
  double restitution = 0.8;    // normal coefficient of restitution, (0, 1]
  double friction = 0.2;       // particle-particle sliding friction
  double wall_friction = 0.2;  // particle-wall sliding friction
  // the contact law, composed of parts (simulate/contact/contact.hpp)
  std::string normal = "hertz";        // hertz | hooke
  std::string tangential = "mindlin";  // mindlin | none
  std::string rolling = "none";        // none | epsd
  double rolling_friction = 0.0;       // mu_r of epsd: torque mu_r R* Fn (dimensionless)
  double hooke_kn = 0.0;               // hooke stiffness / N m-1 (0: from hooke_velocity)
  double hooke_velocity = 0.1;         // m/s: impact speed at which hooke's peak overlap is Hertz's
  std::string cohesion = "none";       // none | sjkr
  double cohesion_energy_density = 0;  // k_c of sjkr / J m-3: attraction k_c times the contact area
};

struct RunParams {
  double gravity = 9.81;     // m/s2 along -z; 0 switches gravity off
  double dt_fraction = 0.2;  // of the law's time scale (hertz: Rayleigh time of the smallest
                             // particle; hooke: its collision time of two smallest spheres)
  double skin = 0.2;         // Verlet skin / d
  long seed = 1;             // random seed (packing, generated velocities)
  int threads = 0;           // OpenMP threads, 0: all cores
};

/// Settings of the pipeline that belong to a scene (which speeds the Makefile runs).
struct PipelineParams {
  std::vector<double> speeds{0.005};  // dimensionless vane speeds V (Eq. 2)
  // make campaign: the fastest speed whose steady state a slower one may start from (0: any).
  // Above it the bed is dilated by the flow and compacts too slowly for a warm start to shed.
  double warm_from = 0;
};

/// Analysis defaults of a scene, read by average and fit from the provenance of their input
/// (command-line options of those tools override them).
struct AnalysisParams {
  double zmin = 10.0;                            // Hmin / d: bins below it are excluded
  double bin = 2.0;                              // averaging bin size / d
  std::vector<double> depths{20.0, 25.0, 30.0};  // depths below the free surface for fits / d
  double strain_min = 10.0;                      // accumulated strain for a valid bin
  // rows solve_profile averages T(r) over: heights zmin..zmax above the bottom / d; both < 0:
  // the row at depth Hm
  double profile_zmin = -1.0, profile_zmax = -1.0;
};

/// How `simulate pack` builds the bed of a scene (docs/DESIGN.md §5 "Pack").
struct PackParams {
  // The pour runs with Young's modulus / soften (time step x soften^0.4 for Hertz); the bed is
  // then relaxed with the real material before it is cut. 1: pour with the real material.
  double soften = 1.0;
  // the fill the pour starts from: "polar" (loose polar lattice, solid fraction ~0.24, to
  // 1.35 x height) | "fcc" (face-centred cubic lattice cut to the cell, ~0.37, to 1.2 x
  // height: a third of the fall and fewer particles to cut)
  std::string fill = "polar";
  // background drag / s-1 during the pour (caps the fall at g / damping, damps the bed's
  // slow vertical modes); the bed relaxes without any drag before it is written. 0: none
  double damping = 0.0;
  // background drag / s-1 while the stiffened bed and the cut bed come to rest (their
  // structure is made: the drag only takes out the released elastic energy); 0: none
  double quench = 0.0;
};

/// Simple shear of a periodic box (geometry.kind = shear, Lees-Edwards boundaries): flow along
/// x, gradient along y, volume-controlled.
struct ShearParams {
  double phi = 0.55;        // solid fraction `simulate pack` makes
  double gamma_dot = 10.0;  // shear rate / s-1
};

/// An inclined chute (geometry.kind = chute): periodic in x and y, a rough base of fixed grains,
/// gravity tilted by `angle` towards +x, a free surface.
struct ChuteParams {
  double angle = 24.0;  // inclination / degrees, in (0, 90)
  double base = 1.5;    // thickness of the base: grains of the pour whose centres lie below / d
};

struct Scene {
  GeometryParams geometry;
  ParticleParams particles;
  MaterialParams material;
  RunParams run;
  PipelineParams pipeline;
  AnalysisParams analysis;
  PackParams pack;
  ShearParams shear;
  ChuteParams chute;
};

/// One visitor over every scene key: section, key, reference to the value, help text with
/// unit. Binding to CLI11 and writing TOML both go through it, so the key list exists once.
template <class S, class F>
void visit_scene(S& s, F&& f) {
  f("geometry", "kind", s.geometry.kind, "vane | box | shear | chute | none");
  f("geometry", "Ri", s.geometry.Ri, "blade tip radius / d");
  f("geometry", "Ro", s.geometry.Ro, "outer wall radius / d");
  f("geometry", "height", s.geometry.height, "bed height after cutting / d");
  f("geometry", "Hm", s.geometry.Hm, "reference depth for V and Pm / d");
  f("geometry", "blades", s.geometry.blades, "number of vane blades");
  f("geometry", "blade_thickness", s.geometry.blade_thickness, "blade thickness / d");
  f("geometry", "shaft_radius", s.geometry.shaft_radius, "vane shaft radius / d (0: no shaft)");
  f("geometry", "blade_phase", s.geometry.blade_phase,
    "angle of blade 0 at t = 0 / degrees (blade k at blade_phase + 360 k / blades)");
  f("geometry", "wedge_blades", s.geometry.wedge_blades, "blades in the periodic wedge");
  f("geometry", "box", s.geometry.box, "box lengths x y z / d (kind = box, shear, chute)");
  f("particles", "d_mean", s.particles.d_mean, "mean diameter / m");
  f("particles", "polydispersity", s.particles.polydispersity,
    "half-width of uniform diameters / d_mean");
  f("particles", "density", s.particles.density, "particle density / kg m-3");
  f("particles", "count", s.particles.count, "particles to pour (kind = box, chute; 0: fill)");
  f("material", "young", s.material.young, "Young's modulus / Pa");
  f("material", "poisson", s.material.poisson, "Poisson ratio");
  f("material", "restitution", s.material.restitution, "normal restitution coefficient");
  f("material", "friction", s.material.friction, "particle-particle sliding friction");
  f("material", "wall_friction", s.material.wall_friction, "particle-wall sliding friction");
  f("material", "normal", s.material.normal, "normal contact law: hertz | hooke");
  f("material", "tangential", s.material.tangential, "tangential contact law: mindlin | none");
  f("material", "rolling", s.material.rolling, "rolling resistance: none | epsd");
  f("material", "rolling_friction", s.material.rolling_friction,
    "rolling friction mu_r of epsd (torque mu_r R* Fn)");
  f("material", "hooke_kn", s.material.hooke_kn,
    "hooke normal stiffness / N m-1 (0: from hooke_velocity)");
  f("material", "hooke_velocity", s.material.hooke_velocity,
    "impact speed at which hooke matches hertz / m s-1");
  f("material", "cohesion", s.material.cohesion, "cohesion: none | sjkr");
  f("material", "cohesion_energy_density", s.material.cohesion_energy_density,
    "k_c of sjkr: attraction k_c times the contact area / J m-3");
  f("run", "gravity", s.run.gravity, "gravity along -z / m s-2");
  f("run", "dt_fraction", s.run.dt_fraction,
    "time step / time scale of the law (hertz: Rayleigh time, hooke: collision time)");
  f("run", "skin", s.run.skin, "Verlet skin / d");
  f("run", "seed", s.run.seed, "random seed");
  f("run", "threads", s.run.threads, "OpenMP threads (0: all cores)");
  f("pipeline", "speeds", s.pipeline.speeds, "vane speeds V run by the Makefile");
  f("pipeline", "warm_from", s.pipeline.warm_from,
    "fastest speed make campaign warm-starts a slower one from (0: any)");
  f("analysis", "zmin", s.analysis.zmin, "lowest height analysed (Hmin) / d");
  f("analysis", "bin", s.analysis.bin, "averaging bin size / d");
  f("analysis", "depths", s.analysis.depths, "depths below the free surface for fits / d");
  f("analysis", "strain_min", s.analysis.strain_min, "accumulated strain for a valid bin");
  f("analysis", "profile_zmin", s.analysis.profile_zmin,
    "lowest row of solve_profile's T(r) / d (< 0: depth Hm)");
  f("analysis", "profile_zmax", s.analysis.profile_zmax,
    "highest row of solve_profile's T(r) / d (< 0: depth Hm)");
  f("pack", "soften", s.pack.soften,
    "pour with young / soften, then relax with the real material (1: real material)");
  f("pack", "fill", s.pack.fill, "fill the pour starts from: polar | fcc");
  f("pack", "damping", s.pack.damping,
    "background drag during the pour / s-1 (bed relaxed without drag at the end; 0: none)");
  f("pack", "quench", s.pack.quench,
    "background drag after stiffening and after the cut / s-1 (then relaxed without; 0: none)");
  f("shear", "phi", s.shear.phi, "solid fraction of the shear box (kind = shear; pack makes it)");
  f("shear", "gamma_dot", s.shear.gamma_dot, "shear rate / s-1 (kind = shear)");
  f("chute", "angle", s.chute.angle, "inclination of the chute / degrees (kind = chute)");
  f("chute", "base", s.chute.base,
    "thickness of the fixed base: poured grains with centres below it / d (kind = chute)");
}

/// Refuses an empty or whitespace-only scene file and one without a [geometry] section
/// (almost always a truncated or wrong file): vc::Error naming the file.
void check_scene_file(const std::string& path);
/// Adds `--scene FILE` (TOML) and one option per scene key ("--geometry.Ri") to a CLI11 app.
/// Unknown keys in the file are an error. Call validate() after parsing.
void add_scene_options(CLI::App& app, Scene& scene, bool scene_required = true);
/// After parsing: refuses a key the scene's cell does not read that the scene file or the
/// command line set (the vane's geometry keys in a shear box; one-line vc::Error).
void check_keys_of_kind(const CLI::App& app, const Scene& scene);

/// Throws vc::Error with a one-line message for an invalid scene (docs/DESIGN.md §10).
void validate(const Scene& scene);

/// The first key of the given sections whose value differs between two scenes, as
/// "section.key = <here> here, <there> there"; empty if none does.
std::string first_difference(const Scene& here, const Scene& there,
                             const std::vector<std::string>& sections);

/// The resolved scene as TOML text (every key, with its section); parse_scene() reads it back.
std::string to_toml(const Scene& scene);
/// Parses TOML text (e.g. the `scene` attribute of a file); unknown keys are an error.
Scene parse_scene(const std::string& toml_text);

// Derived quantities used across tools.
constexpr double kPi = 3.14159265358979323846;
/// Wedge angle in rad (2 pi for the full cell).
inline double wedge_angle(const Scene& s) {
  return 2.0 * kPi * s.geometry.wedge_blades / s.geometry.blades;
}
/// Omega from the dimensionless vane speed V of Eq. 2: V = Omega d sqrt(1/(g Hm)).
inline double omega_from_speed(const Scene& s, double V) {
  const double d = s.particles.d_mean, g = s.run.gravity, Hm = s.geometry.Hm * d;
  return V * std::sqrt(g * Hm) / d;
}
/// Characteristic pressure Pm = 0.6 rho_p g Hm (docs/DESIGN.md §4).
inline double characteristic_pressure(const Scene& s) {
  return 0.6 * s.particles.density * s.run.gravity * s.geometry.Hm * s.particles.d_mean;
}

}  // namespace vc
