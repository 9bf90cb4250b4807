// Lees-Edwards images of the shear box (simulate/engine/lees_edwards.hpp, simulate/cell/shear.*):
// where the images of the box above and below stand and how fast they move, a contact across
// the sheared boundary against the same pair in free space (its spring through the wraps),
// and the shear cell end to end: pack, run, the mean profile, refused scenes.
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <memory>

#include "h5.hpp"
#include "helpers.hpp"
#include "scene.hpp"
#include "simulate/cell/scene_engine.hpp"
#include "simulate/engine/engine.hpp"
#include "simulate/engine/lees_edwards.hpp"
#include "simulate/run/io.hpp"
#include "tests/support/kill_resume.hpp"
#include "tests/support/tool_run.hpp"

using namespace vc::sim;
using namespace vc::sim::test;

namespace {
constexpr double R = 0.5e-3;
}  // namespace

TEST_CASE("Lees-Edwards images slide with the shear and remap the velocity", "[unit][shear]") {
  const double L[3] = {6e-3, 5e-3, 4e-3}, gd = 20.0, cut = 1.2e-3;
  LeesEdwardsGhosts g(L, gd, cut);
  const double t = 0.031, D = gd * L[1] * t;  // D = 3.1 mm: more than half of Lx
  REQUIRE(g.offset(t) == Approx(D));

  SECTION("shift codes compose as translations") {
    for (int kx : {-300, -1, 0, 2, 16000})
      for (int ky : {-1, 0, 1})
        for (int kz : {-1, 0, 1}) {
          int a, b, c;
          LeesEdwardsGhosts::components(LeesEdwardsGhosts::code(kx, ky, kz), a, b, c);
          CHECK((a == kx && b == ky && c == kz));
        }
    const int s = LeesEdwardsGhosts::code(-3, 1, 0), wa = LeesEdwardsGhosts::code(1, -1, 1);
    const int wb = LeesEdwardsGhosts::code(-2, 0, 1);
    CHECK(g.compose(s, wa, wb) == LeesEdwardsGhosts::code(0, 0, 0));
    CHECK(g.adjacent(LeesEdwardsGhosts::code(-7, 1, 0)));   // the box above: any kx
    CHECK(!g.adjacent(LeesEdwardsGhosts::code(-2, 0, 0)));  // two boxes along x
    CHECK(!g.adjacent(LeesEdwardsGhosts::code(0, 0, 0)));
  }

  SECTION("the image above of a particle near y = 0") {
    Particles p;
    p.add(0.5e-3, 0.3e-3, 2e-3, R, kRho);  // near x = 0 and y = 0, mid z
    p.vx[0] = 0.01;
    p.vy[0] = -0.02;
    std::vector<uint64_t> keys;
    g.build(p, keys, t);
    REQUIRE(p.size() >= 2);
    // every image within the band, each its owner translated by (kx Lx + ky D, ky Ly, kz Lz)
    // and moving faster by ky gamma_dot Ly along x
    bool above = false;
    for (size_t r = 1; r < p.size(); ++r) {
      int kx, ky, kz;
      LeesEdwardsGhosts::components(int(keys[r - 1] >> 32), kx, ky, kz);
      CHECK(p.x[r] == Approx(p.x[0] + kx * L[0] + ky * D).margin(1e-15));
      CHECK(p.y[r] == Approx(p.y[0] + ky * L[1]).margin(1e-15));
      CHECK(p.z[r] == Approx(p.z[0] + kz * L[2]).margin(1e-15));
      CHECK(p.vx[r] == Approx(0.01 + ky * gd * L[1]));
      CHECK(p.vy[r] == -0.02);
      CHECK(kz == 0);  // mid z: no image across z
      for (double c : {p.x[r], p.y[r]}) CHECK((c >= -cut && c < L[0] + cut));
      above = above || ky == 1;
    }
    CHECK(above);
    // later the images have moved with D(t) along x, the owner's own motion aside
    const double t2 = t + 1e-3;
    g.update(p, t2);
    for (size_t r = 1; r < p.size(); ++r) {
      int kx, ky, kz;
      LeesEdwardsGhosts::components(int(keys[r - 1] >> 32), kx, ky, kz);
      CHECK(p.x[r] == Approx(p.x[0] + kx * L[0] + ky * gd * L[1] * t2).margin(1e-15));
    }
  }

  SECTION("a particle leaving through y = 0 enters at y = Ly, slid and remapped") {
    Particles p;
    p.add(1e-3, -1e-6, 2e-3, R, kRho);
    p.vx[0] = 0.01;
    std::vector<int> shift;
    g.wrap(p, t, shift);
    int kx, ky, kz;
    LeesEdwardsGhosts::components(shift[0], kx, ky, kz);
    CHECK(ky == 1);
    CHECK(kz == 0);
    CHECK(p.y[0] == Approx(L[1] - 1e-6));
    CHECK(p.x[0] == Approx(1e-3 + D + kx * L[0]));
    CHECK((p.x[0] >= 0 && p.x[0] < L[0]));
    CHECK(p.vx[0] == Approx(0.01 + gd * L[1]));  // the box above moves at +gamma_dot Ly
  }

  SECTION("a box narrower than two cut-offs is refused") {
    const double small[3] = {6e-3, 2e-3, 4e-3};
    CHECK_THROWS_WITH(LeesEdwardsGhosts(small, gd, cut),
                      Catch::Contains("along y") && Catch::Contains("two ghost cutoffs"));
  }
}

