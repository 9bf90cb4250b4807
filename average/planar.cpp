// The averages of the shear box (geometry.kind = shear) and the chute (kind = chute): layers
// across the gradient direction, y in the shear box, z (the height) in the chute, each the
// whole periodic box along x and the vorticity direction (docs/DESIGN.md §6, "The shear box"
// and "The chute"). The field's components (r, theta, z) are the box's (y, x, z), the chute's
// (z, x, y): v_theta is the flow velocity, sigma_rtheta the shear stress, gamma_dot the strain
// rate. The choices are the vane's (average.cpp) on a planar grid, periodic across the
// gradient in the shear box only (the chute has its base below and its surface above):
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
  const int ag = cx.grad, aw = 3 - cx.grad;  // (gradient and vorticity axes; flow: x)
  const double Lx = cx.L[0], Lg = cx.L[ag], Lw = cx.L[aw], Dl = g.delta, d = cx.d;
  const double dv = cx.shear_velocity, D = wrap(dv * in.time, Lx);
  const bool pg = cx.periodic_grad;
  const int k_img = pg ? 1 : 0;  // (images across the gradient: the shear box's only)
  const auto& pos = *in.pos;
  const auto& vel = *in.vel;
  // every particle in the primary box by the Lees-Edwards rule (a snapshot stands between
  // rebuilds, where the engine wraps): across y its x slid by D and its v_x remapped
  std::vector<double> X(N), Y(N), Z(N), VX(N);
  std::vector<int> layer(N);
  for (size_t p = 0; p < N; ++p) {
    double x = pos[3 * p], y = pos[3 * p + ag], vx = vel[3 * p];
    if (pg) {
      const double ky = -std::floor(y / Lg);
      y += ky * Lg;
      x += ky * D;
      vx += ky * dv;
      y = std::min(y, std::nextafter(Lg, 0.0));
    }
    X[p] = wrap(x, Lx);
    Y[p] = y;
    Z[p] = wrap(pos[3 * p + aw], Lw);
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
      for (int k = -k_img; k <= k_img; ++k) {
        const double y = Y[p] + k * Lg;
        if (pg && (y + R <= 0 || y - R >= Lg)) continue;
        const double v[3] = {vel[3 * p + ag], VX[p] + k * dv, vel[3 * p + aw]};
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
      const double y0 = Y[static_cast<size_t>((*in.ci)[c])], ly = l[ag];
      double ts[64];
      int nt = 0;
      ts[nt++] = 0.0;
      ts[nt++] = 1.0;
      if (ly != 0)
        for (int k = -k_img; k <= k_img; ++k)
          for (size_t e = 0; e <= g.nr && nt < 62; ++e) {
            const double t = (g.re[e] + k * Lg - y0) / ly;
            if (t > 0 && t < 1) ts[nt++] = t;
          }
      std::sort(ts, ts + nt);
      const sets::ContactPiece whole{1.0, {f[ag], f[0], f[aw]}, {l[ag], l[0], l[aw]}};
      for (int q = 0; q + 1 < nt; ++q) {
        const double w = ts[q + 1] - ts[q];
        if (!(w > 0)) continue;
        const double yc = y0 + 0.5 * (ts[q] + ts[q + 1]) * ly;
        const int b = g.rbin(pg ? wrap(yc, Lg) : yc);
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
        s[2] -= Lw * std::round(s[2] / Lw);
        bool in_range = true;
        for (double u : s) in_range = in_range && std::fabs(u) > d && std::fabs(u) < 2 * d;
        if (!in_range) continue;
        const sets::PairSample ps{
            {s[0] / d, s[1] / d, s[2] / d},
            {vel[3 * q + ag] - vel[3 * p + ag], VX[q] - VX[p], vel[3 * q + aw] - vel[3 * p + aw]}};
        Std::add_pair(A[b], ps);
      }
    }
  }
  outside += out_count;
  for (auto& t : tacc) Std::add(acc, t);
}

}  // namespace vc::average
