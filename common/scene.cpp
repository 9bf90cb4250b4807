#include "scene.hpp"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <type_traits>

#include "error.hpp"

namespace vc {

namespace {

// CLI11 2.1 maps TOML sections to subcommands; our keys are flat options named
// "section.key", so the sections are folded into the names before matching.
class FlatToml : public CLI::ConfigTOML {
 public:
  std::vector<CLI::ConfigItem> from_config(std::istream& in) const override {
    std::vector<CLI::ConfigItem> out;
    for (auto& item : CLI::ConfigTOML::from_config(in)) {
      if (item.name == "++" || item.name == "--") continue;  // section open/close markers
      std::string full;
      for (const auto& p : item.parents) full += p + ".";
      item.name = full + item.name;
      item.parents.clear();
      out.push_back(item);
    }
    return out;
  }
};

template <class T>
std::string toml_value(const T& v) {
  std::ostringstream o;
  o.precision(17);
  if constexpr (std::is_same_v<T, std::string>) {
    o << '"' << v << '"';
  } else if constexpr (std::is_same_v<T, std::vector<double>>) {
    o << '[';
    for (size_t k = 0; k < v.size(); ++k) o << (k ? ", " : "") << v[k];
    o << ']';
  } else {
    o << v;
  }
  return o.str();
}

}  // namespace

void check_scene_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot read the scene file");
  bool content = false, geometry = false;
  for (std::string line; std::getline(in, line);) {
    const auto a = line.find_first_not_of(" \t\r");
    if (a == std::string::npos || line[a] == '#') continue;
    content = true;
    std::string t = line.substr(a);
    const auto h = t.find('#');  // a comment after the header
    if (h != std::string::npos) t = t.substr(0, h);
    while (!t.empty() && (t.back() == ' ' || t.back() == '\t' || t.back() == '\r')) t.pop_back();
    if (t == "[geometry]" || t.rfind("geometry.", 0) == 0) geometry = true;
  }
  if (!content)
    throw Error(path +
                ": the scene file is empty (nothing but whitespace or comments): a truncated or "
                "wrong file?");
  if (!geometry)
    throw Error(path +
                ": the scene file has no [geometry] section: a truncated or wrong file? (every "
                "scene names its cell)");
}

void add_scene_options(CLI::App& app, Scene& scene, bool scene_required) {
  app.config_formatter(std::make_shared<FlatToml>());
  auto* cfg = app.set_config("--scene", "", "scene file (TOML)", scene_required);
  cfg->check(CLI::ExistingFile);
  // an empty scene would run the paper's full cell with every default (a vc::Error thrown
  // here leaves CLI11's parse as one line, exit 1)
  cfg->check(
      [](const std::string& path) {
        check_scene_file(path);
        return std::string();
      },
      "SCENE");
  app.allow_config_extras(CLI::config_extras_mode::error);
  visit_scene(scene, [&](const char* sec, const char* key, auto& value, const char* help) {
    auto* opt = app.add_option(std::string("--") + sec + "." + key, value, help);
    opt->capture_default_str()->group("Scene keys");
    using T = std::decay_t<decltype(value)>;
    if constexpr (std::is_same_v<T, std::vector<double>>) {
      if (std::string(key) == "box")
        opt->expected(3);
      else
        opt->expected(1, 1000);
      opt->delimiter(',');
    }
  });
}

void check_keys_of_kind(const CLI::App& app, const Scene& scene) {
  const std::string& kind = scene.geometry.kind;
  if (kind != "shear" && kind != "chute") return;
  const char* cell =
      kind == "shear" ? "a shear box (geometry.kind = shear)" : "a chute (geometry.kind = chute)";
  auto refuse_set = [&](const std::string& key, const std::string& owner) {
    const CLI::Option* o = app.get_option_no_throw("--" + key);
    if (o && o->count() > 0)
      throw Error("invalid scene: " + key + " is a key of " + owner + "; " + cell + " reads none");
  };
  // a key of another cell is a scene written for that cell, or a typo of one
  for (const char* k : {"Ri", "Ro", "height", "Hm", "blades", "blade_thickness", "shaft_radius",
                        "blade_phase", "wedge_blades"})
    refuse_set(std::string("geometry.") + k, "the vane cell");
  if (kind == "shear")
    for (const char* k : {"angle", "base"}) refuse_set(std::string("chute.") + k, "the chute");
  else
    for (const char* k : {"phi", "gamma_dot"})
      refuse_set(std::string("shear.") + k, "the shear box");
}

