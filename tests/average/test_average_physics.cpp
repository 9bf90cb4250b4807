// Physics tests of average on synthetic particle files with known fields.
#include <catch2/catch.hpp>

#include <map>

#include "helpers.hpp"

using namespace vt;
using vc::average::compute_fields;
using vc::average::Fields;
using vc::average::SnapshotData;

namespace {

// Interior bins: r range fully inside [r0, r1] by `margin`, z below the top bin.
template <class F>
void each_bin(const Fields& f, double r0, double r1, double zmax, F&& fn) {
  for (size_t ir = 0; ir < f.nr; ++ir)
    for (size_t iz = 0; iz < f.nz; ++iz)
      if (f.r_edges[ir] >= r0 && f.r_edges[ir + 1] <= r1 && f.z_edges[iz + 1] <= zmax) fn(ir, iz);
}

SnapshotData snapshot(double t, std::vector<double> pos, std::vector<double> vel) {
  SnapshotData s;
  s.time = t;
  s.position = std::move(pos);
  s.velocity = std::move(vel);
  return s;
}

// The fields of the samples file at path (bins of `bin` d, `blocks` error blocks); the samples
// file is removed.
Fields fields_of(const std::string& path, int blocks, double bin = 2.0) {
  auto p = params(path, bin);
  p.blocks = blocks;
  Fields f = compute_fields(p);
  std::remove(path.c_str());
  return f;
}

}  // namespace

TEST_CASE("regular lattice: phi = pi/6 up to a bounded bin-edge error", "[physics][average]") {
  // Touching spheres (d = a) on a simple cubic lattice: phi = pi/6. Random rotation and offset
  // of the lattice per snapshot make the expected volume in any bin exact; what is left is
  // (i) the flat-plane approximation of the r split (cap curvature, relative error below
  // R^2/(2 r Delta) <= 0.25/(2*6*2) ~ 1% at the innermost checked bin, much less outside) and
  // (ii) the sampling noise of 8 lattice placements. Centre-point binning would add a
  // layering error up to a/Delta = 50% in a single snapshot.
  Cell c;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0, 1);
  const double a = c.d, R = 0.5 * c.d;
  std::vector<double> radius;
  std::vector<std::vector<double>> all;
  for (int s = 0; s < 8; ++s)
    all.push_back(
        lattice(c, a, 5 * c.d, c.Ro - R, 2 * kPi * u(rng), a * u(rng), a * u(rng), 0, rng));
  // Different placements have slightly different counts: use one file per placement and
  // average the phi fields (equivalent to one file with 8 snapshots of equal N).
  std::map<size_t, double> phi_sum;
  double total_err = 0;
  Fields f0;
  for (int s = 0; s < 8; ++s) {
    const std::string path = tmp("lattice.h5");
    radius.assign(all[s].size() / 3, R);
    vc::average::write_samples(path, header(c), radius,
                               {snapshot(0, all[s], std::vector<double>(all[s].size(), 0.0))});
    Fields f = fields_of(path, 1);
    // Volume conservation: sum phi V over bins = N V_p exactly.
    double vol = 0;
    for (size_t ir = 0; ir < f.nr; ++ir)
      for (size_t iz = 0; iz < f.nz; ++iz) {
        double ph = at(f, "phi", ir, iz);
        if (std::isfinite(ph)) vol += ph * bin_volume(c, f, ir, iz);
      }
    total_err =
        std::max(total_err, std::fabs(vol / (radius.size() * 4.0 / 3.0 * kPi * R * R * R) - 1));
    for (size_t q = 0; q < f.nr * f.nz; ++q) phi_sum[q] += f.scalar["phi"][q] / 8;
    f0 = f;
  }
  CHECK(total_err < 1e-12);
  double worst = 0;
  int n = 0;
  each_bin(f0, 6 * c.d, c.Ro - 1.5 * c.d, c.H, [&](size_t ir, size_t iz) {
    const double phi = phi_sum[ir * f0.nz + iz];
    worst = std::max(worst, std::fabs(phi / (kPi / 6) - 1));
    ++n;
  });
  INFO("interior bins " << n << ", worst relative phi error " << worst);
  CHECK(n > 50);
  CHECK(worst < 0.01);
}