TEST_CASE("a contact across the sheared boundary is the same contact in free space",
          "[physics][shear]") {
  // Two frictional spheres touch across y = 0: A just above it, B near y = Ly, so that A
  // touches B's image in the box below (ky = -1: slid by -D, moving slower by gamma_dot Ly =
  // 0.1 m/s). Both drift down at 1 m/s: A leaves through y = 0 and enters at the top beside
  // B (a real pair again, its velocity remapped), A also crosses x = 0. A tiny skin forces
  // rebuilds (and so wraps) during the contact. The reference: A and B's image as real
  // particles in free space. Forces are translation invariant: they must agree to rounding,
  // the tangential spring included.
  const double L[3] = {6e-3, 5e-3, 4e-3}, gd = 20.0;
  const double xa = 0.003e-3, ya = 0.1e-3, za = 2e-3;
  const double dx = 0.6 * R, dy = -1.6 * R, dz = 0.3 * R;
  const double scale = (1.9 * R - 1e-7) / std::sqrt(dx * dx + dy * dy + dz * dz);
  auto add_a = [&](Particles& p) {
    p.add(xa, ya, za, R, kRho);
    p.vx[0] = -0.05;  // (through x = 0 after ~11 steps, through y = 0 after ~19)
    p.vy[0] = -1.0;
    p.vz[0] = 0.03;
    p.wy[0] = 20;
  };
  auto set_b = [&](Particles& p, double vx) {
    p.vx[1] = vx;
    p.vy[1] = -1.0;
    p.vz[1] = -0.02;
    p.wz[1] = -30;
  };
  Engine ref(params(0.8, 0.3, 0.2, 0.9 * R, 0, 2e-6));
  add_a(ref.particles());
  ref.particles().add(xa + scale * dx, ya + scale * dy, za + scale * dz, 0.9 * R, kRho);
  set_b(ref.particles(), 0.05 - gd * L[1]);  // the image's velocity
  ref.setup();
  Engine le(params(0.8, 0.3, 0.2, 0.9 * R, 0, 2e-6));
  add_a(le.particles());
  le.particles().add(xa + scale * dx, ya + scale * dy + L[1], za + scale * dz, 0.9 * R, kRho);
  set_b(le.particles(), 0.05);
  le.set_ghost_layer(std::make_unique<LeesEdwardsGhosts>(L, gd, 2 * R + 2e-6));
  le.setup();
  long ghost_steps = 0, contact_steps = 0;
  double worst_f = 0, worst_t = 0, max_f = 0;
  for (int s = 0; s < 400; ++s) {
    le.step(1);
    ref.step(1);
    ghost_steps += le.stats().ghost_contacts > 0;
    contact_steps += ref.stats().pair_contacts > 0;
    for (uint64_t id = 0; id < 2; ++id) {
      const auto& a = le.particles();
      const auto& b = ref.particles();
      const size_t i = row_of(le, id), j = row_of(ref, id);
      worst_f = std::max(
          worst_f, std::hypot(std::hypot(a.fx[i] - b.fx[j], a.fy[i] - b.fy[j]), a.fz[i] - b.fz[j]));
      worst_t = std::max(
          worst_t, std::hypot(std::hypot(a.tx[i] - b.tx[j], a.ty[i] - b.ty[j]), a.tz[i] - b.tz[j]));
      max_f = std::max(max_f, std::hypot(std::hypot(b.fx[j], b.fy[j]), b.fz[j]));
    }
  }
  INFO("contact steps " << contact_steps << ", across the boundary " << ghost_steps << ", wraps "
                        << le.stats().wraps << ", rebuilds " << le.stats().rebuilds
                        << "; force error " << worst_f << " N of " << max_f << " N, torque error "
                        << worst_t << " N m");
  REQUIRE(contact_steps > 10);
  CHECK(ghost_steps > 3);              // part of the contact was across the sheared boundary
  CHECK(ghost_steps < contact_steps);  // and part of it a real pair, after A's wrap
  CHECK(le.stats().wraps >= 2);        // A through y = 0 and through x = 0
  CHECK(le.stats().lost_springs == 0);
  CHECK(worst_f < 1e-9 * max_f);
  CHECK(worst_t < 1e-9 * max_f * R);
}

