// solve_profile stage (docs/DESIGN.md §8): reads the DEM profile from a fields file (or takes
// fitted velocity coefficients), solves Eq. 45 or the full model with common/profile_solver,
// optionally fits L~, writes profile.h5 (vanecell.profile/1) and a TSV table.
#pragma once
#include <string>
#include <vector>

#include "profile_solver.hpp"

namespace vc::solve_profile {

/// Every option of the tool, with its default and unit.
struct Params {
  std::string fields;        // fields.h5 (vanecell.fields/2 or /1); empty: no-DEM form
  std::string closures;      // closures.h5: L~ (/temperature L_tilde), a, b (/viscosity)
  std::string out;           // profile.h5
  std::string tsv;           // optional table r_over_d T T_dem
  double DT = 4.0;           // D_T of Eq. 45, -
  double L = 0.522;          // L~ of Eq. 45, -
  bool L_given = false;      // --L on the command line (wins over closures.h5)
  int n = 0;                 // cells; 0: automatic refinement to tol
  double tol = 1e-6;         // relative discretisation error target of the refinement
  bool extrapolate = false;  // return the Richardson-extrapolated profile
  // analysis depth (fields file): depth below the free surface / d, or a height range
  // zmin..zmax / d (both >= 0) averaging every row in it; all < 0: the scene's
  // analysis.profile_zmin..profile_zmax, or its Hm when those are < 0
  double depth = -1.0;
  double zmin = -1.0, zmax = -1.0;
  bool fit_L = false;
  double L_min = 1e-3, L_max = 1e3;  // search range of --fit-L
  std::string model = "simple";      // simple | full
  double T_inner = -1.0;             // m^2/s^2; < 0: DEM T of the layer at Ri + d
  // no-DEM form
  std::vector<double> velocity_coeffs;  // c0, c1, c2
  double vref = -1.0;                   // m/s
  double Ri = -1.0, Ro = -1.0;          // / d
  double d = -1.0;                      // m
  double phi = -1.0;                    // full model without fields: uniform solid fraction
  // full-model closures (defaults: the paper's values; e and mu_p from the fields file's scene)
  std::string closure_set = "paper";
  double e = -1.0, mu_p = -1.0;  // < 0: from the scene (or 0.8, 0.2)
  double phi_c = 0.64, a = 0.0085, b = 1.367;
  int newton_max_iter = 100;
};

/// The depth-averaged DEM profile of a fields file (radii / d, SI values).
struct DemProfile {
  double Ri = 0, Ro = 0, d = 0, omega = 0, bed_height = 0;  // Ri, Ro, bed / d; d m; omega rad/s
  std::vector<double> r, v, v_err, T, T_err, phi;           // per radial bin in [Ri, Ro]
  std::vector<double> z_rows;                               // heights of the rows used / d
  std::string scene;                                        // resolved TOML of the file
  double e = 0.8, mu_p = 0.2;                               // from the scene
  double Hm = 25.0;                                         // / d, from the scene
  bool have_err = false;
};

/// Reads and depth-averages a fields file: rows at `depth` below the free surface (nearest
/// row(s); depth < 0: the scene's Hm) or every row with zmin <= z <= zmax (in d). Only bins
/// where the groups density (v_theta, phi) and kinetic (T) are valid enter; vc::Error naming the
/// file for a wrong schema, missing datasets or attributes, or an empty selection. need_phi:
/// /fields/phi is required (full model).
DemProfile read_dem_profile(const std::string& path, double depth, double zmin, double zmax,
                            bool need_phi);

/// Runs the whole stage; returns 0. Warnings go to stderr.
int run(const Params& p);

}  // namespace vc::solve_profile