void validate(const Scene& s) {
  auto bad = [](const std::string& m) { throw Error("invalid scene: " + m); };
  const auto& g = s.geometry;
  if (g.kind != "vane" && g.kind != "box" && g.kind != "shear" && g.kind != "chute" &&
      g.kind != "none")
    bad("geometry.kind must be vane, box, shear, chute or none (got '" + g.kind + "')");
  if (g.kind == "vane") {
    if (!(g.Ri > 0)) bad("geometry.Ri must be > 0");
    if (!(g.Ro > g.Ri)) bad("geometry.Ro must be larger than geometry.Ri");
    if (!(g.height > 0)) bad("geometry.height must be > 0");
    if (!(g.Hm > 0)) bad("geometry.Hm must be > 0");
    if (g.blades < 1) bad("geometry.blades must be >= 1");
    if (g.wedge_blades < 1 || g.wedge_blades > g.blades || g.blades % g.wedge_blades != 0)
      bad("geometry.wedge_blades must divide geometry.blades");
    if (!(g.blade_thickness > 0)) bad("geometry.blade_thickness must be > 0");
    if (!(g.shaft_radius >= 0) || !(g.shaft_radius < g.Ri))
      bad("geometry.shaft_radius must be in [0, Ri)");
    if (!std::isfinite(g.blade_phase))
      bad("geometry.blade_phase must be a finite angle in degrees");
  }
  if (g.box.size() != 3) bad("geometry.box needs three lengths");
  if (g.kind == "box" || g.kind == "shear" || g.kind == "chute")
    for (double b : g.box)
      if (!(b > 0)) bad("geometry.box lengths must be > 0");
  if (g.kind == "shear") {
    // random close packing of spheres: a denser volume-controlled box would be jammed
    if (!(s.shear.phi > 0 && s.shear.phi <= 0.64))
      bad("shear.phi must be in (0, 0.64], at most random close packing (got " +
          std::to_string(s.shear.phi) + ")");
    if (!(s.shear.gamma_dot > 0 && std::isfinite(s.shear.gamma_dot)))
      bad("shear.gamma_dot must be > 0 s-1");
    if (s.run.gravity != 0) bad("run.gravity must be 0 in a shear box (kind = shear)");
  }
  if (g.kind == "chute") {
    // a flat or vertical chute has no steady flow: the grains rest, or fall freely
    if (!(s.chute.angle > 0 && s.chute.angle < 90))
      bad("chute.angle must be in (0, 90) degrees (got " + std::to_string(s.chute.angle) + ")");
    if (!(s.chute.base > 0 && std::isfinite(s.chute.base)))
      bad("chute.base must be > 0 d: a chute needs a rough base of fixed grains (got " +
          std::to_string(s.chute.base) + ")");
    if (!(s.chute.base < g.box.at(2)))
      bad("chute.base must be below the pour's height geometry.box[2]");
    if (!(s.run.gravity > 0)) bad("run.gravity must be > 0 in a chute (kind = chute)");
  }
  const auto& p = s.particles;
  if (!(p.d_mean > 0)) bad("particles.d_mean must be > 0");
  if (!(p.polydispersity >= 0 && p.polydispersity < 1))
    bad("particles.polydispersity must be in [0, 1)");
  if (!(p.density > 0)) bad("particles.density must be > 0");
  if (p.count < 0) bad("particles.count must be >= 0");
  const auto& m = s.material;
  if (!(m.young > 0)) bad("material.young must be > 0");
  if (!(m.poisson > -1 && m.poisson < 0.5)) bad("material.poisson must be in (-1, 0.5)");
  if (!(m.restitution > 0 && m.restitution <= 1)) bad("material.restitution must be in (0, 1]");
  if (!(m.friction >= 0)) bad("material.friction must be >= 0");
  if (!(m.wall_friction >= 0)) bad("material.wall_friction must be >= 0");
  const auto& r = s.run;
  if (!(r.gravity >= 0) || !std::isfinite(r.gravity)) bad("run.gravity must be >= 0");
  if (!(r.dt_fraction > 0)) bad("run.dt_fraction must be > 0");
  if (!(r.skin > 0)) bad("run.skin must be > 0");
  if (r.threads < 0) bad("run.threads must be >= 0");
  for (double v : s.pipeline.speeds)
    if (!(v > 0)) bad("pipeline.speeds must be > 0");
  if (!(s.pipeline.warm_from >= 0) || !std::isfinite(s.pipeline.warm_from))
    bad("pipeline.warm_from must be >= 0 (0: any speed)");
  if (!(s.pack.soften >= 1 && s.pack.soften <= 1e4))
    bad("pack.soften must be in [1, 1e4] (1: pour with the real material)");
  if (!(s.pack.damping >= 0 && s.pack.damping <= 1e4))
    bad("pack.damping must be in [0, 1e4] s-1 (0: none)");
  if (!(s.pack.quench >= 0 && s.pack.quench <= 1e4))
    bad("pack.quench must be in [0, 1e4] s-1 (0: none)");
  if (s.pack.fill != "polar" && s.pack.fill != "fcc")
    bad("pack.fill must be polar or fcc (got '" + s.pack.fill + "')");
  const auto& a = s.analysis;
  if (!(a.zmin >= 0)) bad("analysis.zmin must be >= 0");
  if (!(a.bin > 0)) bad("analysis.bin must be > 0");
  if (!(a.strain_min >= 0)) bad("analysis.strain_min must be >= 0");
  for (double z : a.depths)
    if (!(z > 0)) bad("analysis.depths must be > 0");
  if ((a.profile_zmin >= 0 || a.profile_zmax >= 0) &&
      !(a.profile_zmin >= 0 && a.profile_zmax > a.profile_zmin))
    bad("analysis.profile_zmin, profile_zmax: need 0 <= profile_zmin < profile_zmax (or both < 0: "
        "depth Hm)");
}