TEST_CASE("the shear box packs at its phi and keeps the imposed mean shear",
          "[blackbox][physics][shear]") {
  using vc::testing::run_tool;
  const std::string scene = vc::testing::tmp_path("shear", "shear.toml");
  std::ofstream(scene) << "[geometry]\nkind = \"shear\"\nbox = [8.0, 8.0, 8.0]\n"
                          "[run]\ngravity = 0.0\nthreads = 2\n[shear]\nphi = 0.50\n"
                          "gamma_dot = 20.0\n";
  const std::string pack = vc::testing::tmp_path("shear", "pack.h5");
  const auto pk = run_tool("simulate", "pack --scene " + scene + " --out " + pack + " --quiet");
  REQUIRE(pk.code == 0);
  // the solid fraction of the radii a run reads (the file's, not the engine's attribute):
  // the growth keeps the drawn spheres, so phi is the target within half a particle's volume
  auto pf = vc::h5::File::open(pack);
  double vol = 0;
  for (double r : pf.read<double>("/particles/radius")) vol += 4.0 / 3.0 * M_PI * r * r * r;
  const double phi = vol / (8e-3 * 8e-3 * 8e-3);
  CHECK(phi == Approx(0.50).margin(0.5 * 0.0013));
  CHECK(pf.attr_double("/", "packing_fraction") == Approx(phi).epsilon(1e-12));
  const std::string out = vc::testing::tmp_path("shear", "run.h5");
  // 60,000 steps of 3.6e-6 s: a strain of 4.3, 10 snapshots over its second half
  const auto rn =
      run_tool("simulate", "run --scene " + scene + " --init " + pack +
                               " --steps 60000 --sample-every 3000 --out " + out + " --quiet");
  REQUIRE(rn.code == 0);
  auto f = vc::h5::File::open(out);
  const auto shape = f.shape("/snapshots/position");
  REQUIRE(shape.size() == 3);
  const size_t ns = shape[0], n = shape[1];
  const auto pos = f.read<double>("/snapshots/position");
  const auto vel = f.read<double>("/snapshots/velocity");
  const double Ly = 8e-3, gd = 20.0;
  // per snapshot of the second half: the least-squares slope of v_x against y, and the mean
  // v_x in four layers across the gradient against the profile of slope gamma_dot through the
  // mean (which wanders: a particle crossing the sheared boundary changes its v_x by
  // gamma_dot Ly, so the box's momentum is a random walk of the net crossings)
  std::vector<double> slope;
  double layer_dev = 0;
  for (size_t k = ns / 2; k < ns; ++k) {
    double my = 0, mv = 0;
    for (size_t i = 0; i < n; ++i) {
      my += pos[(k * n + i) * 3 + 1];
      mv += vel[(k * n + i) * 3];
    }
    my /= n;
    mv /= n;
    double syy = 0, syv = 0, lv[4] = {0, 0, 0, 0}, ly[4] = {0, 0, 0, 0}, ln[4] = {0, 0, 0, 0};
    for (size_t i = 0; i < n; ++i) {
      const double y = pos[(k * n + i) * 3 + 1], v = vel[(k * n + i) * 3];
      syy += (y - my) * (y - my);
      syv += (y - my) * (v - mv);
      const int b = std::min(3, static_cast<int>(4 * y / Ly));
      lv[b] += v;
      ly[b] += y;
      ln[b] += 1;
    }
    slope.push_back(syv / syy);
    for (int b = 0; b < 4; ++b)
      layer_dev = std::max(layer_dev, std::fabs(lv[b] / ln[b] - mv - gd * (ly[b] / ln[b] - my)));
  }
  double m = 0, v2 = 0;
  for (double x : slope) m += x;
  m /= slope.size();
  for (double x : slope) v2 += (x - m) * (x - m);
  const double se = std::sqrt(v2 / (slope.size() - 1) / slope.size());
  INFO("slope " << m << " +- " << se << " s-1 over " << slope.size()
                << " snapshots; largest layer deviation " << layer_dev << " m/s");
  // the sheared boundaries impose the mean shear: the profile's slope is gamma_dot within its
  // errors (3 standard errors of the snapshots' scatter, and the snapshots are correlated, so
  // at least 2 %), and every layer moves with the linear profile (within 10 % of the speed
  // difference across a layer, gamma_dot Ly / 4: a velocity that jumped at the boundary would
  // leave the outer layers off by half of it)
  CHECK(std::fabs(m - gd) < std::max(3 * se, 0.02 * gd));
  CHECK(layer_dev < 0.1 * gd * Ly / 4);
  const double ov = f.read<double>("/monitor/max_overlap").back();
  CHECK(ov < 0.02);  // a dense flow, not a runaway
}

