// Particle input (plain tables, particle files) and the particle file writer
// (schema vanecell.samples/1, docs/DESIGN.md §2): /particles, /snapshots streamed one row per
// snapshot, /contacts with offsets, /walls/name, /monitor series.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "h5.hpp"
#include "scene.hpp"
#include "simulate/engine/engine.hpp"

namespace vc::sim {

/// Initial particle state, one entry per particle, SI units.
struct InitState {
  std::vector<double> x, y, z, vx, vy, vz, wx, wy, wz, radius;
  std::vector<uint64_t> id;  // the particles' own ids where the source has them (dumps,
                             // particle files); empty: the row (a table)
  size_t size() const { return x.size(); }
  // particle files only: the stored scene (TOML) and the vane angle of the snapshot read
  // (root attribute omega times its time), so a vane run can start from it (vane.hpp)
  std::string scene_toml;
  double vane_angle = 0;
  double speed = 0;  // and the speed V it was run at (root attribute speed; 0 for a pack)
  // and of a shear box, the images' offset D = shear_velocity times the snapshot's time (m)
  double shear_offset = 0;
  // and of a chute, its fixed base: rows (ids) 0 .. fixed_count - 1
  size_t fixed_count = 0;
};

/// Reads `x y z vx vy vz wx wy wz radius` lines ('#' starts a comment). Errors name the line.
InitState read_table(const std::string& path);
/// Reads the last snapshot of a particle file (schema vanecell.samples/1).
InitState read_samples(const std::string& path);
/// HDF5 files (by signature) go to read_samples, everything else to read_table.
InitState read_init(const std::string& path);

/// The view of snapshot s of a [S,N,3] snapshot set (layout::samples::snapshot_views).
std::string snapshot_view(long s, const std::string& set);

/// One row of the monitor series.
struct MonitorRow {
  double time, kinetic_energy, vane_torque, bed_height, max_overlap, coordination;
  std::vector<double> wall_torque;  // [K] torque about z on each wall / N m
  std::vector<double> wall_force;   // [K*3] force on each wall / N
};

/// Monitor quantities of the engine's current state (max_overlap: since the last
/// reset_stats(), relative to the smaller radius).
MonitorRow monitor_row(const Engine& e);
/// Top of the bed: 99th percentile of z + r over the particles (robust to a few strays).
double bed_height(const Particles& p);

/// Root attributes of a particle file beyond the provenance.
struct SampleAttrs {
  double speed = 0, omega = 0, d_mean = 0, rho_p = 0, gravity = 0, Ri = 0, Ro = 0;
  double wedge_angle = 2 * kPi, dt = 0;
  double shear_velocity = 0;    // kind shear: gamma_dot Ly of its images (m/s)
  int64_t fixed_particles = 0;  // kind chute: ids 0 .. fixed_particles - 1 are the fixed base
  int64_t blades = 0;
  std::string kind;
};

/// One snapshot's particles in file order (row = particle id), as a segment is read back. Its
/// contacts travel beside it as ContactSpans.
struct SnapshotData {
  double time = 0;
  std::vector<double> pos, vel, ang;  // [N*3]
};
/// The state in file order without holding it whole: fn(q, a) for q = 0 positions, 1
/// velocities, 2 angular velocities, each a [N*3] array by id in one reused buffer (refuses
/// non-finite data). What writers of a running engine use: one array of the state at a time.
void for_each_state_array(const Engine& e, const std::function<void(int, const double*)>& fn);
/// The datasets of for_each_state_array's arrays, by q.
extern const char* const kStateSets[3];
/// Writes contacts as rows [first, first + count(c)) of /contacts: i, j, force, branch, point,
/// through a small buffer, so that the records are held once while a snapshot is written.
void write_contacts(h5::File& f, uint64_t first, const ContactSpans& c);

/// The root attributes of a sample file (speed, omega, d_mean, rho_p, gravity, Ri, Ro,
/// wedge_angle, blades, dt, kind): simulate's writer and simulate import write them alike.
void write_sample_attrs(h5::File& f, const SampleAttrs& a);

class SampleWriter {
 public:
  /// Creates the file at `path` (the caller passes AtomicOutput's tmp path) and writes
  /// provenance, /particles and /walls/name.
  SampleWriter(const std::string& path, const std::string& scene_toml, const Engine& e,
               const SampleAttrs& attrs);
  /// Appends one snapshot (state by id) and the contacts recorded at the last evaluation.
  void snapshot(const Engine& e);
  /// Appends one snapshot given as data (checkpointed runs assemble their segments).
  void append(const SnapshotData& s, const ContactSpans& c);
  void monitor(const MonitorRow& row) { mon_.push_back(row); }
  const std::vector<MonitorRow>& monitor_rows() const { return mon_; }
  /// The open file, for attributes of the run schedule.
  h5::File& file() { return f_; }
  /// Writes offsets, the monitor series and the final attributes; closes the file.
  void finish(double bed_height, const std::vector<std::pair<std::string, double>>& extra);
  long snapshots() const { return nsnap_; }

 private:
  void contacts(const ContactSpans& c);  // a snapshot's contacts and offset; ends it
  h5::File f_;
  size_t n_ = 0, nwalls_ = 0;
  long nsnap_ = 0;
  uint64_t ncontacts_ = 0;
  std::vector<uint64_t> offsets_{0};
  std::vector<MonitorRow> mon_;
};

}  // namespace vc::sim
