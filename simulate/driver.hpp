// The stages of `simulate`: scene -> engine (walls of the scene kind, time step from the
// Rayleigh fraction), the run loop with monitor, snapshots, stability guards and progress,
// and the box pour (`simulate pack`).
#pragma once
#include <chrono>
#include <functional>
#include <memory>
#include <string>

#include "engine.hpp"
#include "io.hpp"
#include "scene.hpp"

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
  bool quiet = false;      // no progress on stderr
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

/// Stability limits (docs/DESIGN.md §5 "Guards", §10).
inline constexpr double kMaxDtFraction = 1.0;    // dt_fraction above this is refused
inline constexpr double kWarnDtFraction = 0.35;  // above this a warning
inline constexpr double kMaxOverlap = 0.10;      // overlap / smaller radius: runaway
// warn below this many dt per Hertz time: at ~13 steps per contact the energy error of one
// collision reaches ~4e-3 (docs/LIMITS.md); the default f = 0.2 gives 22 at 0.1 m/s
inline constexpr double kMinStepsPerCollision = 15;

/// Validates the scene for simulate (vane cell checks of vane.hpp; dt_fraction limit).
void check_scene(const Scene& s);
/// The scene's contact law (material.normal / tangential / rolling and their parameters);
/// throws a one-line vc::Error for an unknown part, a parameter out of range or a combination
/// the engine cannot run.
ContactLaw contact_law(const Scene& s);
/// Time step: dt_fraction * the law's time scale (hertz: Rayleigh time of the smallest
/// particle; hooke: collision time of two of them), the smallest particle being the smaller
/// of the scene's nominal smallest radius and the smallest radius present.
double time_step(const Scene& s, double r_min_present);
/// An engine with the scene's physics, walls and the given particles (not yet set up).
/// speed: dimensionless vane speed V (Eq. 2) for kind vane. A particle file's state must
/// come from the same cell and particles (geometry and particle keys of its stored scene);
/// for kind vane it is turned back by its vane angle to the blade pose of t = 0 and the
/// periodic wedge is installed when wedge_blades < blades.
std::unique_ptr<Engine> make_engine(const Scene& s, const InitState& init, double speed = 0);
/// An engine of the scene continuing from a checkpointed state (restore_state done, no
/// setup()). The state is checked against the cell as it stands at the state's time (blades
/// turned by omega t), not against the pose of t = 0 that a fresh start is checked with.
/// source names the checkpoint in errors.
std::unique_ptr<Engine> resume_engine(const Scene& s, const EngineState& st, double speed,
                                      const std::string& source);
/// An engine of the scene continuing from the states of a decomposed run's domains on
/// another rank count (Engine::setup_rejoined; decomposed afresh when this run has several).
std::unique_ptr<Engine> rejoin_engine(const Scene& s, const std::vector<EngineState>& pieces,
                                      double speed, const std::string& source);
/// Refuses a state with a particle centre deeper than 10 % of its radius inside any wall of
/// the engine at the engine's current time (one line naming source, the particle and wall).
void check_state_in_cell(const Engine& e, const std::string& source);
/// Adds the walls of the scene kind (box: six planes, x0 x1 y0 y1 bottom top; vane: bottom,
/// outer, shaft, blades turning at omega_from_speed(s, speed)).
void add_scene_walls(Engine& e, const Scene& s, double speed = 0);

/// Guards checked at every monitor row: non-finite state and overlap runaway throw a
/// one-line vc::Error; a short Hertz collision time warns once (sets *warned).
void check_stability(const Engine& e, const Scene& s, bool* warned);

/// `simulate run`: returns the number of snapshots written.
long run_stage(const Scene& s, const std::string& scene_toml, const RunOptions& o);
/// `simulate pack`: kind box pours particles.count spheres from a loose lattice and settles
/// them; kind vane fills the cell, settles, cuts at height, settles again (vane.hpp).
void pack_stage(const Scene& s, const std::string& scene_toml, const PackOptions& o);

/// `simulate pack` for kind box: pours particles.count spheres from a loose lattice and
/// settles them (the box cell's pack, cell.hpp).
void pack_box(const Scene& s, const std::string& scene_toml, const PackOptions& o);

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
  static void percent_line(double percent, double sim_time, double rate, double eta);

 private:
  using Clock = std::chrono::steady_clock;
  static double seconds(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  }
  bool quiet_;
  Clock::time_point t0_, last_;
};

/// What settle() needs besides the engine.
struct SettleSpec {
  double t_min = 0;        // s of simulated time to run at least (from the engine's time now)
  const char* phase = "";  // named in progress lines and errors (pour, after cut)
  // J added to the kinetic-energy tolerance (the vane pack: the rigid rotation that the slow
  // vane keeps up); empty: none
  std::function<double(const Engine&)> extra_tolerance;
  std::function<void(const MonitorRow&)> row;  // receives every monitor row
  // background drag / s-1: velocities and spins decay as exp(-damping t) on top of the
  // contact forces; 0: none
  double damping = 0;
};

/// The settling loop of `simulate pack`: steps in chunks of 500 (guards and a monitor row
/// after each) until, after at least t_min, the kinetic energy is below
/// o.settle_ke * (total mass) g d_mean plus the extra tolerance; vc::Error after o.max_time
/// of simulated time. Adds the steps taken to *steps (progress rates count them).
void settle(Engine& e, const Scene& s, const PackOptions& o, const SettleSpec& spec, Progress& prog,
            long* steps, bool* warned);

/// Deterministic uniform [0,1) from a 64-bit generator (portable across standard libraries).
struct Rng {
  uint64_t s;
  explicit Rng(uint64_t seed) : s(seed * 0x9E3779B97F4A7C15ull + 0x2545F4914F6CDD1Dull) {}
  uint64_t next() {  // splitmix64
    uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return (next() >> 11) * (1.0 / 9007199254740992.0); }
};

}  // namespace vc::sim
