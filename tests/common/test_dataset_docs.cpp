// Self-describing outputs (docs/DESIGN.md §2): datasets of the pipeline's schemas get `units`
// and `description` when created; a dataset without an entry in common/dataset_docs.cpp
// cannot be written into such a file; other files (checkpoints) are left alone.
#include <unistd.h>
#include <catch2/catch.hpp>

#include <cstdio>

#include "dataset_docs.hpp"
#include "h5.hpp"
#include "layout.hpp"
#include "provenance.hpp"

using namespace vc;

namespace {
std::string tmpname(const std::string& stem) {
  return "/tmp/vanecell_docs_" + std::to_string(getpid()) + "_" + stem;
}
}  // namespace

TEST_CASE("datasets of pipeline files carry units and description", "[unit][h5][docs]") {
  const std::string path = tmpname("doc.h5");
  {
    auto f = h5::File::create(path);
    write_provenance(f, layout::samples::schema, "test", "");
    f.write<double>(layout::samples::monitor_vane_torque, {1.0, 2.0});
    f.create_dataset<double>(layout::samples::position, {0, 4, 3}, true, 1);
    f.write_strings(layout::samples::wall_name, {"bottom"});
    CHECK_THROWS_WITH(f.write<double>("/monitor/undocumented", {1.0}),
                      Catch::Contains("/monitor/undocumented") && Catch::Contains("dataset_docs"));
  }
  auto f = h5::File::open(path);
  CHECK(f.attr_string(layout::samples::monitor_vane_torque, docs::attr_units) == "N m");
  CHECK(f.attr_string(layout::samples::monitor_vane_torque, docs::attr_description)
            .find("negative when it resists") != std::string::npos);
  CHECK(f.attr_string(layout::samples::position, docs::attr_units) == "m");
  CHECK(f.attr_string(layout::samples::wall_name, docs::attr_units) == "1");
  std::remove(path.c_str());
}

TEST_CASE("the docs table covers fields, stderr, fit points and profiles", "[unit][docs]") {
  docs::DatasetDoc d;
  namespace LF = layout::fields;
  // every field average writes (the names of average/field_sets.hpp, from layout.hpp)
  namespace S = LF::scalar;
  namespace Tn = LF::tensor;
  const char* scalar_names[] = {S::phi, S::v_r, S::v_theta,   S::v_z,         S::T,
                                S::P,   S::tau, S::gamma_dot, S::gamma_dot_v, S::eta,
                                S::mu,  S::I,   S::strain};
  const char* tensor_names[] = {Tn::sigma, Tn::sigma_kinetic, Tn::sigma_contact, Tn::D};
  const char* normal_stress_names[] = {S::sigma_rr, S::sigma_thetatheta, S::sigma_zz};
  for (const char* g : LF::group_names)
    CHECK(docs::lookup(LF::schema, std::string(LF::valid_group) + g, d));
  for (const char* n : scalar_names) {
    REQUIRE(docs::lookup(LF::schema, std::string(LF::fields_group) + n, d));
    REQUIRE(docs::lookup(LF::schema, std::string(LF::stderr_group) + n, d));
    CHECK(d.description.rfind("standard error of", 0) == 0);
  }
  for (const char* n : tensor_names)
    CHECK(docs::lookup(LF::schema, std::string(LF::fields_group) + n, d));
  for (const char* n : normal_stress_names)
    CHECK(docs::lookup(LF::schema, std::string(LF::fields_group) + n, d));
  CHECK(docs::lookup(LF::schema, "/fields/T", d));
  CHECK(d.units == "m2/s2");
  CHECK(docs::lookup(layout::closures::schema, "/stress/V0.005_depth20/tau_over_Pm_stderr", d));
  CHECK(docs::lookup(layout::closures::schema, "/temperature/V0.01_depth25/T_model", d));
  CHECK(d.units == "m2/s2");
  CHECK(docs::lookup(layout::profile::schema, layout::profile::T_dem_err, d));
  CHECK_FALSE(docs::lookup(LF::schema, "/fields/nonsense", d));
  CHECK_FALSE(docs::documented_schema("vanecell.checkpoint/1"));
}

TEST_CASE("files of other schemas are not documented", "[unit][h5][docs]") {
  const std::string path = tmpname("ck.h5");
  {
    auto f = h5::File::create(path);
    write_provenance(f, "vanecell.checkpoint/1", "test", "");
    f.write<double>("/engine/scalars", {1.0});
  }
  auto f = h5::File::open(path);
  CHECK_FALSE(f.has_attr("/engine/scalars", docs::attr_units));
  std::remove(path.c_str());
}
