#include "fields_input.hpp"

#include <cmath>

#include "error.hpp"
#include "fields_file.hpp"
#include "layout.hpp"

namespace vc::fit {

namespace L = vc::layout;

std::vector<uint8_t> FieldsData::valid_in(std::initializer_list<const char*> groups) const {
  std::vector<uint8_t> m(nr * nz, 1);
  for (const char* g : groups) {
    const auto it = valid_group.find(g);
    if (it == valid_group.end())
      throw Error(path + ": no validity of the field group '" + std::string(g) + "'");
    for (size_t q = 0; q < m.size(); ++q) m[q] = m[q] && it->second[q];
  }
  return m;
}

double FieldsData::Pm() const { return 0.6 * rho_p * gravity * scene.geometry.Hm * d; }

size_t FieldsData::row_at_depth(double depth_d) const {
  double zt = bed_height - depth_d * d;
  size_t best = 0;
  for (size_t j = 1; j < nz; ++j)
    if (std::fabs(z[j] - zt) < std::fabs(z[best] - zt)) best = j;
  double half = (bin > 0 ? 0.5 * bin : 0.5 * d) * (1.0 + 1e-9);
  if (std::fabs(z[best] - zt) > half)
    throw Error(path + ": depth " + std::to_string(depth_d) + " d (z = " + std::to_string(zt) +
                " m) lies outside the grid " + L::fields::grid_z);
  return best;
}

size_t FieldsData::tip_column() const {
  for (size_t i = 0; i < nr; ++i)
    if (r[i] > Ri) return i;
  throw Error(path + ": " + L::fields::grid_r + ": no bin beyond the vane tip Ri");
}

double FieldsData::velocity_profile(size_t j, std::vector<double>& x, std::vector<double>& u,
                                    std::vector<double>& su, size_t* cut) const {
  const double vt = omega * Ri;
  const auto valid = valid_in({L::fields::group::density});
  bool ended = false;
  if (cut) *cut = 0;
  for (size_t i = tip_column(); i < nr; ++i) {
    size_t id = idx(i, j);
    if (!valid[id]) continue;
    if (ended || !(v_theta[id] > 0)) {
      ended = true;
      if (cut) ++*cut;
      continue;
    }
    x.push_back((r[i] - Ri) / (Ro - Ri));
    u.push_back(v_theta[id] / vt);
    su.push_back(se_v_theta[id] / vt);
  }
  return vt;
}

FieldsData read_fields(const std::string& path) {
  const FieldsFile f = FieldsFile::open(path);
  FieldsData F;
  F.path = path;
  F.speed = f.attr(L::samples::attr_speed);
  F.omega = f.attr(L::samples::attr_omega);
  F.d = f.attr(L::samples::attr_d_mean);
  F.rho_p = f.attr(L::samples::attr_rho_p);
  F.gravity = f.attr(L::samples::attr_gravity);
  F.Ri = f.attr(L::samples::attr_Ri);
  F.Ro = f.attr(L::samples::attr_Ro);
  F.bed_height = f.attr(L::samples::attr_bed_height);
  F.bin = f.attr(L::fields::attr_bin);
  F.scene_toml = f.scene_toml();
  try {
    F.scene = parse_scene(F.scene_toml);
  } catch (const std::exception& e) {
    throw Error(path + ": /: attribute '" + L::attr_scene + "': " + e.what());
  }
  F.planar = F.scene.geometry.kind == "shear" || F.scene.geometry.kind == "chute";
  if (!(F.d > 0) || !(F.rho_p > 0) ||
      (!F.planar && (!(F.Ro > F.Ri) || !(F.Ri > 0) || !(F.bed_height > 0))))
    throw Error(path +
                ": /: inconsistent root attributes (need d_mean, rho_p, Ri > 0, Ro > Ri, "
                "bed_height > 0)");
  F.r = f.r();
  F.z = f.z();
  F.nr = F.r.size();
  F.nz = F.z.size();
  auto field = [&](const char* name, std::vector<double>& v, std::vector<double>& se) {
    v = f.scalar(name);
    se = f.scalar_stderr(name);
  };
  namespace S = L::fields::scalar;
  field(S::phi, F.phi, F.se_phi);
  field(S::v_theta, F.v_theta, F.se_v_theta);
  field(S::T, F.T, F.se_T);
  field(S::P, F.P, F.se_P);
  field(S::tau, F.tau, F.se_tau);
  field(S::gamma_dot, F.gamma_dot, F.se_gamma_dot);
  field(S::eta, F.eta, F.se_eta);
  field(S::mu, F.mu, F.se_mu);
  field(S::I, F.I, F.se_I);
  for (const char* g : L::fields::group_names) F.valid_group[g] = f.valid({g});
  return F;
}

}  // namespace vc::fit
