#include "simulate/contact/contact.hpp"

#include <cmath>

#include "error.hpp"
#include "format.hpp"

namespace vc::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;

// The material constants every part may use.
ContactLaw material(double young, double poisson, double restitution, double friction) {
  ContactLaw L;
  L.E_star = young / (2.0 * (1.0 - poisson * poisson));
  L.G_star = young / (4.0 * (2.0 - poisson) * (1.0 + poisson));
  const double le = std::log(restitution);
  L.beta = le / std::sqrt(le * le + kPi * kPi);
  L.c_damp = -2.0 * std::sqrt(5.0 / 6.0) * L.beta;
  L.kn43 = 4.0 / 3.0 * L.E_star;
  L.sqrt_2E = std::sqrt(2.0 * L.E_star);
  L.t_ratio = std::sqrt(4.0 * L.G_star / L.E_star);
  L.kt8 = 8.0 * L.G_star;
  L.mu = friction;
  return L;
}
}  // namespace

ContactLaw ContactLaw::from_material(double young, double poisson, double restitution,
                                     double friction) {
  return material(young, poisson, restitution, friction);
}

void HookeNormal::check(const LawParams& p) {
  if (p.hooke_kn < 0 || !std::isfinite(p.hooke_kn))
    throw Error("material.hooke_kn must be > 0 (or 0: derived from material.hooke_velocity)");
  if (p.hooke_kn == 0 && (!(p.hooke_velocity > 0) || !std::isfinite(p.hooke_velocity)))
    throw Error(
        "material.hooke_velocity must be > 0 (the impact speed at which hooke matches hertz)");
}

void HookeNormal::derive(const LawParams& p, ContactLaw& L) {
  if (p.hooke_kn > 0)
    L.kn = p.hooke_kn;
  else {
    // LIGGGHTS' hooke stiffness of two spheres of radius r_ref, mass m_ref: the peak overlap
    // of an impact at hooke_velocity equals that of Hertz
    const double Rs = 0.5 * p.r_ref, ms = 0.5 * p.m_ref, v = p.hooke_velocity;
    L.kn = 16.0 / 15.0 * std::sqrt(Rs) * L.E_star *
           std::pow(15.0 * ms * v * v / (16.0 * std::sqrt(Rs) * L.E_star), 0.2);
  }
  // gamma_n = 2 |beta| sqrt(kn m*): restitution exactly e
  L.gn = -2.0 * L.beta * std::sqrt(L.kn);
}

void EpsdRolling::check(const LawParams& p) {
  if (!(p.rolling_friction > 0) || !std::isfinite(p.rolling_friction))
    throw Error("material.rolling = 'epsd' needs material.rolling_friction > 0");
}

void SjkrCohesion::check(const LawParams& p) {
  if (!(p.cohesion_energy_density > 0) || !std::isfinite(p.cohesion_energy_density))
    throw Error("material.cohesion = 'sjkr' needs material.cohesion_energy_density > 0 (J/m3)");
}

namespace {
// The index of the part of slot `key` named `name` in list L, its parameters checked and its
// constants derived into the law.
template <class L>
int choose(L list, const char* key, const char* what, const std::string& name, const LawParams& p,
           ContactLaw& law) {
  const int i = part_named(list, name);
  if (i < 0)
    throw Error(std::string("material.") + key + " = '" + name + "' is not " + what + " (" +
                part_names(list) + ")");
  with_part(list, i, [&](auto part) {
    using P = typename decltype(part)::type;
    P::check(p);
    P::derive(p, law);
  });
  return i;
}
}  // namespace

ContactLaw ContactLaw::from_parts(const LawParams& p) {
  ContactLaw L = material(p.young, p.poisson, p.restitution, p.friction);
  if (!(p.rolling_friction >= 0) || !std::isfinite(p.rolling_friction))
    throw Error("material.rolling_friction must be >= 0 (got " + fmt("%g", p.rolling_friction) +
                ")");
  if (!(p.cohesion_energy_density >= 0) || !std::isfinite(p.cohesion_energy_density))
    throw Error("material.cohesion_energy_density must be >= 0 (got " +
                fmt("%g", p.cohesion_energy_density) + ")");
  L.normal = choose(NormalParts{}, "normal", "a normal contact law", p.normal, p, L);
  L.tangential =
      choose(TangentialParts{}, "tangential", "a tangential contact law", p.tangential, p, L);
  L.rolling = choose(RollingParts{}, "rolling", "a rolling resistance law", p.rolling, p, L);
  L.cohesion = choose(CohesionParts{}, "cohesion", "a cohesion law", p.cohesion, p, L);
  if (L.uses<EpsdRolling>() && L.uses<NoTangential>())
    throw Error(
        "material.rolling = 'epsd' needs material.tangential = 'mindlin': a rolling resistance "
        "without contact friction acts on spheres that slide instead of rolling");
  return L;
}

std::string ContactLaw::name() const {
  std::string s;
  auto label = [&](auto part) { s += decltype(part)::type::kLabel; };
  with_part(NormalParts{}, normal, label);
  with_part(TangentialParts{}, tangential, label);
  with_part(RollingParts{}, rolling, label);
  with_part(CohesionParts{}, cohesion, label);
  return s;
}

double ContactLaw::collision_time(double mstar, double Rstar, double v) const {
  return with_part(NormalParts{}, normal, [&](auto part) {
    return decltype(part)::type::collision_time(*this, mstar, Rstar, v);
  });
}

double ContactLaw::time_scale(double r_min, double rho, double young, double poisson) const {
  return with_part(NormalParts{}, normal, [&](auto part) {
    return decltype(part)::type::time_scale(*this, r_min, rho, young, poisson);
  });
}

}  // namespace vc::sim
