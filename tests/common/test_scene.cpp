// Scene loading: TOML through CLI11, command-line overrides, unknown keys, validation, and
// the resolved-scene round trip stored as provenance.
#include <unistd.h>
#include <CLI/CLI.hpp>
#include <catch2/catch.hpp>
#include <fstream>

#include "error.hpp"
#include "scene.hpp"

using namespace vc;

namespace {
std::string write_toml(const std::string& text) {
  std::string path = "/tmp/vanecell_scene_" + std::to_string(getpid()) + ".toml";
  std::ofstream(path) << text;
  return path;
}
Scene parse_args(std::vector<std::string> args) {
  Scene s;
  CLI::App app{"t"};
  add_scene_options(app, s);
  std::reverse(args.begin(), args.end());
  app.parse(args);
  return s;
}
}  // namespace

TEST_CASE("scene file sets keys and the command line overrides them", "[unit][scene]") {
  auto path = write_toml(
      "[geometry]\nkind = \"box\"\nbox = [10.0, 12.0, 30.0]\n"
      "[material]\nyoung = 5e7 # Pa\n[run]\nseed = 7\n");
  Scene s = parse_args({"--scene", path, "--material.young", "2e8"});
  CHECK(s.geometry.kind == "box");
  CHECK(s.geometry.box == std::vector<double>{10.0, 12.0, 30.0});
  CHECK(s.material.young == 2e8);  // command line wins over the file
  CHECK(s.run.seed == 7);
  CHECK(s.material.poisson == 0.22);  // default kept
  CHECK_NOTHROW(validate(s));
}

TEST_CASE("unknown scene keys and missing scene files are errors", "[unit][scene]") {
  auto path = write_toml("[geometry]\nRix = 3.0\n");
  CHECK_THROWS_AS(parse_args({"--scene", path}), CLI::ParseError);
  CHECK_THROWS_AS(parse_args({"--scene", "/nonexistent.toml"}), CLI::ParseError);
  CHECK_THROWS_AS(parse_args({}), CLI::ParseError);  // --scene is required
}

TEST_CASE("an unknown key of the scene file is named, with the key it may mistype",
          "[unit][scene]") {
  auto path = write_toml("[geometry]\nkind = \"box\"\n[run]\nthreds = 2\n");
  Scene s;
  CLI::App app{"t"};
  add_scene_options(app, s);
  std::vector<std::string> args = {"t", "--scene", path};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  try {
    parse_cli(app, int(argv.size()), argv.data());
    FAIL("an unknown key was accepted");
  } catch (const CLI::ParseError& e) {
    const std::string m = e.what();
    CHECK(m.find("run.threds") != std::string::npos);
    CHECK(m.find("did you mean run.threads?") != std::string::npos);
    CHECK(m.find("INI") == std::string::npos);
  }
  // a key far from every scene key gets no suggestion
  CHECK_THAT(unknown_scene_key(app, "run.precision"), !Catch::Contains("did you mean"));
  CHECK_THAT(unknown_scene_key(app, "run.precision"), Catch::Contains("run.precision"));
}

TEST_CASE("validation rejects unphysical scenes with a named key", "[unit][scene]") {
  Scene s;
  s.geometry.Ro = s.geometry.Ri;
  CHECK_THROWS_WITH(validate(s), Catch::Contains("geometry.Ro"));
  s = Scene{};
  s.geometry.wedge_blades = 4;
  CHECK_THROWS_WITH(validate(s), Catch::Contains("wedge_blades"));
  s = Scene{};
  s.material.restitution = 1.2;
  CHECK_THROWS_WITH(validate(s), Catch::Contains("restitution"));
  s = Scene{};
  s.material.restitution = 0.0;
  CHECK_THROWS_AS(validate(s), Error);
  s = Scene{};
  s.particles.d_mean = -1;
  CHECK_THROWS_WITH(validate(s), Catch::Contains("d_mean"));
  s = Scene{};
  CHECK_NOTHROW(validate(s));
}

TEST_CASE("resolved scene round-trips through TOML text", "[unit][scene]") {
  Scene s;
  s.geometry.kind = "box";
  s.geometry.Ri = 12.25;
  s.material.young = 1.234567890123e8;
  s.pipeline.speeds = {0.001, 0.01};
  s.run.seed = 99;
  Scene t = parse_scene(to_toml(s));
  CHECK(t.geometry.kind == "box");
  CHECK(t.geometry.Ri == 12.25);
  CHECK(t.material.young == s.material.young);
  CHECK(t.pipeline.speeds == s.pipeline.speeds);
  CHECK(t.run.seed == 99);
  CHECK_THROWS_AS(parse_scene("[geometry]\nbogus = 1\n"), Error);
}

TEST_CASE("derived scene quantities follow Eq. 2 and Pm", "[unit][scene]") {
  Scene s;  // d = 1 mm, Hm = 25 d, g = 9.81
  // V = Omega d / sqrt(g Hm)  =>  Omega = V sqrt(9.81 * 0.025) / 1e-3
  CHECK(omega_from_speed(s, 0.01) == Approx(0.01 * std::sqrt(9.81 * 0.025) / 1e-3));
  CHECK(characteristic_pressure(s) == Approx(0.6 * 2400 * 9.81 * 0.025));
  CHECK(wedge_angle(s) == Approx(2 * kPi));
}

TEST_CASE("every shipped scene parses and validates", "[unit][scene]") {
  for (const char* name : {"small", "paper", "paper-wedge"}) {
    std::string path = std::string(VANECELL_ROOT) + "/data/scenes/" + name + ".toml";
    INFO(path);
    Scene s = parse_args({"--scene", path});
    CHECK_NOTHROW(validate(s));
    CHECK(s.geometry.kind == "vane");
    CHECK(!s.pipeline.speeds.empty());
  }
  Scene paper = parse_args({"--scene", std::string(VANECELL_ROOT) + "/data/scenes/paper.toml"});
  CHECK(paper.geometry.Ri == 27.5);
  CHECK(paper.geometry.Ro == 57.5);
  CHECK(wedge_angle(paper) == Approx(2 * kPi));
}
