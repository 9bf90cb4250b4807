// `simulate import`: particle dumps of LIGGGHTS or LAMMPS (`dump custom` text, optionally
// gzipped) and their contact dumps (`dump local` of LIGGGHTS `compute pair/gran/local` or of
// LAMMPS `compute property/local patom1 patom2` + `compute pair/local fx fy fz`) into a
// samples file (schema vanecell.samples/1, docs/DESIGN.md "Samples file" and "Importing
// LIGGGHTS and LAMMPS dumps"), so that average, fit and solve_profile run on another code's
// data.
#pragma once
#include <string>
#include <vector>

#include "scene.hpp"

namespace vc::sim {

struct ImportOptions {
  std::string dump;      // glob of the particle dumps ('dump.*.txt'), or one file
  std::string contacts;  // glob of the contact dumps (empty: none, kinetic stress only)
  std::string contact_columns = "auto";  // names of the contact dump's columns, or auto
  std::string out;                       // samples file to write
  double speed = 0;                      // dimensionless vane speed V of the run (kind vane)
  double dt = 0;                         // time step of the run / s (0: the scene's)
  bool quiet = false;
};

/// One particle snapshot of a dump, rows sorted by id.
struct DumpSnapshot {
  long timestep = 0;
  std::vector<int64_t> id;
  std::vector<double> pos, vel, ang;  // [N*3]
  std::vector<double> radius;         // [N]
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  bool periodic[3] = {false, false, false};
};

/// One contact snapshot: pairs by particle id, force on id1 from id2.
struct ContactSnapshot {
  long timestep = 0;
  std::vector<int64_t> id1, id2;
  std::vector<double> force;  // [C*3]
};

/// Every snapshot of the particle dumps matched by `pattern`, in timestep order. Errors name
/// the file (and line): triclinic box, local dump given, missing or unknown columns, changing
/// particle set or radii, timestep not increasing, truncated file.
std::vector<DumpSnapshot> read_particle_dumps(const std::string& pattern);
/// Every snapshot of the contact dumps matched by `pattern` (columns: see ImportOptions).
std::vector<ContactSnapshot> read_contact_dumps(const std::string& pattern,
                                                const std::string& columns);

/// The whole stage: read, check against the scene, write `o.out` atomically.
void import_stage(const Scene& s, const std::string& scene_toml, const ImportOptions& o);

}  // namespace vc::sim