TEST_CASE("rigid rotation: v_theta = Omega r, T = 0, D = 0, gamma_dot = 0", "[physics][average]") {
  Cell c;
  std::mt19937 rng(2);
  const double Om = 2.0, dt = 0.01;
  auto pos0 = lattice(c, 1.05 * c.d, c.Ri, c.Ro - 0.5 * c.d, 0.3, 0.2e-3, 0.1e-3, 0.08 * c.d, rng);
  const size_t N = pos0.size() / 3;
  std::vector<double> radius(N);
  std::uniform_real_distribution<double> ur(0.4 * c.d, 0.5 * c.d);
  for (auto& r : radius) r = ur(rng);
  std::vector<SnapshotData> snaps;
  for (int s = 0; s < 5; ++s) {
    const double ang = Om * dt * s, ca = std::cos(ang), sa = std::sin(ang);
    std::vector<double> pos(pos0.size());
    for (size_t p = 0; p < N; ++p) {
      pos[3 * p] = ca * pos0[3 * p] - sa * pos0[3 * p + 1];
      pos[3 * p + 1] = sa * pos0[3 * p] + ca * pos0[3 * p + 1];
      pos[3 * p + 2] = pos0[3 * p + 2];
    }
    auto vel = velocities(pos, [&](const double* x, double* v) {
      v[0] = -Om * x[1];
      v[1] = Om * x[0];
      v[2] = 0;
    });
    snaps.push_back(snapshot(dt * s, pos, vel));
  }
  const std::string path = tmp("rigid.h5");
  vc::average::write_samples(path, header(c), radius, snaps);
  Fields f = fields_of(path, 5);
  int n = 0;
  const double vref = Om * c.Ro;
  each_bin(f, c.Ri + 1e-9, c.Ro, c.H, [&](size_t ir, size_t iz) {
    if (f.n_particles[ir * f.nz + iz] < 100) return;
    ++n;
    // The mean over a bin sits at its volume-weighted mean radius, within Delta^2/(12 r) of
    // the centre for a uniform packing: relative 1% bounds it with lattice noise.
    CHECK(at(f, "v_theta", ir, iz) / (Om * f.r[ir]) == Approx(1.0).margin(0.01));
    CHECK(std::fabs(at(f, "v_r", ir, iz)) < 1e-12 * vref);
    CHECK(std::fabs(at(f, "v_z", ir, iz)) < 1e-12 * vref);
    CHECK(at(f, "T", ir, iz) < 1e-12 * vref * vref);
    CHECK(at(f, "gamma_dot", ir, iz) < 1e-9 * Om);
    CHECK(std::fabs(at(f, "gamma_dot_v", ir, iz)) < 1e-9 * Om);
    for (int u = 0; u < 3; ++u)
      for (int v = 0; v < 3; ++v) CHECK(std::fabs(tens(f, "D", ir, iz, u, v)) < 1e-9 * Om);
    CHECK(std::fabs(tens(f, "sigma_kinetic", ir, iz, 1, 1)) < 1e-12 * 2400 * vref * vref);
  });
  CHECK(n > 20);
}

namespace {
// Couette field v_theta = A r + B / r with v(Ro) = 0: -r d(v/r)/dr = 2B/r^2.
struct Couette {
  double B, A;
  Couette(double Ri, double Ro, double vin)
      : B(vin * Ri / (1 - Ri * Ri / (Ro * Ro))), A(-B / (Ro * Ro)) {}
  double v(double r) const { return A * r + B / r; }
  double gdot(double r) const { return 2 * B / (r * r); }
};

Fields couette_fields(const Cell& c, const Couette& cf, double bin, int S, unsigned seed,
                      double noise = 0, int blocks = 10) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 1);
  std::vector<std::vector<double>> ps;
  size_t N = 0;
  for (int s = 0; s < S; ++s) {
    ps.push_back(lattice(c, 1.05 * c.d, c.Ri, c.Ro - 0.5 * c.d, 2 * kPi * u(rng), c.d * u(rng),
                         c.d * u(rng), 0.1 * c.d, rng));
    N = N == 0 ? ps.back().size() / 3 : std::min(N, ps.back().size() / 3);
  }
  const std::string path = tmp("couette_" + std::to_string(seed) + ".h5");
  std::vector<double> radius(N, 0.45 * c.d);
  vc::average::SamplesWriter w(path, header(c), radius);
  for (int s = 0; s < S; ++s) {
    // Equal N per snapshot: drop a random subset of the surplus rows (keeps uniform density).
    auto& pos = ps[s];
    while (pos.size() > 3 * N) {
      size_t k = static_cast<size_t>(u(rng) * (pos.size() / 3)) % (pos.size() / 3);
      for (int a = 0; a < 3; ++a) pos[3 * k + a] = pos[pos.size() - 3 + a];
      pos.resize(pos.size() - 3);
    }
    auto vel = velocities(pos, azimuthal([&](double r) { return cf.v(r); }));
    if (noise > 0)
      for (auto& v : vel) v += noise * g(rng);
    SnapshotData sd;
    sd.time = 0.05 * s;
    sd.position = pos;
    sd.velocity = vel;
    w.add(sd);
  }
  w.close();
  return fields_of(path, blocks, bin);
}
}  // namespace

