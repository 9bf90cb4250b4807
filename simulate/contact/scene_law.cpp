#include "simulate/contact/scene_law.hpp"

#include <algorithm>

namespace vc::sim {

ContactLaw contact_law(const Scene& s) {
  const auto& m = s.material;
  const double r = 0.5 * s.particles.d_mean,
               mass = s.particles.density * 4.0 / 3.0 * kPi * r * r * r;
  LawParams p;
  p.normal = m.normal;
  p.tangential = m.tangential;
  p.rolling = m.rolling;
  p.cohesion = m.cohesion;
  p.young = m.young;
  p.poisson = m.poisson;
  p.restitution = m.restitution;
  p.friction = m.friction;
  p.rolling_friction = m.rolling_friction;
  p.hooke_kn = m.hooke_kn;
  p.hooke_velocity = m.hooke_velocity;
  p.cohesion_energy_density = m.cohesion_energy_density;
  p.r_ref = r;
  p.m_ref = mass;
  return ContactLaw::from_parts(p);
}

double time_step(const Scene& s, double r_min_present) {
  const double r_nominal = 0.5 * s.particles.d_mean * (1.0 - s.particles.polydispersity);
  const double r = std::min(r_nominal, r_min_present);
  return s.run.dt_fraction *
         contact_law(s).time_scale(r, s.particles.density, s.material.young, s.material.poisson);
}

}  // namespace vc::sim
