// The one fit of the Gaussian-exponential velocity profile (docs/DESIGN.md "Velocity
// profile"): v_theta / vref = exp(c0 + c1 x + c2 x^2), x = (r - Ri)/(Ro - Ri). fit reports it
// (closures.h5 /velocity/...), fit's temperature fit and solve_profile use it as the shear
// source of Eq. 45; all of them call this function, so they get the same coefficients for
// the same points.
#pragma once
#include <string>
#include <vector>

#include "nls.hpp"

namespace vc {

/// Weighted least squares on u itself (weights 1/sigma^2), started from the log-linear
/// regression ln u = c0 + c1 x + c2 x^2 with the propagated errors sigma/u. Needs u > 0 (the
/// model is positive) and at least 4 points, or 3 with allow_exact (the curve then
/// interpolates them). Errors are vc::Error starting with `name`. Parameters c0, c1, c2.
NlsResult fit_velocity_profile(const std::vector<double>& x, const std::vector<double>& u,
                               const std::vector<double>& sigma, bool allow_exact = false,
                               const std::string& name = "velocity");

}  // namespace vc
