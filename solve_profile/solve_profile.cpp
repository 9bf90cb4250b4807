// solve_profile stage: DEM profile input, problem set-up, output files (see solve_profile.hpp).
#include "solve_profile.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>

#include "atomic.hpp"
#include "closures.hpp"
#include "error.hpp"
#include "fields_file.hpp"
#include "format.hpp"
#include "h5.hpp"
#include "layout.hpp"
#include "provenance.hpp"
#include "scene.hpp"

namespace vc::solve_profile {

namespace L = vc::layout;
namespace pf = vc::profile;

namespace {

/// Linear interpolation in a table sorted by x, constant beyond its ends.
double interp(const std::vector<double>& x, const std::vector<double>& y, double at) {
  if (at <= x.front()) return y.front();
  if (at >= x.back()) return y.back();
  const size_t k = size_t(std::upper_bound(x.begin(), x.end(), at) - x.begin());
  const double t = (at - x[k - 1]) / (x[k] - x[k - 1]);
  return (1 - t) * y[k - 1] + t * y[k];
}

}  // namespace

DemProfile read_dem_profile(const std::string& path, double depth, double zmin, double zmax,
                            bool need_phi) {
  const FieldsFile f = FieldsFile::open(path);
  namespace S = L::fields::scalar;
  DemProfile p;
  p.d = f.attr(L::samples::attr_d_mean);
  if (!(p.d > 0)) throw Error(path + ": /: d_mean must be positive");
  p.Ri = f.attr(L::samples::attr_Ri) / p.d;
  p.Ro = f.attr(L::samples::attr_Ro) / p.d;
  p.omega = f.attr(L::samples::attr_omega);
  p.bed_height = f.attr(L::samples::attr_bed_height) / p.d;
  if (f.has_scene()) {
    p.scene = f.scene_toml();
    try {
      const Scene s = parse_scene(p.scene);
      p.e = s.material.restitution;
      p.mu_p = s.material.friction;
      p.Hm = s.geometry.Hm;
      // the scene's own rows (analysis.profile_zmin..profile_zmax) unless the call chose
      if (depth < 0 && zmin < 0 && zmax < 0 && s.analysis.profile_zmin >= 0) {
        zmin = s.analysis.profile_zmin;
        zmax = s.analysis.profile_zmax;
      }
    } catch (const std::exception&) {
      // keep the defaults of the paper's glass beads (DemProfile); the scene text is still
      // copied as provenance
    }
  }
  f.require(L::fields::grid_r, "for the radial bins");
  f.require(L::fields::grid_z, "for the analysis depth");
  f.require_scalar(S::v_theta, "for the shear rate of Eq. 45");
  f.require_scalar(S::T, "for the DEM temperature and T_inner");
  f.require(L::fields::valid, "to select valid bins");
  if (need_phi) f.require_scalar(S::phi, "by --model full");
  const std::vector<double>& r = f.r();
  const std::vector<double>& z = f.z();
  const size_t nr = r.size(), nz = z.size();
  // The bins where the mean velocity and phi (group density) and T (kinetic) are valid,
  // sheared or not: Eq. 45 holds across the whole gap.
  const std::vector<uint8_t> valid =
      f.valid({L::fields::group::density, L::fields::group::kinetic});
  const std::vector<double> v = f.scalar(S::v_theta);
  const std::vector<double> T = f.scalar(S::T);
  std::vector<double> phi;
  if (need_phi) phi = f.scalar(S::phi);
  std::vector<double> v_se, T_se;
  const bool have_se = f.has_stderr(S::v_theta) && f.has_stderr(S::T);
  if (have_se) {
    v_se = f.scalar_stderr(S::v_theta);
    T_se = f.scalar_stderr(S::T);
  }
  p.have_err = have_se;

  // Rows of the analysis depth.
  std::vector<size_t> rows;
  if (zmin >= 0 || zmax >= 0) {
    if (!(zmin >= 0 && zmax > zmin)) throw Error("need 0 <= --zmin < --zmax (in d)");
    for (size_t j = 0; j < nz; ++j)
      if (z[j] / p.d >= zmin - 1e-9 && z[j] / p.d <= zmax + 1e-9) rows.push_back(j);
    if (rows.empty())
      throw Error(path + ": no bin row between z = " + num(zmin, 6) + " d and " + num(zmax, 6) +
                  " d");
  } else {
    if (depth < 0) depth = p.Hm;
    const double zt = p.bed_height - depth;  // / d, height of the requested depth
    if (zt < 0 || depth < 0)
      throw Error(path + ": depth " + num(depth, 6) + " d lies below the bottom (bed height " +
                  num(p.bed_height, 6) + " d)");
    double best = INFINITY;
    for (size_t j = 0; j < nz; ++j) best = std::min(best, std::fabs(z[j] / p.d - zt));
    for (size_t j = 0; j < nz; ++j)
      if (std::fabs(z[j] / p.d - zt) <= best + 1e-9) rows.push_back(j);
    double dz = nz > 1 ? std::fabs(z[1] - z[0]) / p.d : 2.0;
    if (best > dz)
      throw Error(path + ": no bin row near depth " + num(depth, 6) + " d (z = " + num(zt, 6) +
                  " d)");
  }
  for (size_t j : rows) p.z_rows.push_back(z[j] / p.d);

  // Average the valid bins of the selected rows, per radial bin in [Ri, Ro].
  for (size_t i = 0; i < nr; ++i) {
    const double ri = r[i] / p.d;
    if (ri < p.Ri - 1e-9 || ri > p.Ro + 1e-9) continue;
    double sv = 0, sT = 0, sphi = 0, ev = 0, eT = 0;
    int m = 0;
    for (size_t j : rows) {
      const size_t k = i * nz + j;
      if (!valid[k] || !std::isfinite(v[k]) || !std::isfinite(T[k])) continue;
      if (need_phi && !std::isfinite(phi[k])) continue;
      sv += v[k];
      sT += T[k];
      if (need_phi) sphi += phi[k];
      if (have_se) {
        ev += v_se[k] * v_se[k];
        eT += T_se[k] * T_se[k];
      }
      ++m;
    }
    if (m == 0) continue;
    p.r.push_back(ri);
    p.v.push_back(sv / m);
    p.T.push_back(sT / m);
    if (need_phi) p.phi.push_back(sphi / m);
    p.v_err.push_back(have_se ? std::sqrt(ev) / m : 0.0);
    p.T_err.push_back(have_se ? std::sqrt(eT) / m : 0.0);
  }
  if (p.r.size() < 3)
    throw Error(path + ": fewer than 3 valid radial bins between Ri and Ro at the analysis depth");
  // Standard errors are usable as weights only if every one is positive.
  for (size_t k = 0; k < p.r.size() && p.have_err; ++k)
    if (!(p.T_err[k] > 0 && p.v_err[k] > 0 && std::isfinite(p.T_err[k]) &&
          std::isfinite(p.v_err[k])))
      p.have_err = false;
  return p;
}

namespace {

// What run() has decided before it solves: the problem, the DEM profile (if any), the scene
// of the outputs, the closure constants, and where L~ came from.
struct Setup {
  pf::ProfileProblem pr;
  DemProfile dem;
  std::string scene_toml;
  double e = -1, mu_p = -1;
  double cl_a = 0, cl_b = 0;
  std::string L_source;
  bool full = false, no_dem = false;
};

void check_params(const Params& a) {
  if (a.out.empty()) throw Error("--out is required");
  if (a.model != "simple" && a.model != "full")
    throw Error("--model must be simple or full (got '" + a.model + "')");
  if (a.fit_L && a.model == "full") throw Error("--fit-L applies to --model simple (Eq. 45)");
  if (a.fields.empty() && a.fit_L) throw Error("--fit-L needs DEM data (--fields)");
  if (!a.fields.empty() && !a.velocity_coeffs.empty())
    throw Error("give either --fields or --velocity-coeffs, not both");
  if (a.DT <= 0 || !std::isfinite(a.DT))
    throw Error("--DT must be positive (got " + num(a.DT, 6) + ")");
  if (a.L <= 0 || !std::isfinite(a.L))
    throw Error("--L must be positive (got " + num(a.L, 6) + ")");
  if (a.n < 0 || a.n == 1) throw Error("--n must be >= 2");
}

// closures.h5: L~ of the fit (unless --L), a and b for the full model
void read_closures(const Params& a, Setup& S) {
  pf::ProfileProblem& pr = S.pr;
  std::string& L_source = S.L_source;
  double &cl_a = S.cl_a, &cl_b = S.cl_b;
  if (!a.closures.empty()) {
    h5::File c = h5::File::open(a.closures);
    require_schema(c, L::closures::schema);
    const char* Tg = L::closures::temperature;
    const char* Vg = L::closures::viscosity;
    if (!a.L_given && c.exists(Tg) && c.has_attr(Tg, L::closures::attr_L_tilde)) {
      pr.L = c.attr_double(Tg, L::closures::attr_L_tilde);
      L_source = a.closures;
      if (!(pr.L > 0) || !std::isfinite(pr.L))
        throw Error(a.closures + ": " + Tg + ": " + L::closures::attr_L_tilde + " is not positive");
    }
    if (c.exists(Vg) && c.has_attr(Vg, L::closures::attr_viscosity_a) &&
        c.has_attr(Vg, L::closures::attr_viscosity_b)) {
      cl_a = c.attr_double(Vg, L::closures::attr_viscosity_a);
      cl_b = c.attr_double(Vg, L::closures::attr_viscosity_b);
    }
  }
}

// The problem without DEM data: the velocity coefficients, the cell and T at the inner edge
// from the options.
void problem_without_dem(const Params& a, Setup& S) {
  pf::ProfileProblem& pr = S.pr;
  double &e = S.e, &mu_p = S.mu_p;
  if (a.velocity_coeffs.size() != 3)
    throw Error(
        "without --fields give --velocity-coeffs c0,c1,c2 --vref V "
        "--Ri RI --Ro RO --d D --T-inner T0");
  if (a.vref < 0 || a.Ri < 0 || a.Ro < 0 || a.d < 0 || a.T_inner < 0)
    throw Error(
        "the no-DEM form needs --vref, --Ri, --Ro, --d and --T-inner "
        "(all >= 0)");
  pr.vel = {a.velocity_coeffs[0], a.velocity_coeffs[1], a.velocity_coeffs[2], a.vref};
  pr.Ri = a.Ri;
  pr.Ro = a.Ro;
  pr.d = a.d;
  pr.T_inner = a.T_inner;
  Scene s;
  s.geometry.Ri = a.Ri;
  s.geometry.Ro = a.Ro;
  s.particles.d_mean = a.d;
  if (e >= 0) s.material.restitution = e;
  if (mu_p >= 0) s.material.friction = mu_p;
  S.scene_toml = to_toml(s);
  if (e < 0) e = s.material.restitution;
  if (mu_p < 0) mu_p = s.material.friction;
}

// The problem of a DEM profile: its cell, its smoothed shear rate, its T at Ri + d.
void problem_from_dem(const Params& a, Setup& S) {
  pf::ProfileProblem& pr = S.pr;
  DemProfile& dem = S.dem;
  double &e = S.e, &mu_p = S.mu_p;
  dem = read_dem_profile(a.fields, a.depth, a.zmin, a.zmax, S.full && a.phi < 0);
  S.scene_toml = dem.scene;
  pr.Ri = dem.Ri;
  pr.Ro = dem.Ro;
  pr.d = dem.d;
  if (!(dem.omega > 0)) throw Error(a.fields + ": /: omega must be positive for a shear profile");
  // Smooth shear rate: the exp-quadratic velocity fit of docs/DESIGN.md §7 with vref = Omega Ri.
  pr.vel =
      pf::velocity_coeffs_from_dem(dem.r, dem.v, dem.have_err ? dem.v_err : std::vector<double>{},
                                   dem.Ri, dem.Ro, dem.omega * dem.Ri * dem.d);
  pr.r_dem = dem.r;
  pr.T_dem = dem.T;
  if (dem.have_err) pr.T_dem_err = dem.T_err;
  if (a.T_inner >= 0) {
    pr.T_inner = a.T_inner;
  } else {
    // The DEM layer at Ri + d (paper section 6.3): linear interpolation between bin centres;
    // a first bin centred further out than one bin width is an error.
    const double at = dem.Ri + 1.0;
    const double bin = dem.r.size() > 1 ? dem.r[1] - dem.r[0] : 2.0;
    if (at < dem.r.front() - bin)
      throw Error(a.fields + ": no valid DEM bin near Ri + d (first at r = " +
                  num(dem.r.front(), 6) + " d); give --T-inner");
    pr.T_inner = interp(dem.r, dem.T, at);
    if (!(pr.T_inner >= 0)) throw Error(a.fields + ": DEM T at Ri + d is negative");
  }
  if (e < 0) e = dem.e;
  if (mu_p < 0) mu_p = dem.mu_p;
}

// The full model (Eq. 21 with Eqs. 22, 27, 43, 44): the closures of phi(r).
void full_model(const Params& a, Setup& S) {
  pf::ProfileProblem& pr = S.pr;
  closures::ClosureParams cp;
  cp.e = S.e;
  cp.mu_p = S.mu_p;
  cp.phi_c = a.phi_c;
  cp.a = S.cl_a;
  cp.b = S.cl_b;
  cp.set = closures::parse_closure_set(a.closure_set.c_str());
  closures::validate(cp);
  std::vector<double> rr, ph;
  if (a.phi >= 0) {
    rr = {pr.Ri, pr.Ro};
    ph = {a.phi, a.phi};
  } else if (!S.no_dem) {
    rr = S.dem.r;
    ph = S.dem.phi;
  } else {
    throw Error("--model full without --fields needs --phi");
  }
  // phi(r): linear between the DEM bin centres, constant beyond the first and last.
  auto phi_at = [rr, ph](double r) { return interp(rr, ph, r); };
  const double sink_e = 1.0 - closures::e_eff(cp);
  pr.model = pf::Model::full;
  pr.full.J = [cp, phi_at](double r) { return closures::J(phi_at(r), cp); };
  pr.full.K_T = [cp, phi_at](double r) { return closures::k_over_eta(phi_at(r), cp); };
  pr.full.sink = [cp, phi_at, sink_e](double r) {
    return sink_e / closures::correlation_length(phi_at(r), cp);
  };
}

// profile.h5: the profile, the DEM's T beside it, and every choice that made it.
void write_profile(const Params& a, const Setup& S, const pf::ProfileSolution& s,
                   const pf::LFit& lf) {
  const char* tool = "solve_profile";
  const pf::ProfileProblem& pr = S.pr;
  const bool full = S.full, no_dem = S.no_dem;
  const double e = S.e, mu_p = S.mu_p;
  const std::string& L_source = S.L_source;
  const DemProfile& dem = S.dem;
  const std::string& scene_toml = S.scene_toml;
  AtomicOutput out(a.out);
  {
    h5::File f = h5::File::create(out.tmp_path());
    write_provenance(f, L::profile::schema, tool, scene_toml);
    std::vector<double> rm(s.r_over_d.size());
    for (size_t i = 0; i < rm.size(); ++i) rm[i] = s.r_over_d[i] * pr.d;
    f.write(L::profile::r, rm);
    f.write(L::profile::T, s.T);
    if (!pr.r_dem.empty()) {
      std::vector<double> rd(pr.r_dem.size()), Tm(pr.r_dem.size());
      for (size_t k = 0; k < rd.size(); ++k) {
        rd[k] = pr.r_dem[k] * pr.d;
        Tm[k] = pf::interpolate(s, pr.r_dem[k]);
      }
      f.write(L::profile::r_dem, rd);
      f.write(L::profile::T_dem, pr.T_dem);
      f.write(L::profile::T_at_dem, Tm);
      if (!pr.T_dem_err.empty()) f.write(L::profile::T_dem_err, pr.T_dem_err);
    }
    f.set_attr("/", "model", a.model);
    f.set_attr("/", "equation",
               std::string(full ? "Eq. 21 with Eqs. 22, 27, 43, 44 (full)" : "Eq. 45"));
    f.set_attr("/", "DT", pr.DT);
    f.set_attr("/", "L_tilde", pr.L);
    f.set_attr("/", "L_source", L_source);
    if (a.fit_L) {
      f.set_attr("/", "L_tilde_stderr", lf.L_stderr);
      f.set_attr("/", "L_fit_chi2_red", lf.chi2_red);
      f.set_attr("/", "L_fit_n_points", int64_t(lf.n_points));
    }
    f.set_attr("/", "T_inner", pr.T_inner);
    f.set_attr("/", "d_mean", pr.d);
    f.set_attr("/", "Ri", pr.Ri * pr.d);
    f.set_attr("/", "Ro", pr.Ro * pr.d);
    f.set_attr("/", "velocity_coeffs", std::vector<double>{pr.vel.c0, pr.vel.c1, pr.vel.c2});
    f.set_attr("/", "vref", pr.vel.vref);
    f.set_attr("/", "n_cells", int64_t(s.n));
    f.set_attr("/", "grid_stretch", s.stretch);
    f.set_attr("/", "est_error", s.est_error);
    f.set_attr("/", "est_error_rel", s.est_error_rel);
    f.set_attr("/", "extrapolated", int64_t(a.extrapolate ? 1 : 0));
    f.set_attr("/", "boundary_layer_thickness", s.bl_thickness * pr.d);
    f.set_attr("/", "boundary_layer_resolved", int64_t(s.boundary_layer_resolved ? 1 : 0));
    if (full) {
      f.set_attr("/", "newton_iterations", int64_t(s.newton_iterations));
      f.set_attr("/", "e", e);
      f.set_attr("/", "mu_p", mu_p);
      f.set_attr("/", "closure_set", a.closure_set);
    }
    if (!no_dem) {
      f.set_attr("/", "fields", a.fields);
      f.set_attr("/", "z_rows", dem.z_rows);
    }
    f.close();  // a failed write (full disk) throws before the rename
  }             // file closed before the rename
  out.commit();
}

// The TSV: the solver nodes (T_dem empty) merged with the DEM radii (T interpolated).
void write_tsv(const Params& a, const pf::ProfileProblem& pr, const pf::ProfileSolution& s) {
  AtomicOutput out(a.tsv);
  {
    std::ofstream t(out.tmp_path());
    if (!t) throw Error(a.tsv + ": cannot write");
    t << "r_over_d\tT\tT_dem\n" << std::setprecision(10);
    size_t k = 0;
    for (size_t i = 0; i < s.r_over_d.size(); ++i) {
      while (k < pr.r_dem.size() && pr.r_dem[k] <= s.r_over_d[i]) {
        t << pr.r_dem[k] << '\t' << pf::interpolate(s, pr.r_dem[k]) << '\t' << pr.T_dem[k] << '\n';
        ++k;
      }
      t << s.r_over_d[i] << '\t' << s.T[i] << "\t\n";
    }
    for (; k < pr.r_dem.size(); ++k)
      t << pr.r_dem[k] << '\t' << pf::interpolate(s, pr.r_dem[k]) << '\t' << pr.T_dem[k] << '\n';
    t.close();  // the last buffer is written here
    if (!t) throw Error(a.tsv + ": write failed: " + std::strerror(errno));
  }
  out.commit();
}

}  // namespace

int run(const Params& a) {
  const char* tool = "solve_profile";
  check_params(a);
  Setup S;
  S.full = a.model == "full";
  S.no_dem = a.fields.empty();
  S.pr.DT = a.DT;
  S.pr.L = a.L;
  S.L_source = a.L_given ? "option" : "default";
  S.e = a.e;
  S.mu_p = a.mu_p;
  S.cl_a = a.a;
  S.cl_b = a.b;
  read_closures(a, S);
  if (S.no_dem)
    problem_without_dem(a, S);
  else
    problem_from_dem(a, S);
  if (S.full) full_model(a, S);
  pf::ProfileProblem& pr = S.pr;
  std::string& L_source = S.L_source;
  pf::SolverOptions o;
  o.n = a.n;
  o.tol = a.tol;
  o.extrapolate = a.extrapolate;
  o.newton_max_iter = a.newton_max_iter;

  pf::ProfileSolution s;
  pf::LFit lf;
  if (a.fit_L) {
    lf = pf::fit_L(pr, o, a.L_min, a.L_max);
    pr.L = lf.L;
    L_source = "fit";
    s = lf.solution;
    std::cerr << tool << ": L~ = " << num(lf.L, 6) << " +- " << num(lf.L_stderr, 6) << " (chi2_red "
              << num(lf.chi2_red, 6) << ", " << lf.n_points << " points)\n";
  } else {
    s = pf::solve_eq45(pr, o);
  }
  for (const auto& w : s.warnings) warn(tool, w);
  write_profile(a, S, s, lf);
  if (!a.tsv.empty()) write_tsv(a, pr, s);
  std::cerr << tool << ": " << s.n << " cells, estimated discretisation error "
            << num(s.est_error, 6) << " m^2/s^2 (" << num(100 * s.est_error_rel, 6)
            << "% of max T)\n";
  return 0;
}

}  // namespace vc::solve_profile