TEST_CASE("shear scenes that cannot run are refused in one line", "[blackbox][shear]") {
  using vc::testing::run_tool;
  const std::string base =
      "[geometry]\nkind = \"shear\"\nbox = [8.0, 8.0, 8.0]\n[run]\ngravity = 0.0\n";
  struct Bad {
    const char* what;
    std::string toml;
    const char* says;
  };
  const Bad bad[] = {
      {"phi above random close packing", base + "[shear]\nphi = 0.70\n", "shear.phi"},
      {"no shear", base + "[shear]\ngamma_dot = 0.0\n", "shear.gamma_dot"},
      {"a negative rate", base + "[shear]\ngamma_dot = -5.0\n", "shear.gamma_dot"},
      {"gravity", "[geometry]\nkind = \"shear\"\nbox = [8.0, 8.0, 8.0]\n[run]\ngravity = 9.81\n",
       "run.gravity"},
      {"a vane-only key",
       "[geometry]\nkind = \"shear\"\nbox = [8.0, 8.0, 8.0]\nRi = 27.5\n[run]\ngravity = 0.0\n",
       "geometry.Ri"},
      {"a box narrower than two cut-offs across the gradient",
       "[geometry]\nkind = \"shear\"\nbox = [8.0, 2.7, 8.0]\n[run]\ngravity = 0.0\n",
       "two cut-offs"},
  };
  for (const auto& b : bad) {
    INFO(b.what);
    const std::string scene = vc::testing::tmp_path("shear", "bad.toml");
    std::ofstream(scene) << b.toml;
    const std::string out = vc::testing::tmp_path("shear", "bad.h5");
    std::remove(out.c_str());
    const auto r = run_tool("simulate", "pack --scene " + scene + " --out " + out + " --quiet");
    CHECK(r.code != 0);
    CHECK(vc::testing::count_lines(r.err) == 1);
    CHECK(r.err.find(b.says) != std::string::npos);
    std::ifstream written(out);
    CHECK(!written.good());  // nothing written
  }
}

TEST_CASE("a shear box killed mid-run resumes bit for bit", "[blackbox][checkpoint][shear]") {
  // The images of the box above stand slid by D(t) at the checkpoint's time: the resumed run
  // must rebuild them there, springs across the sheared boundary included.
  const auto k = vc::testing::kill_and_resume(
      "shear",
      "[geometry]\nkind = \"shear\"\nbox = [8.0, 8.0, 8.0]\n"
      "[run]\ngravity = 0.0\nthreads = 2\n[shear]\nphi = 0.56\ngamma_dot = 40.0\n");
  vc::testing::check_same_bits(
      k.ref, k.out,
      {"/snapshots/position", "/snapshots/velocity", "/snapshots/angular_velocity",
       "/contacts/force", "/contacts/branch", "/monitor/kinetic_energy", "/monitor/coordination"});
  auto a = vc::h5::File::open(k.ref), b = vc::h5::File::open(k.out);
  CHECK(a.read<int64_t>("/contacts/j") == b.read<int64_t>("/contacts/j"));
  CHECK(a.read<uint64_t>("/contacts/offset").back() > 0);  // contacts were recorded
  vc::testing::remove_kill_resume(k);
}

