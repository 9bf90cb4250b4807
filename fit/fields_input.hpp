// The fields of a fields file the fits use (read with common/fields_file), and the rows and
// columns the fits select in them.
#pragma once
#include <initializer_list>
#include <map>
#include <string>
#include <vector>

#include "scene.hpp"

namespace vc::fit {

struct FieldsData {
  std::string path;
  std::string scene_toml;                          // root attribute `scene`
  Scene scene;                                     // parsed from it
  double speed = 0, omega = 0;                     // V (-), rad/s
  double d = 0, rho_p = 0, gravity = 0;            // m, kg/m3, m/s2
  double Ri = 0, Ro = 0, bed_height = 0, bin = 0;  // m
  // the fields of a homogeneous flow (geometry.kind = shear, or chute): r is the gradient
  // direction (the box's y, the chute's height z), every valid bin a point of the local
  // rheology (no tip layer, no depths)
  bool planar = false;
  std::vector<double> r, z;  // bin centres, m
  size_t nr = 0, nz = 0;
  // [nr, nz] row-major, index i*nz + j; NaN where the field's group is not valid
  std::vector<double> phi, v_theta, T, P, tau, gamma_dot, eta, mu, I;
  std::vector<double> se_phi, se_v_theta, se_T, se_P, se_tau, se_gamma_dot, se_eta, se_mu, se_I;
  // 1 where the field group (layout::fields::group) is usable, per group
  std::map<std::string, std::vector<uint8_t>> valid_group;

  size_t idx(size_t i, size_t j) const { return i * nz + j; }
  /// 1 where every one of the groups is usable: a fit takes the bins valid for the groups of
  /// the fields it reads, so a field undefined in some bins does not remove them from the others.
  std::vector<uint8_t> valid_in(std::initializer_list<const char*> groups) const;
  /// Characteristic pressure Pm = 0.6 rho_p g Hm (Hm from the scene), Pa.
  double Pm() const;
  /// Grid row nearest to the depth (in d) below the free surface; vc::Error if it lies
  /// outside the grid by more than half a bin.
  size_t row_at_depth(double depth_d) const;
  /// First radial bin whose centre lies beyond the vane tip (the layer next to it).
  size_t tip_column() const;
  /// The velocity profile of grid row j as the velocity fits take it: the bins from
  /// tip_column() outwards where the mean velocity (group density) is valid,
  /// x = (r - Ri)/(Ro - Ri), u = v_theta/(Omega Ri) and its standard error su, up to the
  /// first bin whose mean v_theta is not positive (the fits take its logarithm; beyond it
  /// the creeping outer region is noise about zero, and cutting there, rather than
  /// dropping single bins, keeps no upward-biased tail). Returns the tip speed Omega Ri,
  /// m/s; *cut, if given, the number of valid bins left out beyond the cut.
  double velocity_profile(size_t j, std::vector<double>& x, std::vector<double>& u,
                          std::vector<double>& su, size_t* cut = nullptr) const;
};

/// Reads and checks one fields file; every problem is a one-line vc::Error naming the file.
FieldsData read_fields(const std::string& path);

}  // namespace vc::fit
