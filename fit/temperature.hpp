// Fit 7 of docs/DESIGN.md §7: the best L~ of Eq. 45 for a given D_T, through the profile solver
// of common/profile_solver.hpp (the one solve_profile uses).
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "fits.hpp"

namespace vc::fit {

using RunFn =
    std::function<void(const std::string& fit, const std::string& group, const std::string& suffix,
                       const std::string& context, const std::function<FitResult()>& body)>;

/// Per speed: at depth Hm, the Gaussian velocity fit gives the shear source, T(Ri) is the DEM
/// T of the layer next to the tip (first bin beyond Ri), and L~ minimises the weighted misfit to
/// the DEM T(r) beyond it. Then `temperature L_tilde` is the inverse-variance weighted mean of
/// the per-speed values (its stderr scaled by sqrt(chi2_red) of their scatter when > 1).
void fit_temperature(const std::vector<FieldsData>& fields, const FitOptions& opt, const RunFn& run,
                     std::vector<FitResult>& out);

}  // namespace vc::fit
