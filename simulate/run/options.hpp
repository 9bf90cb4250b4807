// What a user chooses for `simulate run` and `simulate pack` (the options of their command
// lines, simulate/main.cpp), and the progress lines both print.
#pragma once
#include <chrono>
#include <cstdio>
#include <string>

namespace vc::sim {

struct RunOptions {
  std::string init;  // plain table or particle file (last snapshot)
  std::string out;   // particle file to write (atomically), with an .xdmf sidecar
  // schedule: steps = 0 runs the automatic one (spin-up to steady state, then sampling for
  // `strain`, see schedule.hpp); steps > 0 runs exactly that many steps
  long steps = 0;          // time steps to run (0: automatic)
  long sample_every = 0;   // steps between snapshots (0: automatic, or steps / snapshots)
  long snapshots = 100;    // snapshots of the automatic schedule
  double strain = 10;      // strain gamma_dot * window of the automatic schedule
  long monitor_every = 0;  // steps between monitor rows (0: min(sample_every, 100))
  double speed = 0;        // dimensionless vane speed V (Eq. 2)
  // --init is a run of this scene at another speed: its velocities and spins scaled by
  // speed / its speed (a warm start; the steady-state test still decides when to sample)
  bool warm_start = false;
  bool quiet = false;  // no progress on stderr
  // steady-state criterion (schedule.hpp)
  double steady_block = 10;     // block length / (d / (Omega Ri))
  int steady_agree = 3;         // K agreeing block pairs
  double steady_tol = 0.02;     // relative tolerance besides 2 standard errors
  long max_spinup_blocks = 50;  // then warn and sample anyway (steady_reached = 0)
  // fixed schedule in physical time (for comparisons whose cost must not depend on when the
  // criterion fires, e.g. `make tradeoff`): 0 keeps the automatic choice
  long spinup_blocks = 0;  // exactly this many blocks of spin-up (criterion still recorded)
  double window = 0;       // sampling window / (d / (Omega Ri)) instead of the --strain rule
  // checkpoint and resume (checkpoint.hpp)
  std::string checkpoint;        // restart file (empty: none)
  bool resume = false;           // continue from `checkpoint` (start afresh if it does not exist)
  long checkpoint_every = 0;     // steps between checkpoints (0: by wall time)
  double checkpoint_wall = 300;  // s of wall time between checkpoints when checkpoint_every = 0
};

struct PackOptions {
  std::string out;          // particle file with one snapshot
  double settle_ke = 1e-5;  // settled when KE < settle_ke * N m_mean g d_mean
  double max_time = 5.0;    // s of simulated time before giving up settling
  bool quiet = false;
};

/// Progress lines on stderr of every stage: at most one every 2 s of wall time, none when
/// quiet.
class Progress {
 public:
  explicit Progress(bool quiet) : quiet_(quiet), t0_(Clock::now()), last_(t0_) {}
  /// True when a line is due (the 2 s then start again).
  bool due() {
    if (quiet_ || seconds(last_) < 2.0) return false;
    last_ = Clock::now();
    return true;
  }
  /// Wall seconds since construction.
  double elapsed() const { return seconds(t0_); }
  /// The line of a stage of known length: percent done, simulated time / s, particle-steps/s,
  /// seconds left.
  static void percent_line(double percent, double sim_time, double rate, double eta) {
    std::fprintf(stderr, "simulate: %5.1f%%  t = %.6g s  %.3g particle-steps/s  ETA %.0f s\n",
                 percent, sim_time, rate, eta);
  }

 private:
  using Clock = std::chrono::steady_clock;
  static double seconds(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  }
  bool quiet_;
  Clock::time_point t0_, last_;
};

}  // namespace vc::sim