std::string first_difference(const Scene& here, const Scene& there,
                             const std::vector<std::string>& sections) {
  using Row = std::pair<std::string, std::string>;  // section.key, its value as TOML
  auto rows = [&](const Scene& s) {
    std::vector<Row> r;
    visit_scene(s, [&](const char* sec, const char* key, const auto& value, const char*) {
      if (std::find(sections.begin(), sections.end(), sec) != sections.end())
        r.emplace_back(std::string(sec) + "." + key, toml_value(value));
    });
    return r;
  };
  const std::vector<Row> a = rows(here), b = rows(there);
  for (size_t k = 0; k < a.size() && k < b.size(); ++k)
    if (a[k].second != b[k].second)
      return a[k].first + " = " + a[k].second + " here, " + b[k].second + " there";
  return "";
}

std::string to_toml(const Scene& scene) {
  std::ostringstream o;
  std::string section;
  visit_scene(scene, [&](const char* sec, const char* key, const auto& value, const char* help) {
    if (section != sec) {
      o << (section.empty() ? "" : "\n") << "[" << sec << "]\n";
      section = sec;
    }
    o << key << " = " << toml_value(value) << "  # " << help << "\n";
  });
  return o.str();
}

Scene parse_scene(const std::string& toml_text) {
  Scene s;
  CLI::App app{"scene"};
  add_scene_options(app, s, false);
  std::istringstream in(toml_text);
  try {
    auto items = FlatToml().from_config(in);
    for (const auto& item : items) {
      auto* opt = app.get_option_no_throw("--" + item.name);
      if (!opt) throw Error("unknown scene key '" + item.name + "'");
      opt->clear();
      opt->add_result(item.inputs);
      opt->run_callback();
    }
  } catch (const CLI::Error& e) { throw Error(std::string("cannot parse scene: ") + e.what()); }
  return s;
}

}  // namespace vc
