#include "simulate/engine/particles.hpp"

namespace vc::sim {

namespace {
template <class V>
void apply(V& v, const std::vector<uint32_t>& order, size_t n) {
  V out(v.size());
  for (size_t k = 0; k < n; ++k) out[k] = v[order[k]];
  for (size_t k = n; k < v.size(); ++k) out[k] = v[k];
  v.swap(out);
}
}  // namespace

void Particles::resize(size_t n) {
  for (auto* v : {&x,  &y,  &z,  &vx, &vy, &vz,     &wx,   &wy,       &wz,      &fx,
                  &fy, &fz, &tx, &ty, &tz, &radius, &mass, &inv_mass, &inertia, &inv_inertia})
    v->resize(n, 0.0);
  id.resize(n, 0);
}

size_t Particles::add(double px, double py, double pz, double r, double rho) {
  const size_t k = size();
  resize(k + 1);
  x[k] = px;
  y[k] = py;
  z[k] = pz;
  radius[k] = r;
  mass[k] = rho * 4.0 / 3.0 * 3.14159265358979323846 * r * r * r;
  inv_mass[k] = 1.0 / mass[k];
  inertia[k] = 0.4 * mass[k] * r * r;  // solid sphere
  inv_inertia[k] = 1.0 / inertia[k];
  id[k] = k;
  n_real = k + 1;
  return k;
}

void Particles::fix(size_t k) {
  mass[k] = kFixedMass;
  inertia[k] = kFixedMass;
  inv_mass[k] = 0;
  inv_inertia[k] = 0;
  vx[k] = vy[k] = vz[k] = wx[k] = wy[k] = wz[k] = 0;
}

void Particles::copy_sphere(size_t from, size_t to) {
  radius[to] = radius[from];
  mass[to] = mass[from];
  inv_mass[to] = inv_mass[from];
  inertia[to] = inertia[from];
  inv_inertia[to] = inv_inertia[from];
  id[to] = id[from];
}

void Particles::permute(const std::vector<uint32_t>& order) {
  const size_t n = order.size();
  for (auto* v : {&x,  &y,  &z,  &vx, &vy, &vz,     &wx,   &wy,       &wz,      &fx,
                  &fy, &fz, &tx, &ty, &tz, &radius, &mass, &inv_mass, &inertia, &inv_inertia})
    apply(*v, order, n);
  apply(id, order, n);
}

}  // namespace vc::sim