TEST_CASE("Couette v_theta(r): both shear-rate estimators give -r d(v/r)/dr",
          "[physics][average]") {
  Cell c;
  Couette cf(c.Ri, c.Ro, 0.05);
  Fields f = couette_fields(c, cf, 2.0, 6, 3);
  int n = 0;
  double worst_v = 0, worst_p = 0;
  each_bin(f, c.Ri + 1.9 * c.d, c.Ro - 2 * c.d, c.H, [&](size_t ir, size_t iz) {
    const double r = f.r[ir], g = cf.gdot(r), h = f.r_edges[ir + 1] - f.r_edges[ir];
    // Centred differences of v/r = A + B/r^2: truncation 2 h^2/r^2, plus 1% for the packing.
    const double tol_v = 2 * h * h / (r * r) + 0.01;
    const double ev = std::fabs(at(f, "gamma_dot_v", ir, iz) / g - 1);
    // Pair estimator: the least-squares gradient is exact for a linear field; the curvature of
    // v(r) over pairs up to 2d apart and the finite pair sample leave a few percent.
    const double ep = std::fabs(at(f, "gamma_dot", ir, iz) / g - 1);
    worst_v = std::max(worst_v, ev / tol_v);
    worst_p = std::max(worst_p, ep);
    CHECK(ev < tol_v);
    CHECK(ep < 0.05);
    // D is a pure r-theta shear: D_rtheta = -gamma_dot/2.
    CHECK(tens(f, "D", ir, iz, 0, 1) / g == Approx(-0.5).margin(0.03));
    CHECK(std::fabs(tens(f, "D", ir, iz, 0, 0)) < 0.03 * g);
    ++n;
  });
  INFO("bins " << n << " worst gamma_dot_v error / tolerance " << worst_v << ", worst pair error "
               << worst_p);
  CHECK(n > 20);
  WARN("Couette: worst gamma_dot_v err/tol " << worst_v << ", worst pair-estimator rel. err "
                                             << worst_p);
}

TEST_CASE(
    "Gaussian velocity noise: T recovered within its standard error; sigma_kin = rho phi <v'v'>",
    "[physics][average]") {
  Cell c;
  Couette cf(c.Ri, c.Ro, 0.05);
  const double s = 0.004;  // m/s per component
  Fields f = couette_fields(c, cf, 2.0, 20, 4, s, 10);
  int n = 0;
  double chi2 = 0, worst_z = 0;
  const double rho = 2400;
  each_bin(f, c.Ri + 1e-9, c.Ro - 1e-9, c.H, [&](size_t ir, size_t iz) {
    const size_t q = ir * f.nz + iz;
    if (f.n_particles[q] < 500) return;
    const double T = at(f, "T", ir, iz), se = f.stderr_.at("T")[q];
    const double z = (T - s * s) / se;
    chi2 += z * z;
    worst_z = std::max(worst_z, std::fabs(z));
    ++n;
    CHECK(se < 0.05 * s * s);  // the error bar is informative
    CHECK(std::fabs(z) < 4.0);
    // Kinetic stress: rho_p phi <v'v'>; its trace/3 is rho_p phi T exactly.
    const double phi = at(f, "phi", ir, iz);
    double tr = 0;
    for (int a = 0; a < 3; ++a) tr += tens(f, "sigma_kinetic", ir, iz, a, a);
    CHECK(tr / 3 == Approx(rho * phi * T).epsilon(1e-12));
    for (int a = 0; a < 3; ++a) {
      CHECK(tens(f, "sigma_kinetic", ir, iz, a, a) == Approx(rho * phi * s * s).epsilon(0.08));
      for (int b = 0; b < 3; ++b)
        if (a != b)
          CHECK(std::fabs(tens(f, "sigma_kinetic", ir, iz, a, b)) < 0.08 * rho * phi * s * s);
    }
  });
  INFO("bins " << n << " mean z^2 " << chi2 / n << " worst |z| " << worst_z);
  CHECK(n > 20);
  // Block errors are honest: the mean squared z-score is about 1 (10 blocks: loose bounds).
  CHECK(chi2 / n > 0.3);
  CHECK(chi2 / n < 2.5);
}

