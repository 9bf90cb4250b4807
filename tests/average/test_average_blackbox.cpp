// Black-box tests of bin/average: a good run writes a complete fields file (docs/DESIGN.md §2);
// bad input gives one line "average: error: ...", a non-zero exit and no output file.
#include <sys/wait.h>
#include <catch2/catch.hpp>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "helpers.hpp"
#include "layout.hpp"
#include "provenance.hpp"
#include "scene.hpp"
#include "tests/support/tool_run.hpp"
#include "tests/support/xdmf_check.hpp"

using namespace vt;
namespace LF = vc::layout::fields;

namespace {

using Run = vc::testing::Result;
using vc::testing::exists;
Run run_average(const std::string& args) { return vc::testing::run_tool("average", args); }

// A small Couette flow file: S snapshots, v_theta = A r + B/r.
void couette_file(const std::string& path, int S) {
  std::mt19937 rng(11);
  CouetteFile cf(path, rng);
  for (int s = 0; s < S; ++s) {
    vc::average::SnapshotData sd = cf.snapshot(0.5 * s);
    // One wall contact per snapshot so contacts are present.
    sd.ci = {0};
    sd.cj = {-2};
    sd.force = {-0.01, 0, 0};
    sd.branch = {0.45e-3, 0, 0};
    cf.w.add(sd);
  }
  cf.w.close();
}

// The fields file average writes from `in` to `out` with the options opts (quietly); the run
// must succeed.
vc::h5::File averaged(const std::string& in, const std::string& out, const std::string& opts) {
  Run r = run_average("--in " + in + " --out " + out + " --quiet " + opts);
  INFO(r.err);
  REQUIRE(r.code == 0);
  return vc::h5::File::open(out);
}

void expect_clean_failure(const std::string& args, const std::string& out,
                          const std::string& what) {
  Run r = run_average(args + " --out " + out + " --quiet");
  INFO(args << " -> rc " << r.code << " stderr: " << r.err);
  CHECK(r.code != 0);
  CHECK(r.err.rfind("average: error: ", 0) == 0);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  CHECK(r.err.find(what) != std::string::npos);
  CHECK_FALSE(exists(out));
  CHECK_FALSE(exists(out + ".tmp"));
}

}  // namespace

TEST_CASE("average writes an XDMF sidecar of the fields: a structured (r, z) grid of arrays",
          "[blackbox][average][xdmf]") {
  const std::string in = tmp("xd_in.h5"), out = tmp("xd_out.h5"), side = tmp("xd_out.xdmf");
  couette_file(in, 12);
  Run r = run_average("--in " + in + " --out " + out + " --quiet --strain-min 1 --zmin 2");
  INFO(r.err);
  REQUIRE(r.code == 0);
  REQUIRE(exists(side));
  const std::string x = vc::testing::slurp(side);
  std::string why;
  INFO(why);
  CHECK(vc::testing::well_formed(x, &why));
  auto f = vc::h5::File::open(out);
  const auto nr = f.shape(LF::grid_r)[0], nz = f.shape(LF::grid_z)[0];
  // the corners of the bins, r slowest: (nr + 1)(nz + 1) points of 2 coordinates
  CHECK(x.find("TopologyType=\"2DSMesh\" Dimensions=\"" + std::to_string(nr + 1) + " " +
               std::to_string(nz + 1) + "\"") != std::string::npos);
  CHECK(x.find("<DataItem Dimensions=\"" + std::to_string((nr + 1) * (nz + 1)) + " 2\"") !=
        std::string::npos);
  // one cell array per dataset of the bins, each an existing dataset of as many values
  size_t items = 0;
  const std::string name = out.substr(out.rfind('/') + 1);
  const auto bad = vc::testing::hdf_item_problems(x, name, out, &items);
  for (const auto& b : bad) INFO(b);
  CHECK(bad.empty());
  size_t datasets = 0;
  for (const char* g : {"/fields", "/stderr", "/valid", "/samples"})
    datasets += f.children(g).size();
  CHECK(items == datasets);
  CHECK(vc::testing::lines_with(x, "Center=\"Cell\"") == static_cast<long>(datasets));
  // names carry the units; tensors are 9 components of a bin
  for (const char* a :
       {"Name=\"v_theta [m/s]\"", "Name=\"stderr v_theta [m/s]\"", "Name=\"phi [1]\"",
        "Name=\"valid density\"", "Name=\"sigma [Pa]\" AttributeType=\"Tensor\""})
    CHECK_THAT(x, Catch::Contains(a));
  CHECK(x.find("Dimensions=\"" + std::to_string(nr) + " " + std::to_string(nz) + " 9\"") !=
        std::string::npos);
  for (const auto& p : {in, out, side}) std::remove(p.c_str());
}

