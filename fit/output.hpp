// Writing the results of the fit stage: closures.h5 (schema vanecell.closures/1) and the
// --tsv table (docs/DESIGN.md §2 "Closures file").
#pragma once
#include <string>
#include <vector>

#include "fits.hpp"

namespace vc::fit {

/// Table text: one line `fit<TAB>parameter<TAB>value<TAB>stderr<TAB>n_points` per parameter,
/// derived quantity and residual (chi2_red, stderr empty); failed fits as `#` comment lines.
std::string tsv_text(const std::vector<FitResult>& results);

/// Writes closures.h5 atomically (tmp + rename): provenance (scene of the first fields file),
/// the inputs, the closure set and constants, and one group per fit.
void write_closures(const std::string& path, const std::vector<FitResult>& results,
                    const std::vector<FieldsData>& fields, const FitOptions& opt);

/// Writes text to path atomically.
void write_text_atomic(const std::string& path, const std::string& text);

}  // namespace vc::fit
