#include "velocity_profile.hpp"

#include <cmath>

#include "error.hpp"

namespace vc {

NlsResult fit_velocity_profile(const std::vector<double>& x, const std::vector<double>& u,
                               const std::vector<double>& sigma, bool allow_exact,
                               const std::string& name) {
  if (allow_exact && x.size() < 3)
    throw Error(name + ": too few points (" + std::to_string(x.size()) +
                " for 3 parameters; need at least 3)");
  require_points(name, x, allow_exact ? 2 : 3, "x = (r - Ri)/(Ro - Ri)");
  require_data(name, u, sigma, "v_theta/(Omega Ri)");
  require_positive(name, u, "v_theta/(Omega Ri)");
  const size_t n = x.size();
  // errors of ln u for the log-linear start
  std::vector<double> lu(n), ls(n), X3(3 * n);
  for (size_t i = 0; i < n; ++i) {
    lu[i] = std::log(u[i]);
    ls[i] = sigma[i] / u[i];
    X3[3 * i] = 1;
    X3[3 * i + 1] = x[i];
    X3[3 * i + 2] = x[i] * x[i];
  }
  NlsProblem pg{
      name,
      {"c0", "c1", "c2"},
      linear_lsq(X3, 3, lu, ls),
      u,
      sigma,
      [&](size_t i, const double* p) { return std::exp(p[0] + x[i] * (p[1] + x[i] * p[2])); }};
  pg.allow_exact = allow_exact;
  return solve_nls(pg);
}

}  // namespace vc
