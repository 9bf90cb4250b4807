// Particles as a structure of arrays (one contiguous array per component), so the force
// loop streams exactly the components it needs and vectorises where it can.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

namespace vc::sim {

// A fixed row's mass: m_i + kFixedMass == kFixedMass in double for every mobile grain below
// 1e13 kg, so that m* = m_i m_j / (m_i + m_j) is the mobile partner's mass m_i.
constexpr double kFixedMass = 1e30;

struct Particles {
  // State (SI). Rows [0, n_real) are real particles; rows [n_real, size()) are reserved for
  // ghost images (rotational-periodic wedge, simulate/engine/wedge.hpp): they are read by the force
  // loop but never integrated and never receive forces (see Engine, "ghost layer").
  std::vector<double> x, y, z;      // centre / m
  std::vector<double> vx, vy, vz;   // velocity / m s-1
  std::vector<double> wx, wy, wz;   // angular velocity / rad s-1
  std::vector<double> fx, fy, fz;   // force / N
  std::vector<double> tx, ty, tz;   // torque about the centre / N m
  std::vector<double> radius;       // m
  std::vector<double> mass;         // kg
  std::vector<double> inv_mass;     // 1/kg
  std::vector<double> inertia;      // kg m2 (solid sphere: 2/5 m R^2)
  std::vector<double> inv_inertia;  // 1/(kg m2)
  std::vector<uint64_t> id;         // stable id = row in every output file
  size_t n_real = 0;

  size_t size() const { return x.size(); }
  void resize(size_t n);
  /// Adds one solid sphere of density rho; returns its row.
  size_t add(double px, double py, double pz, double r, double rho);
  /// Fixes row k in place (a chute's base grain): it keeps its position and zero velocity
  /// whatever the forces (inverse mass and inertia 0), and counts as a body of infinite mass in
  /// a contact's effective mass m* (kFixedMass: m* is then the other partner's, exactly, as
  /// with LIGGGHTS' frozen particles).
  void fix(size_t k);
  bool fixed(size_t k) const { return inv_mass[k] == 0; }
  /// Row `to` takes row `from`'s sphere: radius, mass, inertia and id (a ghost its owner's).
  void copy_sphere(size_t from, size_t to);
  /// Reorders rows [0, n) so that new row k holds old row order[k] (spatial sort).
  void permute(const std::vector<uint32_t>& order);
};

}  // namespace vc::sim
