// solve_profile: the granular-temperature equation (Eq. 45, docs/DESIGN.md §8). Thin front end:
// options -> vc::solve_profile::Params -> run().
#include <CLI/CLI.hpp>

#include "error.hpp"
#include "output_guard.hpp"
#include "solve_profile.hpp"

int main(int argc, char** argv) {
  return vc::run_tool("solve_profile", [&] {
    vc::solve_profile::Params p;
    CLI::App app{
        "vanecell solve_profile: granular temperature T(r) from Eq. 45 (paper section 6.3)"};
    app.add_option("--fields", p.fields, "fields.h5 of average (DEM velocity, T, phi)");
    app.add_option("--closures", p.closures, "closures.h5 of fit: L~ (/temperature L_tilde), a, b");
    app.add_option("--out", p.out, "profile.h5 to write")->required();
    app.add_option("--tsv", p.tsv, "also write a table r_over_d T T_dem");
    app.add_option("--DT", p.DT, "D_T of Eq. 45 (k = D_T eta)")->capture_default_str();
    auto* optL = app.add_option("--L", p.L, "L~ = L/d of Eq. 45")->capture_default_str();
    auto* optn = app.add_option("--n", p.n, "grid cells (default: automatic refinement to --tol)");
    app.add_option("--tol", p.tol, "relative discretisation error target (automatic grid)")
        ->capture_default_str()
        ->excludes(optn);
    app.add_flag("--extrapolate", p.extrapolate, "return the Richardson-extrapolated profile");
    auto* optd = app.add_option("--depth", p.depth,
                                "analysis depth below the free surface / d (default: the scene's "
                                "analysis.profile_zmin..profile_zmax rows, else its Hm)");
    auto* optz0 = app.add_option("--zmin", p.zmin, "average rows with z >= zmin / d (with --zmax)");
    auto* optz1 = app.add_option("--zmax", p.zmax, "average rows with z <= zmax / d");
    optd->excludes(optz0)->excludes(optz1);
    app.add_flag("--fit-L", p.fit_L, "fit L~ to the DEM T(r) (weighted least squares)");
    app.add_option("--L-min", p.L_min, "lower end of the --fit-L search")->capture_default_str();
    app.add_option("--L-max", p.L_max, "upper end of the --fit-L search")->capture_default_str();
    app.add_option("--model", p.model, "simple (Eq. 45) | full (phi-dependent Eqs. 22, 27, 43, 44)")
        ->capture_default_str();
    app.add_option("--T-inner", p.T_inner, "T(Ri) in m^2/s^2 (default: DEM T at Ri + d)");
    app.add_option("--velocity-coeffs", p.velocity_coeffs,
                   "c0,c1,c2: v = vref exp(c0 + c1 x + c2 x^2)")
        ->delimiter(',')
        ->expected(3);
    app.add_option("--vref", p.vref, "velocity scale of --velocity-coeffs / m/s");
    app.add_option("--Ri", p.Ri, "inner radius / d (no-DEM form)");
    app.add_option("--Ro", p.Ro, "outer radius / d (no-DEM form)");
    app.add_option("--d", p.d, "particle diameter / m (no-DEM form)");
    app.add_option("--phi", p.phi,
                   "uniform solid fraction for --model full (instead of DEM phi(r))");
    app.add_option("--closure-set", p.closure_set, "paper | literature (full model)")
        ->capture_default_str();
    app.add_option("--e", p.e, "restitution (full model; default: scene)");
    app.add_option("--mu-p", p.mu_p, "particle friction (full model; default: scene)");
    app.add_option("--phi-c", p.phi_c, "critical solid fraction")->capture_default_str();
    app.add_option("--a", p.a, "viscosity amplitude a of Eq. 15")->capture_default_str();
    app.add_option("--b", p.b, "viscosity exponent b of Eq. 15")->capture_default_str();
    app.add_option("--newton-max-iter", p.newton_max_iter, "Newton iterations (full model)")
        ->capture_default_str();
    if (!vc::parse_cli(app, argc, argv)) return 0;
    p.L_given = optL->count() > 0;
    vc::OutputClaim claim{p.out,
                          p.tsv};  // writable and not written by another process, before any work
    return vc::solve_profile::run(p);
  });
}
