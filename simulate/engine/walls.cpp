#include "simulate/engine/walls.hpp"

#include <cmath>

#include "error.hpp"

namespace vc::sim {

Wall Wall::plane(std::string name, double px, double py, double pz, double nx, double ny,
                 double nz) {
  Wall w;
  w.name = std::move(name);
  w.kind = WallKind::Plane;
  const double l = std::sqrt(nx * nx + ny * ny + nz * nz);
  if (!(l > 0)) throw Error("wall " + w.name + ": plane normal must be nonzero");
  w.px = px;
  w.py = py;
  w.pz = pz;
  w.nx = nx / l;
  w.ny = ny / l;
  w.nz = nz / l;
  return w;
}

Wall Wall::cylinder(std::string name, double R, bool inside) {
  Wall w;
  w.name = std::move(name);
  w.kind = WallKind::Cylinder;
  if (!(R > 0)) throw Error("wall " + w.name + ": cylinder radius must be > 0");
  w.R = R;
  w.inside = inside;
  return w;
}

Wall Wall::plate(std::string name, double theta0, double r0, double r1, double thickness, double z0,
                 double z1) {
  Wall w;
  w.name = std::move(name);
  w.kind = WallKind::Plate;
  if (!(r1 > r0) || !(thickness > 0) || !(z1 > z0))
    throw Error("wall " + w.name + ": plate needs r1 > r0, thickness > 0, z1 > z0");
  w.theta0 = theta0;
  w.r0 = r0;
  w.r1 = r1;
  w.half_thickness = 0.5 * thickness;
  w.z0 = z0;
  w.z1 = z1;
  return w;
}

bool Wall::sweeps() const {
  if (omega == 0) return false;
  if (kind == WallKind::Cylinder) return false;            // axisymmetric
  if (kind == WallKind::Plane) return nx != 0 || ny != 0;  // a horizontal plane is invariant
  return true;
}

double Wall::sweep_arm(double rho_max) const {
  if (kind == WallKind::Plate) return std::fmax(r1, 0.0) + half_thickness;
  if (kind == WallKind::Plane) return rho_max + std::hypot(px, py);
  return 0;
}

}  // namespace vc::sim