namespace {
// Pairs placed wholly inside bins, so each bin's contact stress is known exactly.
struct ContactSet {
  std::vector<double> pos, radius;
  SnapshotData snap;
};

// In every bin: `m` pair contacts along n1 = (e_r + e_theta)/sqrt2 with compressive force f,
// `m` along n2 = (e_r - e_theta)/sqrt2 with force s2*f (s2 = +1 compressive, -1 tensile) and
// (walls) one contact with the bottom wall below a particle, branch -lw e_z, force fw e_z.
// The bins a pair set fills: outside the vane and at least 1.5 d wide.
bool holds_pairs(const Fields& g, const Cell& c, size_t ir) {
  return g.r[ir] >= c.Ri && g.r_edges[ir + 1] - g.r_edges[ir] >= 1.5 * c.d;
}

ContactSet pair_contacts(const Fields& grid, const Cell& c, int m, double f, double s2, double L,
                         double fw, double lw) {
  ContactSet cs;
  auto add_particle = [&](double x, double y, double z) {
    cs.pos.insert(cs.pos.end(), {x, y, z});
    cs.radius.push_back(0.3 * c.d);
    return static_cast<int64_t>(cs.radius.size() - 1);
  };
  for (size_t ir = 0; ir < grid.nr; ++ir)
    for (size_t iz = 0; iz < grid.nz; ++iz) {
      if (!holds_pairs(grid, c, ir)) continue;
      const double r = grid.r[ir], z = grid.z[iz];
      for (int k = 0; k < m; ++k) {
        const double th = c.alpha * (k + 0.5) / m;
        const double er[2] = {std::cos(th), std::sin(th)}, et[2] = {-er[1], er[0]};
        for (int which = 0; which < 2; ++which) {
          const double sg = which == 0 ? 1 : -1, fs = which == 0 ? 1 : s2;
          const double n[3] = {(er[0] + sg * et[0]) / std::sqrt(2.0),
                               (er[1] + sg * et[1]) / std::sqrt(2.0), 0};
          // Segment centred on (r, th, z): start = centre - L/2 n.
          const double x0 = r * er[0] - 0.5 * L * n[0], y0 = r * er[1] - 0.5 * L * n[1];
          int64_t i = add_particle(x0, y0, z);
          int64_t j = add_particle(x0 + L * n[0], y0 + L * n[1], z);
          cs.snap.ci.push_back(i);
          cs.snap.cj.push_back(j);
          for (int a = 0; a < 3; ++a) {
            cs.snap.branch.push_back(L * n[a]);
            cs.snap.force.push_back(-fs * f * n[a]);  // force on i from j
          }
        }
      }
      if (fw != 0) {
        int64_t i = add_particle(r, 0.0, z);  // theta = 0
        cs.snap.ci.push_back(i);
        cs.snap.cj.push_back(-1);  // wall 0 (bottom)
        cs.snap.branch.insert(cs.snap.branch.end(), {0, 0, -lw});
        cs.snap.force.insert(cs.snap.force.end(), {0, 0, fw});
      }
    }
  cs.snap.position = cs.pos;
  cs.snap.velocity.assign(cs.pos.size(), 0.0);
  return cs;
}

Fields contact_fields(const Cell& c, int m, double f, double s2, double L, double fw, double lw,
                      const std::string& stem) {
  // A first pass on a dummy file gives the grid the real file will have (same cell).
  const std::string path = tmp(stem);
  std::vector<double> one{0.5 * (c.Ri + c.Ro), 0, 0.5 * c.H};
  vc::average::write_samples(path, header(c), {0.3 * c.d}, {snapshot(0, one, {0, 0, 0})});
  Fields g = fields_of(path, 1);
  ContactSet cs = pair_contacts(g, c, m, f, s2, L, fw, lw);
  SnapshotData s2snap = cs.snap;
  s2snap.time = 1.0;
  vc::average::write_samples(path, header(c), cs.radius, {cs.snap, s2snap});
  return fields_of(path, 1);
}

// Calls fn(ir, iz, V) for every bin (of volume V) that pair_contacts fills.
template <class F>
void each_pair_bin(const Fields& f, const Cell& c, F&& fn) {
  for (size_t ir = 0; ir < f.nr; ++ir)
    for (size_t iz = 0; iz < f.nz; ++iz)
      if (holds_pairs(f, c, ir)) fn(ir, iz, bin_volume(c, f, ir, iz));
}
}  // namespace

