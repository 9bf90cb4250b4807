// The run schedule of `simulate run` (docs/DESIGN.md §5): spin up until the monitor series are
// steady, estimate the shear rate next to the vane tip from the particles' v_theta profile,
// then sample a window long enough for the requested strain.
//
// Steady-state criterion (block averages). The monitor quantities (vane torque, kinetic
// energy, bed height) are averaged over consecutive blocks of length T_b (default 10 d/(Omega
// Ri): the time the blade tip needs to move 10 particle diameters, which is also the time
// scale of the tip layer's shear, 1/gamma_dot ~ a few d/(Omega Ri)). Each block's standard
// error comes from its 4 sub-block means (SE = sd/2), so correlated samples are not counted
// as independent. Block b "agrees" with block a when, for every quantity,
//     |m_b - m_a| <= max(2 sqrt(SE_a^2 + SE_b^2), tol max(|m_a|, |m_b|))     (tol = 2 %).
// The run is steady when the last K (= 3) consecutive block pairs agree AND the last block
// agrees with the block K back (this catches a slow drift that hides in the noise of
// neighbouring blocks). steady_time is the end of that last block. If the criterion is not
// met within the spin-up limit (default 50 blocks) the run warns and samples anyway; the
// particle file then says steady_reached = 0.
//
// Sampling window. gamma_dot in the analysis region (the first layer next to the vane tip,
// r in [Ri, Ri + 2 d], z >= analysis.zmin) is estimated from the binned mean angular velocity
// omega(r) = <v_theta / r> (4 bins of d/2) measured over the steady blocks:
//     gamma_dot = -r_c d omega/dr at r_c = Ri + d (least-squares slope of the bin means
//     against the bins' mean particle radius, exact for a linear omega(r)),
// the mean-field definition of Fig. 2b. The window is W = strain / gamma_dot and the
// snapshots are S equally spaced ones, every ceil(W / ((S - 1) dt)) steps, so that the time
// they span ((S - 1) * sample_every * dt, the window `average` uses) is at least W.
#pragma once
#include <string>
#include <vector>

#include "simulate/engine/particles.hpp"

namespace vc::sim {

struct SteadyParams {
  double block = 0;    // block length / s (> 0)
  int agree = 3;       // K consecutive agreeing block pairs (plus block b vs b - K)
  double tol = 0.02;   // relative tolerance besides two standard errors
  int sub_blocks = 4;  // sub-blocks per block for the block standard error
};

/// Block-averaged steadiness test over several monitor quantities.
class SteadyDetector {
 public:
  SteadyDetector(const SteadyParams& p, std::vector<std::string> names, double t0);
  /// Adds one monitor sample at time t; returns true once steady (stays true).
  bool add(double t, const std::vector<double>& values);
  bool steady() const { return steady_; }
  /// End of the block at which the criterion was met / s.
  double steady_time() const { return steady_time_; }
  /// Number of completed blocks.
  long blocks() const { return static_cast<long>(means_.size()); }
  /// Index of the block a sample at time t belongs to.
  long block_of(double t) const;
  /// Worst normalised deviation per quantity over the comparisons of the last test
  /// (|dm| / allowed; <= 1 passes), and the last block means.
  const std::vector<double>& deviation() const { return dev_; }
  std::vector<double> last_means() const;
  const std::vector<std::string>& names() const { return names_; }
  /// One-line description of the criterion and its values (for the file and stderr).
  std::string describe() const;
  /// Flat state for checkpoints.
  std::vector<double> save() const;
  void restore(const std::vector<double>& s);

 private:
  void close_block();
  bool agree(size_t a, size_t b, std::vector<double>* dev) const;
  SteadyParams p_;
  std::vector<std::string> names_;
  size_t nq_;
  double t0_;
  long cur_ = 0;                                 // block being filled
  std::vector<double> sub_sum_, sub_n_;          // [sub_blocks * nq], [sub_blocks]
  std::vector<std::vector<double>> means_, se_;  // per completed block
  std::vector<double> dev_;
  long run_ = 0;  // consecutive agreeing pairs
  bool steady_ = false;
  double steady_time_ = 0;
};

/// Shear rate next to the vane tip from binned <v_theta / r> (see the header comment).
class ShearEstimator {
 public:
  /// Ri, d, zmin in m; bins of width d/2 over [Ri, Ri + 2 d].
  ShearEstimator(double Ri, double d, double zmin);
  /// Accumulates the real particles into block `block`.
  void add(long block, const Particles& p);
  /// Estimate from blocks [from, to]; `counts` gets the samples used. 0 if undetermined.
  double gamma_dot(long from, long to, double* samples = nullptr) const;
  std::vector<double> save() const;
  void restore(const std::vector<double>& s);
  static constexpr int kBins = 4;

 private:
  double Ri_, d_, zmin_;
  std::vector<std::vector<double>> acc_;  // per block: [kBins sum omega, kBins counts, kBins sum r]
};

struct SamplePlan {
  long sample_every = 0;  // steps between snapshots
  long snapshots = 0;
  double window = 0;  // time spanned by the snapshots / s
  double strain = 0;  // gamma_dot * window
};
/// Equally spaced snapshots whose span times gamma_dot reaches `strain`.
SamplePlan plan_sampling(double gamma_dot, double strain, long snapshots, double dt);
/// Equally spaced snapshots spanning at least `window` seconds (strain = gamma_dot * window).
SamplePlan plan_window(double window, double gamma_dot, long snapshots, double dt);

}  // namespace vc::sim
