// The contact law and the time step a scene asks for.
#pragma once
#include "scene.hpp"
#include "simulate/contact/contact.hpp"

namespace vc::sim {

/// The scene's contact law (material.normal / tangential / rolling and their parameters);
/// throws a one-line vc::Error for an unknown part, a parameter out of range or a combination
/// the engine cannot run.
ContactLaw contact_law(const Scene& s);
/// Time step: dt_fraction * the law's time scale (hertz: Rayleigh time of the smallest
/// particle; hooke: collision time of two of them), the smallest particle being the smaller
/// of the scene's nominal smallest radius and the smallest radius present.
double time_step(const Scene& s, double r_min_present);
}  // namespace vc::sim
