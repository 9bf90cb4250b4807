#include "simulate/parallel/domain.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "format.hpp"
#include "scene.hpp"

namespace vc::sim {

namespace {
constexpr double kTwoPi = 2 * kPi;

// a - 2 pi k in [base, base + 2 pi)
double reduce(double a, double base) { return a - kTwoPi * std::floor((a - base) / kTwoPi); }

// Distance from (x, y) to the half-plane {r (cos a, sin a) + z e_z, r >= 0}: the
// perpendicular distance beside it, the distance to the axis behind it.
double to_half_plane(double x, double y, double a) {
  const double c = std::cos(a), s = std::sin(a);
  const double along = x * c + y * s, perp = -x * s + y * c;
  return along >= 0 ? std::fabs(perp) : std::hypot(x, y);
}
}  // namespace

double Decomposition::width() const {
  return kind == Kind::Slabs ? (hi - lo) / columns() : span / columns();
}

std::string Decomposition::check() const {
  if (parts < 1 || layers < 1 || parts % layers != 0)
    return "the number of parts must be a multiple of the number of layers";
  const int n = columns();
  const double w = kind == Kind::Slabs ? width() : width() * arc_radius;
  const std::string what = kind == Kind::Slabs ? "slabs" : "sectors";
  if (n > 1 && w < 2 * cutoff)
    return std::to_string(n) + " " + what + " of " + fmt("%.3g", w * 1e3) +
           " mm are narrower than 2 cutoffs (2 x " + fmt("%.3g", cutoff * 1e3) + " mm" +
           (kind == Kind::Sectors ? ", measured at the vane tip" : "") + "): at most " +
           std::to_string(std::max(1, static_cast<int>(std::floor(w * n / (2 * cutoff))))) + " " +
           what + " for this cell";
  if (layers > 1 && layer_height() < 2 * cutoff)
    return std::to_string(layers) + " layers of " + fmt("%.3g", layer_height() * 1e3) +
           " mm are thinner than 2 cutoffs (2 x " + fmt("%.3g", cutoff * 1e3) + " mm)";
  return "";
}

double Decomposition::halo_surface() const {
  const int n = columns();
  const double h = zhi - zlo, hl = h / layers;
  const bool cut = n > 1 || (kind == Kind::Sectors && period > 1);  // seams: images are halo
  if (kind == Kind::Slabs)
    return (n > 1 ? 2 * depth * hl : 0.0) + (layers > 1 ? 2 * width() * depth : 0.0);
  return (cut ? 2 * (r_out - r_in) * hl : 0.0) +
         (layers > 1 ? width() * (r_out * r_out - r_in * r_in) : 0.0);
}

int Decomposition::column_of(double x, double y, double time) const {
  const int n = columns();
  if (n == 1) return 0;
  if (kind == Kind::Slabs) {
    const int k = static_cast<int>(std::floor((x - lo) / width()));
    return std::clamp(k, 0, n - 1);
  }
  const double rel = reduce(std::atan2(y, x) - (beta0 + omega * time), 0.0);
  const int k = static_cast<int>(std::floor(rel / width()));
  if (k < n) return std::max(k, 0);
  // outside a wedge's span (between rebuilds, or rounding): the nearer end
  return rel - span < kTwoPi - rel ? n - 1 : 0;
}

int Decomposition::owner(double x, double y, double z, double time) const {
  const int a = column_of(x, y, time);
  if (layers == 1) return a;
  const int l = std::clamp(static_cast<int>(std::floor((z - zlo) / layer_height())), 0, layers - 1);
  return l * columns() + a;
}

double Decomposition::column_distance(int a, double x, double y, double time) const {
  const int n = columns();
  if (kind == Kind::Slabs) {
    const double w = width(), x0 = lo + a * w, x1 = x0 + w;
    const double below = a > 0 ? x0 - x : 0.0, above = a < n - 1 ? x - x1 : 0.0;
    return std::max({0.0, below, above});
  }
  const double w = width(), a0 = beta0 + omega * time + a * w;
  if (reduce(std::atan2(y, x) - a0, 0.0) <= w) return 0.0;
  return std::min(to_half_plane(x, y, a0), to_half_plane(x, y, a0 + w));
}

double Decomposition::distance(int q, double x, double y, double z, double time) const {
  // a part is a column (slab or sector: a region of the x-y plane) times a z interval, so
  // the distance to it is the hypotenuse of the two
  const int n = columns(), a = q % n, l = q / n;
  const double da = column_distance(a, x, y, time);
  if (layers == 1) return da;
  const double h = layer_height(), z0 = zlo + l * h, z1 = z0 + h;
  const double dz = std::max({0.0, l > 0 ? z0 - z : 0.0, l < layers - 1 ? z - z1 : 0.0});
  return std::hypot(da, dz);
}

std::vector<int> Decomposition::shifts() const {
  if (kind == Kind::Slabs || period <= 1) return {0};
  if (period == 2) return {0, 1};
  return {0, 1, period - 1};
}

void Decomposition::image(int s, double& x, double& y) const {
  if (s == 0) return;
  const double a = s * kTwoPi / period, c = std::cos(a), sn = std::sin(a);
  const double xx = c * x - sn * y, yy = sn * x + c * y;
  x = xx;
  y = yy;
}

void Decomposition::halo_targets(int self, double x, double y, double z, double time,
                                 std::vector<std::pair<int, int>>& out) const {
  out.clear();
  const int n = columns();
  // the layers within reach: a window around the point's own
  int l0 = 0, l1 = layers - 1;
  if (layers > 1) {
    const double h = layer_height();
    const int c = static_cast<int>(std::floor((z - zlo) / h)),
              m = static_cast<int>(std::ceil(cutoff / h)) + 1;
    l0 = std::max(0, c - m);
    l1 = std::min(layers - 1, c + m);
  }
  for (int s : shifts()) {
    double xs = x, ys = y;
    image(s, xs, ys);
    // the columns that can lie within the cutoff: a window around the point's own column,
    // all of them near the axis of a sector decomposition
    int first = 0, last = n - 1;
    bool cyclic = false;
    const double w = width();
    if (kind == Kind::Slabs) {
      const int c = static_cast<int>(std::floor((xs - lo) / w));
      const int m = static_cast<int>(std::ceil(cutoff / w)) + 1;
      first = std::max(0, c - m);
      last = std::min(n - 1, c + m);
    } else {
      const double rho = std::hypot(xs, ys);
      if (rho > cutoff) {
        const int m = static_cast<int>(std::ceil(std::asin(cutoff / rho) / w)) + 1;
        const double beta = beta0 + omega * time;
        if (period <= 1) {  // the full circle: columns are cyclic
          const int c = static_cast<int>(std::floor(reduce(std::atan2(ys, xs) - beta, 0.0) / w));
          if (2 * m + 1 < n) {
            first = c - m;
            last = c + m;
            cyclic = true;
          }
        } else {  // a wedge: images reach across the seams, columns do not wrap
          const double rel = reduce(std::atan2(ys, xs) - beta, 0.5 * span - kPi);
          const int c = static_cast<int>(std::floor(rel / w));
          first = std::max(0, c - m);
          last = std::min(n - 1, c + m);
        }
      }
    }
    for (int l = l0; l <= l1; ++l)
      for (int k = first; k <= last; ++k) {
        const int q = l * n + (cyclic ? ((k % n) + n) % n : k);
        if (s == 0 && q == self) continue;
        if (distance(q, xs, ys, z, time) < cutoff) out.emplace_back(q, s);
      }
  }
}

int launcher_ranks() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "SLURM_STEP_NUM_TASKS"})
    if (const char* e = std::getenv(v)) {
      const int n = std::atoi(e);
      if (n > 1) return n;
    }
  return 1;
}

#ifndef VC_MPI
int mpi_ranks() { return 1; }
#endif

}  // namespace vc::sim