TEST_CASE("static contacts: contact stress and P exact; pure shear: tau exact, P = 0",
          "[physics][average]") {
  Cell c;
  c.H = 10e-3;
  const int m = 7;
  const double f = 0.01, L = 0.8 * c.d, fw = 0.02, lw = 0.4 * c.d;
  SECTION("compressive set with wall contacts") {
    Fields F = contact_fields(c, m, f, +1, L, fw, lw, "static.h5");
    int n = 0;
    each_pair_bin(F, c, [&](size_t ir, size_t iz, double V) {
      // n1 n1 + n2 n2 = e_r e_r + e_theta e_theta: sigma_rr = sigma_tt = m f L / V.
      const double s_rt = m * f * L / V, s_zz = fw * lw / V;
      CHECK(tens(F, "sigma_contact", ir, iz, 0, 0) == Approx(s_rt).epsilon(1e-10));
      CHECK(tens(F, "sigma_contact", ir, iz, 1, 1) == Approx(s_rt).epsilon(1e-10));
      CHECK(tens(F, "sigma_contact", ir, iz, 2, 2) == Approx(s_zz).epsilon(1e-10));
      CHECK(std::fabs(tens(F, "sigma_contact", ir, iz, 0, 1)) < 1e-10 * s_rt);
      CHECK(at(F, "P", ir, iz) == Approx((2 * s_rt + s_zz) / 3).epsilon(1e-10));
      CHECK(at(F, "P", ir, iz) > 0);  // compression positive
      CHECK(at(F, "sigma_zz", ir, iz) == Approx(s_zz).epsilon(1e-10));
      CHECK(tens(F, "sigma_kinetic", ir, iz, 0, 0) == 0.0);
      ++n;
    });
    CHECK(n > 30);
  }
  SECTION("pure shear set") {
    Fields F = contact_fields(c, m, f, -1, L, 0, 0, "shear.h5");
    int n = 0;
    each_pair_bin(F, c, [&](size_t ir, size_t iz, double V) {
      // n1 n1 - n2 n2 = e_r e_theta + e_theta e_r: sigma_rtheta = m f L / V, P = 0.
      const double s = m * f * L / V;
      CHECK(tens(F, "sigma", ir, iz, 0, 1) == Approx(s).epsilon(1e-10));
      CHECK(tens(F, "sigma", ir, iz, 1, 0) == Approx(s).epsilon(1e-10));
      CHECK(std::fabs(at(F, "P", ir, iz)) < 1e-10 * s);
      CHECK(at(F, "tau", ir, iz) == Approx(s).epsilon(1e-10));
      CHECK(std::isnan(at(F, "mu", ir, iz)));  // P = 0: mu undefined, not inf
      ++n;
    });
    CHECK(n > 30);
  }
}