TEST_CASE("average writes a complete fields file with provenance", "[blackbox][average]") {
  const std::string in = tmp("bb_in.h5"), out = tmp("bb_out.h5");
  couette_file(in, 12);
  auto f = averaged(in, out, "--strain-min 1 --zmin 2 --blocks 4");
  CHECK_NOTHROW(vc::require_schema(f, LF::schema));
  CHECK(f.attr_string("/", "writer").rfind("average ", 0) == 0);
  CHECK(f.attr_double("/", "speed") == 0.01);
  CHECK(f.attr_double("/", "omega") == 3.0);
  CHECK(f.attr_int("/", "blades") == 6);
  CHECK(f.attr_double("/", "wedge_angle") == Approx(2 * kPi / 3));
  CHECK(f.attr_double("/", LF::attr_bin) == Approx(2e-3));
  CHECK(f.attr_double("/", LF::attr_window) == Approx(5.5));
  CHECK(f.attr_int("/", LF::attr_n_snapshots) == 12);
  auto scene = vc::parse_scene(f.attr_string("/", "scene"));
  CHECK(scene.analysis.zmin == 2.0);
  CHECK(scene.analysis.strain_min == 1.0);
  const auto nr = f.shape(LF::grid_r)[0], nz = f.shape(LF::grid_z)[0];
  CHECK(nr == 15);  // 0..10 d merged with no sliver: edges 0, 2, ..., 30 d
  CHECK(nz == 6);
  auto valid = f.read<uint8_t>(LF::valid, {nr, nz});
  size_t nvalid = 0;
  for (const auto& n : vc::average::scalar_field_names()) {
    auto v = f.read<double>(LF::fields_group + n, {nr, nz});
    auto e = f.read<double>(LF::stderr_group + n, {nr, nz});
    for (size_t q = 0; q < v.size(); ++q)
      if (valid[q]) {
        CHECK(std::isfinite(v[q]));
        CHECK(std::isfinite(e[q]));
      }
  }
  for (const auto& n : vc::average::tensor_field_names())
    CHECK(f.shape(LF::fields_group + n) == vc::h5::Shape{nr, nz, 3, 3});
  for (auto v : valid) nvalid += v;
  CHECK(nvalid > 20);
  // Bins inside the vane (r < Ri) hold no particles: NaN and not valid.
  auto phi = f.read<double>(std::string(LF::fields_group) + "phi");
  CHECK(std::isnan(phi[0]));
  CHECK(valid[0] == 0);
  // Below zmin = 2 d: not valid.
  for (size_t ir = 0; ir < nr; ++ir) CHECK(valid[ir * nz] == 0);
  // One mask per field group; /fields/valid is their conjunction.
  {
    std::vector<uint8_t> all(nr * nz, 1);
    for (const auto& g : vc::average::field_set_names()) {
      const auto m = f.read<uint8_t>(LF::valid_group + g, {nr, nz});
      for (size_t q = 0; q < m.size(); ++q) all[q] = all[q] && m[q];
    }
    CHECK(all == valid);
  }

  SECTION("a group without data leaves the other groups valid") {
    // Bins of 1 d hold no strain-rate pair (Eq. 8 needs d..2d apart in each direction):
    // no bin is valid as a whole, but the density and temperature groups are.
    const std::string out1 = tmp("bb_out_bin1.h5");
    auto f1 = averaged(in, out1, "--bin 1 --strain-min 1 --zmin 2 --blocks 4 --min-samples 5");
    const auto n1 = f1.shape(LF::grid_r)[0] * f1.shape(LF::grid_z)[0];
    auto count = [&](const std::string& ds) {
      const auto m = f1.read<uint8_t>(ds);
      REQUIRE(m.size() == n1);
      return std::count(m.begin(), m.end(), 1);
    };
    CHECK(count(LF::valid) == 0);
    CHECK(count(std::string(LF::valid_group) + vc::layout::fields::group::strain_rate) == 0);
    CHECK(count(std::string(LF::valid_group) + vc::layout::fields::group::density) > 20);
    CHECK(count(std::string(LF::valid_group) + vc::layout::fields::group::kinetic) > 20);
    std::remove(out1.c_str());
  }

  SECTION("a snapshot range selects snapshots") {
    const std::string out2 = tmp("bb_out2.h5");
    auto f2 = averaged(in, out2, "--first 2 --last 5");
    CHECK(f2.attr_int("/", LF::attr_n_snapshots) == 4);
    CHECK(f2.attr_double("/", LF::attr_window) == Approx(1.5));
    std::remove(out2.c_str());
  }
  SECTION("a stride thins the snapshots over the same window") {
    const std::string out4 = tmp("bb_out4.h5");
    auto f4 = averaged(in, out4, "--stride 3");
    CHECK(f4.attr_int("/", LF::attr_n_snapshots) == 4);  // snapshots 0, 3, 6, 9 of 12
    std::remove(out4.c_str());
    Run bad = run_average("--in " + in + " --out " + out4 + " --quiet --stride 0");
    CHECK(bad.code != 0);
  }
  SECTION("bins below the 2 d of the strain-rate pairs are said; at 1 d no bin has a strain rate") {
    const std::string out5 = tmp("bb_out5.h5");
    Run r5 = run_average("--in " + in + " --out " + out5 + " --quiet --bin 1 --strain-min 0");
    INFO(r5.err);
    REQUIRE(r5.code == 0);
    CHECK(vc::testing::lines_with(r5.err, "no pair fits") == 1);
    auto g = vc::h5::File::open(out5);
    const auto nr5 = g.shape(LF::grid_r)[0], nz5 = g.shape(LF::grid_z)[0];
    size_t finite_gd = 0, finite_phi = 0;
    const auto gd = g.read<double>(LF::fields_group + std::string("gamma_dot"), {nr5, nz5});
    const auto ph = g.read<double>(LF::fields_group + std::string("phi"), {nr5, nz5});
    for (size_t q = 0; q < gd.size(); ++q) {
      finite_gd += std::isfinite(gd[q]);
      finite_phi += std::isfinite(ph[q]);
    }
    CHECK(finite_gd == 0);
    CHECK(finite_phi > 100);  // the other fields are there
    Run r6 = run_average("--in " + in + " --out " + out5 + " --quiet --bin 1.5");
    CHECK(vc::testing::lines_with(r6.err, "few pairs fit") == 1);
    Run r7 = run_average("--in " + in + " --out " + out5 + " --quiet --bin 2");
    CHECK(r7.err.find("strain-rate pairs") == std::string::npos);
    std::remove(out5.c_str());
  }
  SECTION("the Gaussian kernel agrees with the box bins in the bulk") {
    const std::string out3 = tmp("bb_out3.h5");
    auto g = averaged(in, out3, "--kernel gaussian");
    auto pb = f.read<double>(std::string(LF::fields_group) + "phi");
    auto pg = g.read<double>(std::string(LF::fields_group) + "phi");
    auto vb = f.read<double>(std::string(LF::fields_group) + "v_theta");
    auto vg = g.read<double>(std::string(LF::fields_group) + "v_theta");
    auto rr = f.read<double>(LF::grid_r);
    for (size_t ir = 0; ir < nr; ++ir)
      for (size_t iz = 1; iz + 1 < nz; ++iz) {
        if (rr[ir] < 13e-3 || rr[ir] > 27e-3) continue;
        const size_t q = ir * nz + iz;
        CHECK(pg[q] == Approx(pb[q]).epsilon(0.08));  // one placement: box bins keep its layering
        CHECK(vg[q] == Approx(vb[q]).epsilon(0.03));
      }
    std::remove(out3.c_str());
  }
  SECTION("bad input: clean one-line errors and no output") {
    const std::string bad = tmp("bb_bad.h5");
    expect_clean_failure("--in " + out, bad, vc::layout::fields::schema);  // fields file as input
    expect_clean_failure("--in " + tmp("missing.h5"), bad, "cannot open");
    {
      std::ofstream t(tmp("text.h5"));
      t << "not hdf5\n";
    }
    expect_clean_failure("--in " + tmp("text.h5"), bad, "not an HDF5 file");
    std::remove(tmp("text.h5").c_str());
    expect_clean_failure("--in " + in + " --tmin 100", bad, "no snapshot");
    expect_clean_failure("--in " + in + " --bin -1", bad, "--bin");
    expect_clean_failure("--in " + in + " --last 99", bad, "--last");
    // Wrong schema.
    const std::string ws = tmp("wrong_schema.h5");
    couette_file(ws, 2);
    {
      auto w = vc::h5::File::open(ws, true);
      w.set_attr("/", "schema", "vanecell.profile/1");
    }
    expect_clean_failure("--in " + ws, bad, "vanecell.samples/1");
    // Zero snapshots.
    {
      Cell c;
      vc::average::SamplesWriter w(ws, header(c), {0.5e-3});
      w.close();
    }
    expect_clean_failure("--in " + ws, bad, "no snapshots");
    // Missing datasets: a file with particles and snapshots but no /contacts.
    {
      Cell c;
      auto w = vc::h5::File::create(ws);
      vc::write_provenance(w, vc::layout::samples::schema, "test", vc::to_toml(vc::Scene{}));
      auto h = header(c);
      for (auto [k, v] : {std::pair<const char*, double>{"d_mean", h.d_mean},
                          {"rho_p", h.rho_p},
                          {"Ri", h.Ri},
                          {"Ro", h.Ro},
                          {"bed_height", h.bed_height},
                          {"wedge_angle", h.wedge_angle}})
        w.set_attr("/", k, v);
      w.write<double>(vc::layout::samples::radius, {0.5e-3});
      w.write<double>(vc::layout::samples::time, {0.0});
      for (const char* d : {vc::layout::samples::position, vc::layout::samples::velocity,
                            vc::layout::samples::angular_velocity})
        w.write<double>(d, {0.02, 0.0, 0.005}, {1, 1, 3});
    }
    expect_clean_failure("--in " + ws, bad, "/contacts/offset");
    // A contact that names a particle row that does not exist.
    {
      Cell c;
      vc::average::SamplesWriter w(ws, header(c), {0.5e-3});
      vc::average::SnapshotData sd;
      sd.position = {0.02, 0.0, 0.005};
      sd.velocity = {0, 0, 0};
      sd.ci = {0};
      sd.cj = {7};
      sd.force = {0, 0, 0};
      sd.branch = {1e-3, 0, 0};
      sd.point = {0.0205, 0, 0.005};
      w.add(sd);
      w.close();
    }
    expect_clean_failure("--in " + ws, bad, "/contacts/j");
    std::remove(ws.c_str());
    // Option errors are one line too (exit 2).
    Run r4 = run_average("--in " + in + " --out " + bad + " --kernel cubic");
    CHECK(r4.code == 2);
    CHECK(std::count(r4.err.begin(), r4.err.end(), '\n') == 1);
    CHECK_FALSE(exists(bad));
  }
  std::remove(in.c_str());
  std::remove(out.c_str());
}
