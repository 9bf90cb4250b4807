#include "contact.hpp"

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

ContactLaw ContactLaw::from_parts(const std::string& normal, const std::string& tangential,
                                  const std::string& rolling, double young, double poisson,
                                  double restitution, double friction, double mu_r, double hooke_kn,
                                  double hooke_v, double r_ref, double m_ref) {
  ContactLaw L = material(young, poisson, restitution, friction);
  if (normal == "hertz")
    L.normal = NormalKind::Hertz;
  else if (normal == "hooke")
    L.normal = NormalKind::Hooke;
  else
    throw Error("material.normal = '" + normal + "' is not a normal contact law (hertz | hooke)");
  if (tangential == "mindlin")
    L.tangential = TangentialKind::Mindlin;
  else if (tangential == "none")
    L.tangential = TangentialKind::None;
  else
    throw Error("material.tangential = '" + tangential +
                "' is not a tangential contact law (mindlin | none)");
  if (rolling == "none")
    L.rolling = RollingKind::None;
  else if (rolling == "epsd")
    L.rolling = RollingKind::Epsd;
  else
    throw Error("material.rolling = '" + rolling +
                "' is not a rolling resistance law (none | epsd)");
  if (!(mu_r >= 0) || !std::isfinite(mu_r))
    throw Error("material.rolling_friction must be >= 0 (got " + fmt("%g", mu_r) + ")");
  if (L.rolling == RollingKind::Epsd && !(mu_r > 0))
    throw Error("material.rolling = 'epsd' needs material.rolling_friction > 0");
  if (L.rolling == RollingKind::Epsd && L.tangential == TangentialKind::None)
    throw Error(
        "material.rolling = 'epsd' needs material.tangential = 'mindlin': a rolling resistance "
        "without "
        "contact friction acts on spheres that slide instead of rolling");
  L.mu_r = mu_r;
  if (L.normal == NormalKind::Hooke) {
    if (hooke_kn < 0 || !std::isfinite(hooke_kn))
      throw Error("material.hooke_kn must be > 0 (or 0: derived from material.hooke_velocity)");
    if (hooke_kn > 0)
      L.kn = hooke_kn;
    else {
      if (!(hooke_v > 0) || !std::isfinite(hooke_v))
        throw Error(
            "material.hooke_velocity must be > 0 (the impact speed at which hooke matches hertz)");
      // LIGGGHTS' hooke stiffness of two spheres of radius r_ref, mass m_ref: the peak overlap
      // of an impact at hooke_v equals that of Hertz
      const double Rs = 0.5 * r_ref, ms = 0.5 * m_ref;
      L.kn = 16.0 / 15.0 * std::sqrt(Rs) * L.E_star *
             std::pow(15.0 * ms * hooke_v * hooke_v / (16.0 * std::sqrt(Rs) * L.E_star), 0.2);
    }
    // gamma_n = 2 |beta| sqrt(kn m*): restitution exactly e
    L.gn = -2.0 * L.beta * std::sqrt(L.kn);
  }
  return L;
}

std::string ContactLaw::name() const {
  std::string s = normal == NormalKind::Hertz ? "hertz" : "hooke";
  s += tangential == TangentialKind::Mindlin ? "+mindlin" : "+frictionless";
  if (rolling == RollingKind::Epsd) s += "+epsd";
  return s;
}

double ContactLaw::collision_time(double mstar, double Rstar, double v) const {
  if (normal == NormalKind::Hooke) return hooke_time(*this, mstar);
  return hertz_time(mstar, Rstar, E_star, v);
}

double ContactLaw::time_scale(double r_min, double rho, double young, double poisson) const {
  if (normal == NormalKind::Hooke) {
    const double m = rho * 4.0 / 3.0 * kPi * r_min * r_min * r_min;
    return hooke_time(*this, 0.5 * m);
  }
  return rayleigh_time(r_min, rho, young, poisson);
}

}  // namespace vc::sim
