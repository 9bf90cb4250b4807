#include "temperature.hpp"

#include <algorithm>
#include <cmath>

#include "error.hpp"
#include "format.hpp"
#include "layout.hpp"
#include "profile_solver.hpp"

namespace vc::fit {

void fit_temperature(const std::vector<FieldsData>& fields, const FitOptions& opt, const RunFn& run,
                     std::vector<FitResult>& out) {
  if (!(opt.DT > 0) || !std::isfinite(opt.DT))
    throw Error("temperature: D_T = " + num(opt.DT, 6) + " must be > 0");
  std::vector<double> Ls, Lse, Vs;
  for (const FieldsData& F : fields) {
    const double Hm = F.scene.geometry.Hm;
    std::string suffix = "[V=" + num(F.speed, 6) + ",depth=" + num(Hm, 6) + "]";
    std::string group =
        std::string(layout::closures::temperature) + "/V" + num(F.speed, 6) + "_depth" + num(Hm, 6);
    size_t before = out.size();
    run("temperature", group, suffix, F.path + ", depth " + num(Hm, 6) + " d", [&] {
      const size_t j = F.row_at_depth(Hm);
      const size_t i0 = F.tip_column();
      if (!(F.omega > 0)) throw Error("temperature: omega must be > 0");
      // Shear source: the Gaussian velocity profile of fit 1 at this depth.
      std::vector<double> x, u, su;
      const double vt = F.velocity_profile(j, x, u, su);
      FitResult vel;
      try {
        vel = fit_velocity(x, u, su);
      } catch (const Error& e) {
        throw Error(std::string("temperature: velocity profile: ") + e.what());
      }
      profile::ProfileProblem p;
      p.Ri = F.Ri / F.d;
      p.Ro = F.Ro / F.d;
      p.d = F.d;
      p.DT = opt.DT;
      p.vel = {vel.value[0], vel.value[1], vel.value[2], vt};
      // The DEM T where the fluctuations are valid (the velocity profile above takes its own).
      const auto T_ok = F.valid_in({layout::fields::group::kinetic});
      size_t id0 = F.idx(i0, j);
      if (!T_ok[id0] || !(F.T[id0] > 0))
        throw Error("temperature: no valid positive T in the layer next to the vane tip");
      // Eq. 45's Dirichlet value: the DEM T of the layer next to the tip, placed at r = Ri.
      p.T_inner = F.T[id0];
      for (size_t i = i0 + 1; i < F.nr; ++i) {
        size_t id = F.idx(i, j);
        if (!T_ok[id]) continue;
        p.r_dem.push_back(F.r[i] / F.d);
        p.T_dem.push_back(F.T[id]);
        p.T_dem_err.push_back(F.se_T[id]);
      }
      if (p.r_dem.size() < 2)
        throw Error("temperature: too few points (" + std::to_string(p.r_dem.size()) +
                    " valid T beyond the tip layer, need at least 2)");
      for (size_t k = 0; k < p.T_dem.size(); ++k)
        if (!std::isfinite(p.T_dem[k]) || !(p.T_dem_err[k] > 0))
          throw Error("temperature: non-finite T or non-positive standard error at a valid point");
      profile::LFit lf = profile::fit_L(p);
      // fit_L's stderr holds T_inner and the velocity coefficients fixed. Their own
      // uncertainties are propagated linearly: g_k = dL/dtheta_k by refitting with
      // theta_k + se_k, then var += g^T Cov g (Cov: velocity covariance, se_T(tip)^2).
      std::vector<double> th{p.vel.c0, p.vel.c1, p.vel.c2, p.T_inner};
      std::vector<double> sek{vel.se[0], vel.se[1], vel.se[2], F.se_T[id0]};
      std::vector<double> gk(4, 0.0);
      for (int k = 0; k < 4; ++k) {
        if (!(sek[k] > 0)) continue;
        profile::ProfileProblem q = p;
        double* tk[] = {&q.vel.c0, &q.vel.c1, &q.vel.c2, &q.T_inner};
        *tk[k] = th[k] + sek[k];
        gk[k] = (profile::fit_L(q).L - lf.L) / sek[k];
      }
      double var_prop = gk[3] * gk[3] * sek[3] * sek[3];
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) var_prop += gk[a] * vel.cov[a * 3 + b] * gk[b];
      const double se_tot = std::sqrt(lf.L_stderr * lf.L_stderr + std::max(0.0, var_prop));
      FitResult r;
      r.names = {layout::closures::attr_L_tilde};
      r.value = {lf.L};
      r.se = {se_tot};
      r.cov = {se_tot * se_tot};
      r.derived.push_back({"L_tilde_stderr_T_only", lf.L_stderr, 0, false});
      r.n_points = lf.n_points;
      r.dof = lf.n_points - 1;
      r.chi2 = lf.chi2;
      r.chi2_red = lf.chi2_red;
      r.attrs = {{"speed", F.speed}, {"depth", Hm},    {"DT", opt.DT},   {"T_inner", p.T_inner},
                 {"c0", p.vel.c0},   {"c1", p.vel.c1}, {"c2", p.vel.c2}, {"v_ref", vt}};
      std::vector<double> Tm;
      for (double rr : p.r_dem) Tm.push_back(profile::interpolate(lf.solution, rr));
      r.points = {{"r_over_d", p.r_dem},
                  {"T_dem", p.T_dem},
                  {"T_dem_stderr", p.T_dem_err},
                  {"T_model", Tm}};
      return r;
    });
    if (out.size() > before && out.back().state == "ok") {
      Ls.push_back(out.back().value[0]);
      Lse.push_back(out.back().se[0]);
      Vs.push_back(F.speed);
    }
  }
  // Combined L~ of all speeds.
  run("temperature", layout::closures::temperature, "", "", [&] {
    if (Ls.empty()) throw Error("temperature: no speed gave an L~ fit");
    double sw = 0, swx = 0;
    for (size_t k = 0; k < Ls.size(); ++k) {
      if (!(Lse[k] > 0)) throw Error("temperature: per-speed L~ has no standard error");
      double w = 1.0 / (Lse[k] * Lse[k]);
      sw += w;
      swx += w * Ls[k];
    }
    double mean = swx / sw, se = 1.0 / std::sqrt(sw), chi2 = 0;
    for (size_t k = 0; k < Ls.size(); ++k) chi2 += std::pow((Ls[k] - mean) / Lse[k], 2);
    int dof = static_cast<int>(Ls.size()) - 1;
    double chi2_red = dof > 0 ? chi2 / dof : 0.0;
    if (chi2_red > 1) se *= std::sqrt(chi2_red);
    FitResult r;
    r.names = {layout::closures::attr_L_tilde};
    r.value = {mean};
    r.se = {se};
    r.cov = {se * se};
    r.n_points = 0;
    for (const FitResult& f : out)
      if (f.fit == "temperature" && f.state == "ok") r.n_points += f.n_points;
    r.dof = dof;
    r.chi2 = chi2;
    r.chi2_red = chi2_red;
    r.attrs = {{"DT", opt.DT}, {"n_speeds", double(Ls.size())}};
    r.text_attrs = {{"method",
                     "inverse-variance weighted mean of the per-speed L~ fits "
                     "(common/profile_solver fit_L); stderr scaled by sqrt(chi2_red) "
                     "when > 1"}};
    r.points = {{"speed", Vs}, {"L_tilde", Ls}, {"L_tilde_stderr", Lse}};
    return r;
  });
}

}  // namespace vc::fit
