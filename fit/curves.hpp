// `fit curves`: the closures of common/closures.hpp (docs/DESIGN.md §7, §9) tabulated on a
// grid of phi, one column per function as listed below.
#pragma once
#include <string>

#include "closures.hpp"

namespace vc::fit {

/// Header line plus n rows; phi_k = phi_min + k (phi_max - phi_min)/(n - 1). Columns:
/// phi g0_MA g0_CS g0_CSM f H J K H_CSM muKT_dense muKT_slope k_over_eta L_over_d e_eff.
/// g0_MA follows the closure set (paper: as printed under Eq. 14); g0_CS is Eq. 26 read with
/// (1 - phi)^3 as the table says. vc::Error for a bad grid or a phi outside a closure's domain.
std::string curves_table(double phi_min, double phi_max, int n, const closures::ClosureParams& p);

}  // namespace vc::fit
