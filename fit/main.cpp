// fit: the closure laws of the paper's sections 3-6 from the fields of all speeds
// (docs/DESIGN.md §7), and `fit curves` to tabulate the closures.
#include <CLI/CLI.hpp>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "closures.hpp"
#include "curves.hpp"
#include "error.hpp"
#include "fields_input.hpp"
#include "fits.hpp"
#include "output.hpp"
#include "output_guard.hpp"

namespace {

/// Every option of the tool, with defaults and units.
struct FitCli {
  std::vector<std::string> fields;    // input fields files, one per speed
  std::string out;                    // closures.h5
  std::string tsv;                    // table (optional; curves: stdout when empty)
  std::vector<double> depths;         // depths below the free surface / d (empty: scene's)
  std::string closure_set = "paper";  // paper | literature
  bool skip_failed = false;
  bool fit_alpha1 = false;
  std::string muKT_H_g0 = "csm";  // g0 of H in Eq. 33's I coefficient: csm (Eq. 34) | ma
  double DT = 4.0;                // D_T of Eq. 45 for the L~ fit, -
  double zmin = -1.0;             // lowest height / d (< 0: scene's analysis.zmin)
  // closure constants (the paper's values, docs/DESIGN.md §7); e, mu_p: NaN = from the scene's
  // material
  double e = NAN, mu_p = NAN, phi_c = 0.64, a = 0.0085, b = 1.367, alpha1 = 0.58, alpha3 = 0.68,
         b2 = 0.233;
  // curves
  double phi_min = 0.3, phi_max = 0.63;  // -
  int n = 34;
};

void add_closure_options(CLI::App* app, FitCli& c) {
  app->add_option("--e", c.e, "restitution coefficient (default 0.8, fit: the scene's)");
  app->add_option("--mu_p", c.mu_p, "particle friction (default 0.2, fit: the scene's)");
  app->add_option("--phi_c", c.phi_c, "critical solid fraction")->capture_default_str();
  app->add_option("--a", c.a, "Eq. 15 amplitude a")->capture_default_str();
  app->add_option("--b", c.b, "Eq. 15 exponent b")->capture_default_str();
  app->add_option("--alpha1", c.alpha1, "Eq. 26/34 alpha1")->capture_default_str();
  app->add_option("--alpha3", c.alpha3, "Eq. 33 alpha3")->capture_default_str();
  app->add_option("--b2", c.b2, "Eq. 33 b2")->capture_default_str();
  app->add_option("--closure-set", c.closure_set, "paper (as printed) | literature (errata)")
      ->capture_default_str();
}

vc::closures::ClosureParams closure_params(const FitCli& c, double e_def, double mu_def) {
  vc::closures::ClosureParams p;
  p.e = std::isnan(c.e) ? e_def : c.e;
  p.mu_p = std::isnan(c.mu_p) ? mu_def : c.mu_p;
  p.phi_c = c.phi_c;
  p.a = c.a;
  p.b = c.b;
  p.alpha1 = c.alpha1;
  p.alpha3 = c.alpha3;
  p.b2 = c.b2;
  p.set = vc::closures::parse_closure_set(c.closure_set.c_str());
  vc::closures::validate(p);
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  return vc::run_tool("fit", [&] {
    FitCli c;
    CLI::App app{"vanecell fit: closure laws with standard errors from fields files"};
    app.add_option("--fields", c.fields, "fields files (one per speed)")->check(CLI::ExistingFile);
    app.add_option("--out", c.out, "output closures.h5");
    app.add_option("--tsv", c.tsv, "also write the table of parameters");
    app.add_option("--depths", c.depths, "depths below the free surface / d (default: scene's)")
        ->delimiter(',');
    app.add_flag("--skip-failed", c.skip_failed, "record failed fits and go on");
    app.add_flag("--fit-alpha1", c.fit_alpha1, "fit alpha1 of Eq. 34 with alpha3, b2");
    app.add_option("--muKT-H-g0", c.muKT_H_g0,
                   "g0 of H in Eq. 33: csm (Eq. 34, the paper's text) | ma (the printed Ma-Ahmadi "
                   "form, which its alpha3, b2 and Fig. 9 follow)")
        ->check(CLI::IsMember({"csm", "ma"}))
        ->capture_default_str();
    app.add_option("--DT", c.DT, "D_T of Eq. 45 for the L~ fit")->capture_default_str();
    app.add_option("--zmin", c.zmin, "lowest height analysed / d (default: scene's)");
    add_closure_options(&app, c);

    CLI::App* curves = app.add_subcommand("curves", "tabulate the closures on a grid of phi");
    curves->add_option("--phi-min", c.phi_min, "first phi")->capture_default_str();
    curves->add_option("--phi-max", c.phi_max, "last phi (< phi_c)")->capture_default_str();
    curves->add_option("--n", c.n, "number of phi values")->capture_default_str();
    curves->add_option("--tsv", c.tsv, "output table (default: stdout)");
    add_closure_options(curves, c);
    if (!vc::parse_cli(app, argc, argv)) return 0;

    if (curves->parsed()) {
      vc::OutputClaim claim{c.tsv};
      std::string t = vc::fit::curves_table(c.phi_min, c.phi_max, c.n, closure_params(c, 0.8, 0.2));
      if (c.tsv.empty())
        std::cout << t;
      else
        vc::fit::write_text_atomic(c.tsv, t);
      return 0;
    }
    if (c.fields.empty()) throw vc::Error("no --fields given (see --help)");
    if (c.out.empty()) throw vc::Error("no --out given (see --help)");
    vc::OutputClaim claim{c.out,
                          c.tsv};  // writable and not written by another process, before any work
    std::vector<vc::fit::FieldsData> fields;
    for (const auto& p : c.fields) fields.push_back(vc::fit::read_fields(p));
    vc::fit::FitOptions opt;
    opt.depths = c.depths;
    opt.cp =
        closure_params(c, fields[0].scene.material.restitution, fields[0].scene.material.friction);
    opt.DT = c.DT;
    opt.skip_failed = c.skip_failed;
    opt.fit_alpha1 = c.fit_alpha1;
    opt.muKT_g0_H = c.muKT_H_g0 == "ma" ? vc::closures::g0_MA : vc::closures::g0_CSM;
    opt.zmin = c.zmin;
    auto results = vc::fit::fits_from_fields(fields, opt);
    std::string table = vc::fit::tsv_text(results);
    vc::fit::write_closures(c.out, results, fields, opt);
    if (!c.tsv.empty()) vc::fit::write_text_atomic(c.tsv, table);
    for (const auto& r : results)
      if (r.state != "ok") vc::warn("fit", r.state + ": " + r.message);
    return 0;
  });
}
