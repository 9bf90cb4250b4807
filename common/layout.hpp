// Dataset paths and schema names of the files of docs/DESIGN.md §2. Every reader
// and writer uses these constants; no dataset name is spelled anywhere else.
#pragma once

namespace vc::layout {

// Root attributes of every file the pipeline writes (common/provenance).
inline constexpr const char* attr_schema = "schema";
inline constexpr const char* attr_writer = "writer";
inline constexpr const char* attr_scene = "scene";  // the resolved scene, TOML text

namespace samples {
inline constexpr const char* schema = "vanecell.samples/1";
inline constexpr const char* radius = "/particles/radius";
inline constexpr const char* id = "/particles/id";
inline constexpr const char* time = "/snapshots/time";
inline constexpr const char* position = "/snapshots/position";
inline constexpr const char* velocity = "/snapshots/velocity";
inline constexpr const char* angular_velocity = "/snapshots/angular_velocity";
// additive (simulate run): /snapshot_views/<s>/<position|velocity|angular_velocity>, snapshot
// s of each [S,N,3] set as an [N,3] virtual dataset (no data of its own), for readers that
// cannot select a slab (ParaView's Xdmf3 readers: simulate/run/xdmf.hpp)
inline constexpr const char* snapshot_views = "/snapshot_views";
inline constexpr const char* contact_offset = "/contacts/offset";
inline constexpr const char* contact_i = "/contacts/i";
inline constexpr const char* contact_j = "/contacts/j";
inline constexpr const char* contact_force = "/contacts/force";
inline constexpr const char* contact_branch = "/contacts/branch";
inline constexpr const char* contact_point = "/contacts/point";
inline constexpr const char* wall_name = "/walls/name";
inline constexpr const char* monitor_group = "/monitor";
inline constexpr const char* monitor_time = "/monitor/time";
inline constexpr const char* monitor_kinetic_energy = "/monitor/kinetic_energy";
inline constexpr const char* monitor_vane_torque = "/monitor/vane_torque";
inline constexpr const char* monitor_bed_height = "/monitor/bed_height";
inline constexpr const char* monitor_max_overlap = "/monitor/max_overlap";
inline constexpr const char* monitor_coordination = "/monitor/coordination";
// additive (simulate): per-wall series, [M,K] torque about z and [M,K,3] force on wall k
inline constexpr const char* monitor_wall_torque = "/monitor/wall_torque";
inline constexpr const char* monitor_wall_force = "/monitor/wall_force";
// root attributes
inline constexpr const char* attr_speed = "speed";
inline constexpr const char* attr_omega = "omega";
// kind shear: the speed of the box above relative to the box below, gamma_dot Ly (m/s)
inline constexpr const char* attr_shear_velocity = "shear_velocity";
// kind chute: particles 0 .. fixed_particles - 1 are the base's fixed grains
inline constexpr const char* attr_fixed_particles = "fixed_particles";
inline constexpr const char* attr_d_mean = "d_mean";
inline constexpr const char* attr_rho_p = "rho_p";
inline constexpr const char* attr_gravity = "gravity";
inline constexpr const char* attr_Ri = "Ri";
inline constexpr const char* attr_Ro = "Ro";
inline constexpr const char* attr_bed_height = "bed_height";
inline constexpr const char* attr_wedge_angle = "wedge_angle";
inline constexpr const char* attr_blades = "blades";
inline constexpr const char* attr_dt = "dt";
// what /contacts holds (simulate import): "pairs" (particle-particle contacts, no wall
// contacts) or "none" (no contact data: the contact stress is missing, average gives the
// kinetic stress only). Absent: every contact of the run (simulate run, pack).
inline constexpr const char* attr_contacts = "contacts";
inline constexpr const char* contacts_pairs = "pairs";
inline constexpr const char* contacts_none = "none";
}  // namespace samples

namespace fields {
// Version 2 adds /valid/<group>; readers still accept version 1 files (their /fields/valid
// then stands for every group, common/fields_file.cpp).
inline constexpr const char* schema = "vanecell.fields/2";
inline constexpr const char* schema_v1 = "vanecell.fields/1";
inline constexpr const char* grid_r = "/grid/r";
inline constexpr const char* grid_z = "/grid/z";
inline constexpr const char* fields_group = "/fields/";  // + scalar or tensor name
inline constexpr const char* stderr_group = "/stderr/";  // + scalar name
inline constexpr const char* valid = "/fields/valid";    // every group valid
inline constexpr const char* valid_group = "/valid/";    // + group name: that group valid
// The field groups (average/field_sets.hpp), each with its own validity /valid/<group>.
namespace group {
inline constexpr const char* density = "density";          // phi, v_r, v_theta, v_z
inline constexpr const char* mean_shear = "mean_shear";    // gamma_dot_v
inline constexpr const char* kinetic = "kinetic";          // T, sigma_kinetic
inline constexpr const char* contact = "contact";          // sigma_contact
inline constexpr const char* stress = "stress";            // P, tau, sigma_rr.., sigma
inline constexpr const char* strain_rate = "strain_rate";  // gamma_dot, strain, D
inline constexpr const char* rheology = "rheology";        // eta, mu, I
}  // namespace group
inline constexpr const char* group_names[] = {group::density, group::mean_shear, group::kinetic,
                                              group::contact, group::stress,     group::strain_rate,
                                              group::rheology};
// The scalar fields, one name each (dataset fields_group + name, its error stderr_group + name).
namespace scalar {
inline constexpr const char* phi = "phi";
inline constexpr const char* v_r = "v_r";
inline constexpr const char* v_theta = "v_theta";
inline constexpr const char* v_z = "v_z";
inline constexpr const char* T = "T";
inline constexpr const char* P = "P";
inline constexpr const char* tau = "tau";
inline constexpr const char* gamma_dot = "gamma_dot";
inline constexpr const char* gamma_dot_v = "gamma_dot_v";
inline constexpr const char* eta = "eta";
inline constexpr const char* mu = "mu";
inline constexpr const char* I = "I";
inline constexpr const char* strain = "strain";
}  // namespace scalar
// The [nr, nz, 3, 3] tensor fields (cylindrical components r, theta, z).
namespace tensor {
inline constexpr const char* sigma = "sigma";
inline constexpr const char* sigma_kinetic = "sigma_kinetic";
inline constexpr const char* sigma_contact = "sigma_contact";
inline constexpr const char* D = "D";
}  // namespace tensor
// Additions of the average stage (additive to the first field list): the normal stresses as
// scalars (with standard errors), bin edges and sample counts per bin.
namespace scalar {
inline constexpr const char* sigma_rr = "sigma_rr";
inline constexpr const char* sigma_thetatheta = "sigma_thetatheta";
inline constexpr const char* sigma_zz = "sigma_zz";
}  // namespace scalar
inline constexpr const char* grid_r_edges = "/grid/r_edges";
inline constexpr const char* grid_z_edges = "/grid/z_edges";
inline constexpr const char* n_particles =
    "/samples/n_particles";                                 // particle centres, all snapshots
inline constexpr const char* n_pairs = "/samples/n_pairs";  // velocity pairs of Eq. 8
inline constexpr const char* attr_bin = "bin";
inline constexpr const char* attr_window = "window";
inline constexpr const char* attr_n_snapshots = "n_snapshots";
}  // namespace fields

namespace closures {
inline constexpr const char* schema = "vanecell.closures/1";
inline constexpr const char* inputs = "/inputs";                // [F] string: fields files fitted
inline constexpr const char* speeds = "/speeds";                // [F] f64: their vane speeds V
inline constexpr const char* attr_closure_set = "closure_set";  // root: paper | literature
// attributes of every fit group (/mu_I, /T_scaling, /viscosity, /mu_KT, /stress/..., ...)
inline constexpr const char* attr_state = "state";            // ok | failed | pending
inline constexpr const char* attr_parameters = "parameters";  // comma-separated names
inline constexpr const char* attr_values = "values";          // [p] f64
inline constexpr const char* attr_stderr = "stderr";          // [p] f64
inline constexpr const char* attr_covariance = "covariance";  // [p*p] f64, row-major
inline constexpr const char* attr_n_points = "n_points";
inline constexpr const char* attr_residual = "residual";  // reduced chi-square
// the fit groups other tools read: the temperature fit's L~ and the viscosity law's a, b
inline constexpr const char* temperature = "/temperature";
inline constexpr const char* attr_L_tilde = "L_tilde";
inline constexpr const char* viscosity = "/viscosity";
inline constexpr const char* attr_viscosity_a = "a";
inline constexpr const char* attr_viscosity_b = "b";
}  // namespace closures

namespace profile {
inline constexpr const char* schema = "vanecell.profile/1";
inline constexpr const char* r = "/r";
inline constexpr const char* T = "/T";
inline constexpr const char* T_dem = "/T_dem";          // DEM T at the DEM radii /r_dem
inline constexpr const char* r_dem = "/r_dem";          // m, radii of the DEM bins used
inline constexpr const char* T_dem_err = "/T_dem_err";  // standard errors of /T_dem
inline constexpr const char* T_at_dem = "/T_at_dem";    // model T interpolated at /r_dem
}  // namespace profile

}  // namespace vc::layout
