// Analytic walls (docs/DESIGN.md §5): planes, z-axis cylinders and finite plates (vane blades),
// each rigidly rotating about the z axis at a constant angular speed omega. A wall acts on
// a sphere through the same Hertz-Mindlin law as a particle, with infinite radius and mass.
// No virtual calls: the geometry is a switch on a small enum, evaluated only for the
// (particle, wall) pairs of the wall neighbour list.
#pragma once
#include <cmath>
#include <string>

namespace vc::sim {

enum class WallKind { Plane, Cylinder, Plate };

struct Wall {
  std::string name;  // written to /walls/name (bottom, outer, vane, ...)
  WallKind kind = WallKind::Plane;
  // Plane: a point (px, py, pz) on it and the unit normal (nx, ny, nz) towards the particles,
  // both given at angle 0 (rotated about z by theta(t) when omega != 0).
  double px = 0, py = 0, pz = 0, nx = 0, ny = 0, nz = 1;
  // Cylinder: axis = z axis, radius R; inside = true: particles live at r < R (outer wall),
  // false: at r > R (vane shaft).
  double R = 0;
  bool inside = true;
  // Plate (blade): at angle theta(t) it spans radial distance [r0, r1] along the direction
  // (cos theta, sin theta, 0), thickness 2*half_thickness across it, z in [z0, z1].
  double r0 = 0, r1 = 0, half_thickness = 0, z0 = 0, z1 = 0;
  // Rigid rotation about z: theta(t) = theta0 + omega t.
  double theta0 = 0, omega = 0;
  bool vane = false;      // its torque about z is summed into monitor vane_torque
  double friction = 0.2;  // sliding friction particle-wall

  static Wall plane(std::string name, double px, double py, double pz, double nx, double ny,
                    double nz);
  static Wall cylinder(std::string name, double R, bool inside);
  static Wall plate(std::string name, double theta0, double r0, double r1, double thickness,
                    double z0, double z1);

  /// True if a particle's distance to this wall can change while it rotates (blades,
  /// vertical planes); such walls enter the neighbour-list rebuild criterion.
  bool sweeps() const;
  /// Largest distance any point of the wall within radius rho_max of the axis moves per
  /// unit angle (used with |omega| elapsed time for the rebuild criterion).
  double sweep_arm(double rho_max) const;
};

/// The wall's pose at one time step: rotation precomputed once per step.
struct WallPose {
  double c = 1, s = 0;  // cos, sin of theta(t)
  double omega = 0;
};

/// Closest-point query: distance D from the sphere centre p to the wall surface, the surface
/// point q and the unit normal n pointing from the wall towards the centre (p = q + D n).
/// D < 0 means the centre is inside the wall's solid (a plate penetrated): the caller's
/// overlap guard stops the run.
struct WallHit {
  double D, qx, qy, qz, nx, ny, nz;
};

inline WallHit wall_query(const Wall& w, const WallPose& ps, double x, double y, double z) {
  WallHit h{};
  switch (w.kind) {
    case WallKind::Plane: {
      // rotate the reference point and normal by theta
      const double ppx = ps.c * w.px - ps.s * w.py, ppy = ps.s * w.px + ps.c * w.py;
      const double nnx = ps.c * w.nx - ps.s * w.ny, nny = ps.s * w.nx + ps.c * w.ny;
      h.D = (x - ppx) * nnx + (y - ppy) * nny + (z - w.pz) * w.nz;
      h.nx = nnx;
      h.ny = nny;
      h.nz = w.nz;
      h.qx = x - h.D * nnx;
      h.qy = y - h.D * nny;
      h.qz = z - h.D * w.nz;
      break;
    }
    case WallKind::Cylinder: {
      const double rho = std::sqrt(x * x + y * y);
      const double ex = rho > 0 ? x / rho : 1.0, ey = rho > 0 ? y / rho : 0.0;
      h.D = w.inside ? w.R - rho : rho - w.R;
      const double sgn = w.inside ? -1.0 : 1.0;
      h.nx = sgn * ex;
      h.ny = sgn * ey;
      h.nz = 0;
      h.qx = w.R * ex;
      h.qy = w.R * ey;
      h.qz = z;
      break;
    }
    case WallKind::Plate: {
      // plate frame: u along the blade, v across it
      const double u = ps.c * x + ps.s * y, v = -ps.s * x + ps.c * y;
      const double qu = std::fmin(std::fmax(u, w.r0), w.r1);
      const double qv = std::fmin(std::fmax(v, -w.half_thickness), w.half_thickness);
      const double qz = std::fmin(std::fmax(z, w.z0), w.z1);
      double du = u - qu, dv = v - qv, dz = z - qz;
      double D = std::sqrt(du * du + dv * dv + dz * dz);
      double lnu, lnv, lnz;
      if (D > 0) {
        lnu = du / D;
        lnv = dv / D;
        lnz = dz / D;
        h.D = D;
        h.qx = ps.c * qu - ps.s * qv;
        h.qy = ps.s * qu + ps.c * qv;
        h.qz = qz;
      } else {
        // centre inside the plate: push out through the nearest face (negative distance)
        const double f[6] = {u - w.r0, w.r1 - u, v + w.half_thickness, w.half_thickness - v,
                             z - w.z0, w.z1 - z};
        int k = 0;
        for (int m = 1; m < 6; ++m)
          if (f[m] < f[k]) k = m;
        const double nu[6] = {-1, 1, 0, 0, 0, 0}, nv[6] = {0, 0, -1, 1, 0, 0},
                     nz[6] = {0, 0, 0, 0, -1, 1};
        lnu = nu[k];
        lnv = nv[k];
        lnz = nz[k];
        h.D = -f[k];
        const double su = u - h.D * lnu, sv = v - h.D * lnv;
        h.qx = ps.c * su - ps.s * sv;
        h.qy = ps.s * su + ps.c * sv;
        h.qz = z - h.D * lnz;
      }
      h.nx = ps.c * lnu - ps.s * lnv;
      h.ny = ps.s * lnu + ps.c * lnv;
      h.nz = lnz;
      break;
    }
  }
  return h;
}

}  // namespace vc::sim
