// average: axisymmetric time-volume coarse graining of a particle file into the continuum
// fields of docs/DESIGN.md §6 (paper section 2.3, Eqs. 3-8, 11, 13; Appendix C).
#pragma once
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace vc::average {

enum class Kernel { box, gaussian };

/// Every option of the stage. NaN means "take the value from the input file's scene
/// ([analysis] section)", so a scene's analysis defaults travel with its data.
struct Params {
  std::string in;               // particle file (vanecell.samples/1)
  std::string out;              // fields file (vanecell.fields/2)
  double bin = NAN;             // bin size / d_mean (scene analysis.bin, paper 2)
  double zmin = NAN;            // Hmin / d_mean: bins whose bottom is lower are not valid
  double strain_min = NAN;      // accumulated strain gamma_dot*window needed for valid
  double tmin = -INFINITY;      // s: first snapshot time used
  double tmax = INFINITY;       // s: last snapshot time used
  long first = 0;               // first snapshot index used
  long last = -1;               // last snapshot index used (-1: the last one)
  long stride = 1;              // use every stride-th snapshot of the range
  Kernel kernel = Kernel::box;  // box bins (paper) or Gaussian coarse graining
  double width = 0.5;           // Gaussian standard deviation / bin size
  long min_samples = 50;        // particle centres (and velocity pairs) per bin, all snapshots
  int blocks = 10;              // blocks of snapshots for the standard errors
  int threads = 0;              // OpenMP threads (0: all)
  bool quiet = false;           // no progress on stderr
};

/// The fields of one (r, z) grid; arrays are [nr*nz] row-major in r (index ir*nz + iz);
/// tensors [nr*nz*9] in the local (r, theta, z) basis, compression positive.
struct Fields {
  size_t nr = 0, nz = 0;
  std::vector<double> r_edges, z_edges, r, z;                          // m
  std::map<std::string, std::vector<double>> scalar, stderr_, tensor;  // by field name
  std::vector<uint8_t> valid;                                          // every field set valid
  std::map<std::string, std::vector<uint8_t>> valid_set;               // by set (group) name
  std::vector<double> n_particles, n_pairs;  // samples per bin, all snapshots
  double bin = 0, window = 0, d_mean = 0, rho_p = 0;
  long n_snapshots = 0, first = 0, last = 0;
  int blocks = 0;
  double zmin = 0, strain_min = 0;  // resolved (in units of d)
  double bin_d = 0;
  std::string scene;  // resolved scene (analysis keys updated)
};

/// Scalar and [3,3] tensor fields written, and the field sets (groups) that own them, all as
/// listed by the sets of field_sets.hpp.
const std::vector<std::string>& scalar_field_names();
const std::vector<std::string>& tensor_field_names();
const std::vector<std::string>& field_set_names();
/// The field set (group) of each field, by field name.
const std::map<std::string, std::string>& field_set_of();

/// Reads and checks the particle file, streams the selected snapshots and returns the fields.
Fields compute_fields(const Params& p);
/// Writes a fields file atomically (out.tmp, then rename), copying the input's attributes.
void write_fields(const Params& p, const Fields& f);

}  // namespace vc::average