TEST_CASE("the shear work is the contacts' dissipation in the steady state", "[physics][shear]") {
  // The work the sheared boundaries do, -sigma_xy gamma_dot V (contact and kinetic stress,
  // compression positive), leaves through the contacts: in the steady state the power of the
  // contact forces on the grains' relative motion, -sum F . (v_i - v_j) at the contact
  // point, averages to the rate at which normal damping and friction dissipate (the elastic
  // energy of the springs is stationary, its rate averages out). Both from the engine's state
  // every 200 steps, forces and velocities of one instant.
  using vc::testing::run_tool;
  const char* text =
      "[geometry]\nkind = \"shear\"\nbox = [10.0, 10.0, 10.0]\n[run]\ngravity = 0.0\n"
      "threads = 2\n[shear]\nphi = 0.57\ngamma_dot = 20.0\n";
  const std::string scene =
      vc::testing::write_file(vc::testing::tmp_path("shear", "eb.toml"), text);
  const std::string pack = vc::testing::tmp_path("shear", "eb_pack.h5");
  REQUIRE(run_tool("simulate", "pack --scene " + scene + " --out " + pack + " --quiet").code == 0);
  const vc::Scene s = vc::parse_scene(text);
  auto e = make_engine(s, read_init(pack));
  e->setup();
  const double d = 1e-3, L[3] = {10 * d, 10 * d, 10 * d}, gd = 20.0;
  e->step(static_cast<long>(2.0 / gd / e->dt()));  // a strain of 2: past the start
  const int K = 1000, blocks = 10;
  std::vector<double> D(K), W(K);
  std::vector<size_t> row;
  for (int k = 0; k < K; ++k) {
    e->step(199);
    e->record_next();
    e->step(1);
    const Particles& P = e->particles();
    const size_t n = P.n_real;
    row.assign(n, 0);
    for (size_t i = 0; i < n; ++i) row[P.id[i]] = i;
    double power = 0, sxy = 0;
    e->contacts().each([&](const ContactRecord* c, size_t m) {
      for (size_t q = 0; q < m; ++q) {
        const ContactRecord& r = c[q];
        const size_t a = row[r.i], b = row[r.j];
        // the partner's image across y (branch to its centre) moves faster by ky gamma_dot Ly
        const double ky = std::round((P.y[a] + r.branch[1] - P.y[b]) / L[1]);
        const double ra[3] = {r.point[0] - P.x[a], r.point[1] - P.y[a], r.point[2] - P.z[a]};
        const double rb[3] = {ra[0] - r.branch[0], ra[1] - r.branch[1], ra[2] - r.branch[2]};
        const double wa[3] = {P.wx[a], P.wy[a], P.wz[a]}, wb[3] = {P.wx[b], P.wy[b], P.wz[b]};
        const double va[3] = {P.vx[a], P.vy[a], P.vz[a]};
        const double vb[3] = {P.vx[b] + ky * gd * L[1], P.vy[b], P.vz[b]};
        for (int c0 = 0; c0 < 3; ++c0) {
          const int c1 = (c0 + 1) % 3, c2 = (c0 + 2) % 3;
          // F . (v_a - v_b) + (r_a x F) . w_a - (r_b x F) . w_b
          power += r.f[c0] * (va[c0] - vb[c0]) + (ra[c1] * r.f[c2] - ra[c2] * r.f[c1]) * wa[c0] -
                   (rb[c1] * r.f[c2] - rb[c2] * r.f[c1]) * wb[c0];
        }
        sxy -= r.f[0] * r.branch[1];
      }
    });
    // the kinetic stress about the imposed profile through the box's mean
    double my = 0, mv = 0;
    for (size_t i = 0; i < n; ++i) {
      my += P.y[i];
      mv += P.vx[i];
    }
    my /= n;
    mv /= n;
    for (size_t i = 0; i < n; ++i) sxy += P.mass[i] * (P.vx[i] - mv - gd * (P.y[i] - my)) * P.vy[i];
    D[k] = -power;
    W[k] = -sxy * gd;  // (sxy: sigma_xy V)
  }
  // means and their errors from blocks of 100 samples (a strain of 0.7 each: the samples
  // of one block are correlated, the blocks hardly)
  auto mean_se = [&](const std::vector<double>& x, double& m, double& se) {
    std::vector<double> b(blocks, 0.0);
    for (int k = 0; k < K; ++k) b[k * blocks / K] += x[k] * blocks / K;
    m = 0;
    for (double v : b) m += v / blocks;
    double v2 = 0;
    for (double v : b) v2 += (v - m) * (v - m);
    se = std::sqrt(v2 / (blocks - 1) / blocks);
  };
  // (both follow the same fluctuations of the flow: their difference is far less noisy than
  // either, and its error is the one that decides)
  std::vector<double> diff(K);
  for (int k = 0; k < K; ++k) diff[k] = D[k] - W[k];
  double dm, dse, wm, wse, xm, xse;
  mean_se(D, dm, dse);
  mean_se(W, wm, wse);
  mean_se(diff, xm, xse);
  INFO("dissipation " << dm << " +- " << dse << " W, shear work " << wm << " +- " << wse
                      << " W, difference " << xm << " +- " << xse << " W");
  REQUIRE(wm > 0);
  CHECK(xse < 0.01 * wm);  // the test can tell 3 %
  CHECK(std::fabs(xm) < 0.03 * wm);
  for (const auto& p : {scene, pack}) std::remove(p.c_str());
}
