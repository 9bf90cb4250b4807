#include "curves.hpp"

#include <cmath>
#include <sstream>

#include "error.hpp"
#include "format.hpp"

namespace vc::fit {

namespace C = vc::closures;

std::string curves_table(double phi_min, double phi_max, int n, const C::ClosureParams& p) {
  C::validate(p);
  if (!std::isfinite(phi_min) || !std::isfinite(phi_max))
    throw Error("curves: --phi-min and --phi-max must be finite");
  if (n < 1) throw Error("curves: --n must be >= 1");
  if (n > 1 && !(phi_max > phi_min)) throw Error("curves: --phi-max must exceed --phi-min");
  if (!(phi_min > 0))
    throw Error("curves: --phi-min must be > 0 (f of Eq. 14 diverges at phi = 0)");
  if (!(phi_max < p.phi_c))
    throw Error("curves: --phi-max = " + std::to_string(phi_max) + " must be < phi_c = " +
                std::to_string(p.phi_c) + " (the closures diverge at close packing)");
  std::ostringstream o;
  o << "phi\tg0_MA\tg0_CS\tg0_CSM\tf\tH\tJ\tK\tH_CSM\tmuKT_dense\tmuKT_slope\tk_over_eta\t"
       "L_over_d\te_eff\n";
  const C::G0 gMA = C::g0_MA;  // the closure set's Ma-Ahmadi form
  for (int k = 0; k < n; ++k) {
    double phi = n == 1 ? phi_min : phi_min + (phi_max - phi_min) * k / (n - 1);
    double cols[] = {phi,
                     C::g0_MA(phi, p),
                     C::g0_CS_corrected(phi, p),
                     C::g0_CSM(phi, p),
                     C::f_gidaspow(phi, p, gMA),
                     C::H(phi, p, gMA),
                     C::J(phi, p, gMA, gMA),
                     C::K(phi, p, gMA),
                     C::H(phi, p, C::g0_CSM),
                     C::muKT_dense(phi, p),
                     C::muKT_slope(phi, p, gMA, C::g0_CSM),
                     C::k_over_eta(phi, p, gMA),
                     C::correlation_length(phi, p),
                     C::e_eff(p)};
    for (size_t c = 0; c < sizeof cols / sizeof cols[0]; ++c)
      o << (c ? "\t" : "") << fmt("%.12g", cols[c]);
    o << "\n";
  }
  return o.str();
}

}  // namespace vc::fit
