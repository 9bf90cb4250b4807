// The shear box's averages (geometry.kind = shear): layers across the gradient direction y,
// each the whole length Lx and height Lz of the periodic box (docs/DESIGN.md §6, "The shear
// box"). The field's components (r, theta, z) are the box's (y, x, z): v_theta is the flow
// velocity, sigma_rtheta the shear stress, gamma_dot the strain rate. The choices are the
// vane's (average.cpp) on a planar, periodic grid:
// * Particle volume: the exact fractions of a sphere between the planes of a layer; a sphere
//   across the sheared boundary y = 0 or Ly puts its far part into the layer at the other
//   side, as its image, whose velocity is v_x -+ gamma_dot Ly (the Lees-Edwards remap).
// * Contact stress: -F (x) l spread along the branch, the pieces beyond y = 0 or Ly in the
//   layers at the other side.
// * Strain rate (Eq. 8): pairs of particles in one layer, separations between d and 2 d in
//   each direction, the nearest periodic image in x and z (not across the sheared boundary:
//   a layer's pairs are its own).
#include <omp.h>

#include <algorithm>
#include <cmath>

#include "grid.hpp"
#include "scene.hpp"

namespace vc::average {

namespace {

// The periodic remainder of a in [0, L).
inline double wrap(double a, double L) {
  a -= L * std::floor(a / L);
  return a >= L ? a - L : a;
}
}  // namespace

void accumulate_planar(const Ctx& cx, const std::vector<double>& radius, const SnapshotInput& in,
                       std::vector<std::vector<Acc>>& tacc, std::vector<Acc>& acc, long& outside) {
  const Grid& g = cx.g;
  const size_t N = radius.size();
  const double Lx = cx.L[0], Ly = cx.L[1], Lz = cx.L[2], Dl = g.delta, d = cx.d;
  const double dv = cx.shear_velocity, D = wrap(dv * in.time, Lx);
  const auto& pos = *in.pos;
  const auto& vel = *in.vel;
  // every particle in the primary box by the Lees-Edwards rule (a snapshot stands between
  // rebuilds, where the engine wraps): across y its x slid by D and its v_x remapped
  std::vector<double> X(N), Y(N), Z(N), VX(N);
  std::vector<int> layer(N);
  for (size_t p = 0; p < N; ++p) {
    double x = pos[3 * p], y = pos[3 * p + 1], vx = vel[3 * p];
    const double ky = -std::floor(y / Ly);
    y += ky * Ly;
    x += ky * D;
    vx += ky * dv;
    X[p] = wrap(x, Lx);
    Y[p] = std::min(y, std::nextafter(Ly, 0.0));
    Z[p] = wrap(pos[3 * p + 2], Lz);
    VX[p] = vx;
    layer[p] = g.rbin(Y[p]);
  }
  long out_count = 0;
#pragma omp parallel reduction(+ : out_count)
  {
    auto& A = tacc[omp_get_thread_num()];
    std::fill(A.begin(), A.end(), Acc{});
#pragma omp for schedule(static)
    for (size_t p = 0; p < N; ++p) {
      if (layer[p] < 0) {
        ++out_count;
        continue;
      }
      Std::add_centre(A[layer[p]]);
      const double R = radius[p], Vp = 4.0 / 3.0 * kPi * R * R * R;
      // the sphere and its images above and below: the parts of each within the box
      for (int k = -1; k <= 1; ++k) {
        const double y = Y[p] + k * Ly;
        if (y + R <= 0 || y - R >= Ly) continue;
        const double v[3] = {vel[3 * p + 1], VX[p] + k * dv, vel[3 * p + 2]};
        for (size_t i = 0; i < g.nr; ++i) {
          const double f = cap_fraction(g.re[i + 1] - y, R) - cap_fraction(g.re[i] - y, R);
          if (!(f > 0)) continue;
          const sets::ParticleSample ps{
              Vp * f, y, (y - g.rc(i)) / Dl, (Z[p] - g.zc(0)) / Dl, {v[0], v[1], v[2]}};
          Std::add_particle(A[i], ps);
        }
      }
    }
    // Contacts: -F (x) l spread along the branch from the centre of i, its pieces across the
    // sheared boundary in the layers at the other side (the stress does not depend on x)
    const size_t C = in.ci->size();
#pragma omp for schedule(static)
    for (size_t c = 0; c < C; ++c) {
      const double* f = in.force->data() + 3 * c;
      const double* l = in.branch->data() + 3 * c;
      const double y0 = Y[static_cast<size_t>((*in.ci)[c])], ly = l[1];
      double ts[64];
      int nt = 0;
      ts[nt++] = 0.0;
      ts[nt++] = 1.0;
      if (ly != 0)
        for (int k = -1; k <= 1; ++k)
          for (size_t e = 0; e <= g.nr && nt < 62; ++e) {
            const double t = (g.re[e] + k * Ly - y0) / ly;
            if (t > 0 && t < 1) ts[nt++] = t;
          }
      std::sort(ts, ts + nt);
      const sets::ContactPiece whole{1.0, {f[1], f[0], f[2]}, {l[1], l[0], l[2]}};
      for (int q = 0; q + 1 < nt; ++q) {
        const double w = ts[q + 1] - ts[q];
        if (!(w > 0)) continue;
        const int b = g.rbin(wrap(y0 + 0.5 * (ts[q] + ts[q + 1]) * ly, Ly));
        if (b < 0) continue;
        sets::ContactPiece cp = whole;
        cp.w = w;
        Std::add_contact(A[b], cp);
      }
    }
    // Pairs for the strain rate (Eq. 8): both centres in one layer
#pragma omp for schedule(dynamic, 16)
    for (size_t p = 0; p < N; ++p) {
      const int b = layer[p];
      if (b < 0) continue;
      for (size_t q = p + 1; q < N; ++q) {
        if (layer[q] != b) continue;
        double s[3] = {Y[q] - Y[p], X[q] - X[p], Z[q] - Z[p]};
        s[1] -= Lx * std::round(s[1] / Lx);
        s[2] -= Lz * std::round(s[2] / Lz);
        bool in_range = true;
        for (double u : s) in_range = in_range && std::fabs(u) > d && std::fabs(u) < 2 * d;
        if (!in_range) continue;
        const sets::PairSample ps{{s[0] / d, s[1] / d, s[2] / d},
                                  {vel[3 * q + 1] - vel[3 * p + 1], VX[q] - VX[p],
                                   vel[3 * q + 2] - vel[3 * p + 2]}};
        Std::add_pair(A[b], ps);
      }
    }
  }
  outside += out_count;
  for (auto& t : tacc) Std::add(acc, t);
}

}  // namespace vc::average