TEST_CASE("compressed lattice: isotropic contact stress f/a^2 in the bulk, trace conserved",
          "[physics][average]") {
  // Touching spheres on a simple cubic lattice (a = d), every +x, +y, +z neighbour pair in
  // contact with compressive force f, bottom layer on the bottom wall: sigma = f/a^2 I.
  Cell c;
  c.H = 10e-3;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  const double a = c.d, f = 0.01;
  auto pos = lattice(c, a, 5 * c.d, c.Ro - 0.5 * a, 0.0, 0.5 * a, 0.5 * a, 0, rng);
  const size_t N = pos.size() / 3;
  std::map<std::tuple<long, long, long>, long> idx;
  auto key = [&](size_t p) {
    return std::make_tuple(std::lround(pos[3 * p] / a - 0.5), std::lround(pos[3 * p + 1] / a - 0.5),
                           std::lround(pos[3 * p + 2] / a - 0.5));
  };
  for (size_t p = 0; p < N; ++p) idx[key(p)] = static_cast<long>(p);
  SnapshotData s = snapshot(0, pos, std::vector<double>(pos.size(), 0.0));
  double trace_sum = 0;
  for (size_t p = 0; p < N; ++p) {
    auto [i, j, k] = key(p);
    const long nb[3][3] = {{i + 1, j, k}, {i, j + 1, k}, {i, j, k + 1}};
    for (int dir = 0; dir < 3; ++dir) {
      auto it = idx.find(std::make_tuple(nb[dir][0], nb[dir][1], nb[dir][2]));
      if (it == idx.end()) continue;
      s.ci.push_back(static_cast<int64_t>(p));
      s.cj.push_back(it->second);
      for (int q = 0; q < 3; ++q) {
        s.branch.push_back(q == dir ? a : 0.0);
        s.force.push_back(q == dir ? -f : 0.0);
      }
      trace_sum += f * a;
    }
    if (k == 0) {
      s.ci.push_back(static_cast<int64_t>(p));
      s.cj.push_back(-1);
      s.branch.insert(s.branch.end(), {0, 0, -0.5 * a});
      s.force.insert(s.force.end(), {0, 0, f});
      trace_sum += f * 0.5 * a;
    }
  }
  const std::string path = tmp("clattice.h5");
  vc::average::write_samples(path, header(c), std::vector<double>(N, 0.5 * a), {s});
  Fields F = fields_of(path, 1);
  double tr = 0, worst = 0;
  for (size_t ir = 0; ir < F.nr; ++ir)
    for (size_t iz = 0; iz < F.nz; ++iz) {
      const double P = at(F, "P", ir, iz);
      if (std::isfinite(P)) tr += 3 * P * bin_volume(c, F, ir, iz);
    }
  CHECK(tr == Approx(trace_sum).epsilon(1e-10));  // sum over bins of tr(sigma) V = sum F.l
  int n = 0;
  each_bin(F, 7 * c.d, c.Ro - 2 * c.d, c.H - 2 * c.d, [&](size_t ir, size_t iz) {
    // One lattice placement: the count of lattice lines crossing an annular bin fluctuates
    // by about sqrt(perimeter/a) ~ 3% of the bin's line count at Delta = 2d.
    worst = std::max(worst, std::fabs(at(F, "P", ir, iz) * a * a / f - 1));
    CHECK(at(F, "P", ir, iz) * a * a / f == Approx(1.0).margin(0.05));
    CHECK(at(F, "tau", ir, iz) * a * a / f < 0.05);
    ++n;
  });
  CHECK(n > 30);
  WARN("compressed lattice: worst relative P error " << worst << " over " << n << " bins");
}

TEST_CASE("bin size 1.2 d and 2 d agree where the field is smooth (Appendix C)",
          "[physics][average]") {
  Cell c;
  Couette cf(c.Ri, c.Ro, 0.05);
  Fields f2 = couette_fields(c, cf, 2.0, 8, 6, 0, 4);
  Fields f1 = couette_fields(c, cf, 1.2, 8, 6, 0, 4);
  // Depth-averaged radial profiles in the bulk, compared at the 2 d bins by interpolation.
  auto profile = [&](const Fields& f, const std::string& n) {
    std::vector<double> v(f.nr, 0.0);
    for (size_t ir = 0; ir < f.nr; ++ir) {
      int k = 0;
      for (size_t iz = 0; iz < f.nz; ++iz)
        if (f.z_edges[iz] >= 2 * c.d && f.z_edges[iz + 1] <= c.H - 2 * c.d) {
          v[ir] += at(f, n, ir, iz);
          ++k;
        }
      v[ir] /= k;
    }
    return v;
  };
  for (const char* name : {"phi", "v_theta", "gamma_dot_v"}) {
    auto p2 = profile(f2, name), p1 = profile(f1, name);
    double worst = 0;
    for (size_t ir = 0; ir < f2.nr; ++ir) {
      const double r = f2.r[ir];
      if (r < c.Ri + 2 * c.d || r > c.Ro - 2 * c.d) continue;
      size_t k = 0;
      while (k + 2 < f1.nr && f1.r[k + 1] < r) ++k;
      const double t = (r - f1.r[k]) / (f1.r[k + 1] - f1.r[k]);
      const double v1 = (1 - t) * p1[k] + t * p1[k + 1];
      const double scale = std::string(name) == "gamma_dot_v" ? cf.gdot(r) : std::fabs(p2[ir]);
      worst = std::max(worst, std::fabs(v1 - p2[ir]) / scale);
    }
    INFO(name << " worst relative difference " << worst);
    // phi: packing noise of 8 placements at 1.2 d; v_theta: mean over different r ranges;
    // gamma_dot_v: truncation 2h^2/r^2 differs between the two spacings.
    CHECK(worst < 0.03);
  }
}
