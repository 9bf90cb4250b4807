#include "simulate/run/run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <type_traits>

#include "atomic.hpp"
#include "error.hpp"
#include "format.hpp"
#include "output_guard.hpp"
#include "provenance.hpp"
#include "signals.hpp"
#include "simulate/contact/scene_law.hpp"
#include "simulate/run/checkpoint.hpp"
#include "simulate/run/guards.hpp"
#include "simulate/run/schedule.hpp"
#include "simulate/run/xdmf.hpp"

namespace vc::sim {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

bool file_exists(const std::string& p) { return std::ifstream(p).good(); }

// Loop state beyond the engine, saved in checkpoints as one named value each (/loop/<name>).
struct LoopState {
  int phase = 0;     // 0 spin-up, 1 sampling, 2 done
  long s_first = 0;  // step of the first snapshot
  long every = 0;    // steps between snapshots
  long S = 0;        // snapshots to write
  long snaps = 0;    // snapshots written
  long total = 0;    // last step (valid in phase >= 1)
  int steady_reached = 0;
  double steady_time = 0, gamma = 0, gamma_samples = 0, window = 0, strain = 0;
  double t_start = 0;     // simulated time at the start of the run
  int warned = 0;         // the collision-resolution warning was given
  long threads = 0;       // threads of the run that wrote the checkpoint
  long nseg = 0;          // sealed segments (checkpointed runs)
  double warm_speed = 0;  // the speed of the state a warm start began from (0: a cold start)

  template <class F>
  void visit(F&& f) {
    f("phase", phase);
    f("first_snapshot_step", s_first);
    f("sample_every", every);
    f("snapshots_planned", S);
    f("snapshots_written", snaps);
    f("last_step", total);
    f("steady_reached", steady_reached);
    f("steady_time", steady_time);
    f("gamma_dot", gamma);
    f("gamma_dot_samples", gamma_samples);
    f("window", window);
    f("strain", strain);
    f("t_start", t_start);
    f("warned", warned);
    f("threads", threads);
    f("segments", nseg);
    f("warm_start_speed", warm_speed);
  }
  std::map<std::string, double> save() {
    std::map<std::string, double> m;
    visit([&](const char* k, auto& v) { m[k] = static_cast<double>(v); });
    return m;
  }
  void restore(const std::map<std::string, double>& m) {
    visit([&](const char* k, auto& v) {
      const auto it = m.find(k);
      if (it == m.end() && std::string(k) == "warm_start_speed") return;  // (added later: 0)
      if (it == m.end())
        throw Error(std::string("checkpoint: no run-loop value '") + k +
                    "' (a checkpoint of another version?)");
      v = static_cast<std::decay_t<decltype(v)>>(it->second);
    });
  }
};

std::string fingerprint(const RunOptions& o) {
  std::ostringstream f;
  f.precision(17);
  f << "steps=" << o.steps << " sample_every=" << o.sample_every << " snapshots=" << o.snapshots
    << " strain=" << o.strain << " monitor_every=" << o.monitor_every << " speed=" << o.speed
    << " steady_block=" << o.steady_block << " steady_agree=" << o.steady_agree
    << " steady_tol=" << o.steady_tol << " max_spinup_blocks=" << o.max_spinup_blocks
    << " spinup_blocks=" << o.spinup_blocks << " window=" << o.window;
  if (o.warm_start) f << " warm_start=1";  // (absent when off: earlier checkpoints still fit)
  return f.str();
}

// Every option of the run checked before anything is computed.
void check_options(const RunOptions& o, const Scene& s, bool automatic_ok) {
  const bool fixed = o.steps > 0;
  if (o.steps < 0) throw Error("--steps must be > 0");
  if (o.sample_every < 0) throw Error("--sample-every must be > 0");
  if (fixed && o.sample_every > o.steps) throw Error("--sample-every must not exceed --steps");
  if (o.snapshots < 1) throw Error("--snapshots must be >= 1");
  if (!fixed && !automatic_ok)
    throw Error("--steps is required for geometry.kind = " + s.geometry.kind +
                " (the automatic schedule sizes its window from the shear next to a vane)");
  if (!fixed && !(o.speed > 0)) throw Error("--speed must be > 0 for the automatic schedule");
  if (!fixed && o.snapshots < 2) throw Error("--snapshots must be >= 2 for the automatic schedule");
  if (!fixed && !(o.strain > 0)) throw Error("--strain must be > 0");
  if (!(o.steady_block > 0) || o.steady_agree < 1 || !(o.steady_tol >= 0) ||
      o.max_spinup_blocks < o.steady_agree + 1)
    throw Error(
        "invalid steady-state options (--steady-block > 0, --steady-agree >= 1, --steady-tol >= 0, "
        "--max-spinup-blocks > --steady-agree)");
  if (o.spinup_blocks < 0) throw Error("--spinup-blocks must be >= 0 (0: until steady)");
  if (o.spinup_blocks > 0 && o.spinup_blocks < o.steady_agree + 1)
    warn("simulate", "--spinup-blocks " + std::to_string(o.spinup_blocks) +
                         " is shorter than the steady-state test (" +
                         std::to_string(o.steady_agree + 1) + " blocks): steady_reached will be 0");
  if (o.window < 0 || !std::isfinite(o.window))
    throw Error("--window must be >= 0 (0: from --strain)");
  if (fixed && (o.spinup_blocks > 0 || o.window > 0))
    throw Error(
        "--spinup-blocks and --window belong to the automatic schedule; they cannot be combined "
        "with --steps");
  if (o.resume && o.checkpoint.empty()) throw Error("--resume needs --checkpoint FILE");
  if (o.warm_start && !(o.speed > 0)) throw Error("--warm-start needs --speed > 0");
  if (!(o.checkpoint_wall > 0) || o.checkpoint_every < 0)
    throw Error("--checkpoint-every and --checkpoint-wall must be > 0");
}

// One run of the schedule: start (fresh or from a checkpoint), the steps with their monitor,
// snapshots and spin-up decisions, checkpoints, and the output file.
class RunLoop {
 public:
  RunLoop(const Scene& s, const std::string& toml, const RunOptions& o, const RunHooks& h)
      : s_(s),
        toml_(toml),
        o_(o),
        h_(h),
        fixed_(o.steps > 0),
        ckpt_(!o.checkpoint.empty()),
        fp_(fingerprint(o)) {}

  long run() {
    // SIGINT/SIGTERM/SIGHUP from here on: recorded, acted on at the next step (poll())
    struct Deferred {
      Deferred() { signals::defer(true); }
      ~Deferred() { signals::defer(false); }
    } deferred;
    if (o_.resume && file_exists(o_.checkpoint))
      resume();
    else
      start_fresh();
    plan_schedule();
    open_output();
    t_wall0_ = last_ck_ = Clock::now();
    prog_ = std::make_unique<Progress>(o_.quiet);
    step0_ = e_->steps_done();
    while (ls_.phase < 2) {
      if (ls_.phase == 1 && e_->steps_done() >= ls_.total) {
        ls_.phase = 2;
        break;
      }
      advance();
    }
    return finish();
  }

 private:
  // --- start -------------------------------------------------------------------------------
  void resume() {
    Checkpoint c = read_checkpoint(o_.checkpoint);
    const std::string ck = "checkpoint " + o_.checkpoint;
    if (c.scene != toml_)
      throw Error(ck + " belongs to another scene (resume with the same scene and options)");
    if (c.fingerprint != fp_)
      throw Error(ck + " was written with other run options (" + c.fingerprint + ")");
    const std::string law = contact_law(s_).name();
    if (c.contact_law != law)
      throw Error(ck + " belongs to another contact model (" + c.contact_law +
                  ", this run: " + law + ")");
    if (c.n_particles != static_cast<long>(c.engine.particles.n_real))
      throw Error(ck + " is corrupt: it lists " + std::to_string(c.n_particles) +
                  " particles and holds " + std::to_string(c.engine.particles.n_real));
    if (c.init_particles >= 0 && file_exists(o_.init)) {
      const long n_init = static_cast<long>(read_init(o_.init).size());
      if (n_init != c.init_particles)
        throw Error(ck + " belongs to another particle count (" + std::to_string(c.init_particles) +
                    " particles, --init " + o_.init + ": " + std::to_string(n_init) + ")");
    }
    if (c.engine_version != git_version())
      warn("simulate", ck + " was written by simulate " + c.engine_version + ", this is " +
                           git_version() + ": the result may differ from an uninterrupted run");
    check_segments(c);
    seg_sums_ = c.segment_sums;
    init_n_ = c.init_particles;
    // the checkpoint's state as it is: no fresh-start check against the cell at t = 0 (the
    // vane has turned since; resume_engine checks the state against the cell at its time)
    gen_ = c.generation;
    // a run killed after F named its generation but before the previous one was removed
    // leaves that one's domain files behind: they go at the next checkpoint (or the end)
    for (long k = 1; k < c.ranks && c.generation > 1; ++k)
      stale_.push_back(domain_path(o_.checkpoint, c.generation - 1, k));
    if (c.ranks == h_.ranks) {
      // each rank its own state back: the run continues bit for bit. A rank's file that is
      // missing or damaged is that rank's alone to find: made collective, so that rank 0 names
      // it and every rank stops here.
      Checkpoint mine;
      together([&] {
        if (h_.rank != 0) mine = domain_state(c, h_.rank);
      });
      e_ = h_.resume_engine(h_.rank == 0 ? c.engine : mine.engine, "checkpoint " + o_.checkpoint);
    } else {
      std::vector<EngineState> pieces{c.engine};
      for (long k = 1; k < c.ranks; ++k) {
        pieces.push_back(domain_state(c, k).engine);
        stale_.push_back(domain_path(o_.checkpoint, c.generation, k));  // gone at the next one
      }
      warn("simulate", ck + " was written by " + std::to_string(c.ranks) + " ranks, this run has " +
                           std::to_string(h_.ranks) +
                           ": the domains are joined and split afresh (the same particles and "
                           "contacts continue, not bit-identical to an uninterrupted run)");
      e_ = h_.rejoin_engine(pieces, "checkpoint " + o_.checkpoint);
    }
    if (e_->dt() != c.dt)
      throw Error("checkpoint " + o_.checkpoint + ": time step differs from the scene's");
    if (!c.variant.empty() && c.variant != e_->variant())
      throw Error(ck + " belongs to another engine variant (" + c.variant +
                  ", this build: " + e_->variant() + ")");
    ls_.restore(c.loop);
    if (ls_.threads != e_->params().threads)
      warn("simulate", "resuming with " + std::to_string(e_->params().threads) +
                           " threads instead of " + std::to_string(ls_.threads) +
                           ": the result will not be bit-identical to an uninterrupted run");
    det_rec_ = c.schedule.count("detector") ? c.schedule.at("detector") : std::vector<double>{};
    shear_rec_ = c.schedule.count("shear") ? c.schedule.at("shear") : std::vector<double>{};
    mon_ = std::move(c.monitor);
    wall_before_ = c.wall_seconds;
    if (!o_.quiet)
      std::fprintf(stderr, "simulate: resuming from %s at step %ld, t = %.6g s\n",
                   o_.checkpoint.c_str(), e_->steps_done(), e_->time());
  }

  // The sealed segments a checkpoint lists must be there, unchanged (a segment of another run
  // or an altered one would be assembled into the output).
  void check_segments(const Checkpoint& c) {
    const std::string ck = "checkpoint " + o_.checkpoint;
    if (static_cast<long>(c.segment_sums.size()) != c.segments)
      throw Error(ck + " is corrupt: it lists " + std::to_string(c.segments) + " segments and " +
                  std::to_string(c.segment_sums.size()) + " checksums");
    for (long k = 0; k < c.segments; ++k) {
      const std::string p = segment_path(o_.checkpoint, k);
      if (!file_exists(p))
        throw Error(p + ": segment " + std::to_string(k) + " of " + ck +
                    " is missing (the snapshots of that interval are lost; "
                    "remove the checkpoint to start afresh)");
      uint64_t sum = 0;
      try {
        // (a decomposed run: F is rank 0's, its segments hold every particle)
        sum = segment_checksum(p,
                               static_cast<size_t>(c.ranks > 1 ? c.init_particles : c.n_particles));
      } catch (const Error& e) {
        throw Error(p + ": segment " + std::to_string(k) + " of " + ck + " cannot be read (" +
                    e.what() + ")");
      }
      if (sum != c.segment_sums[static_cast<size_t>(k)])
        throw Error(p + ": segment " + std::to_string(k) + " does not match " + ck +
                    " (altered, or left by another run); remove the checkpoint and its segments to "
                    "start afresh");
    }
  }

  void start_fresh() {
    if (o_.resume)
      warn("simulate", "no checkpoint " + o_.checkpoint + " yet: starting from the beginning");
    InitState init = read_init(o_.init);
    if (o_.warm_start) {
      warm_start(init);
      ls_.warm_speed = init.speed;
    }
    init_n_ = static_cast<long>(init.size());
    e_ = h_.make_engine(init);
    e_->setup();
    ls_.t_start = e_->time();
    ls_.threads = e_->params().threads;
    if (fixed_) {
      ls_.phase = 1;
      ls_.every = o_.sample_every > 0 ? o_.sample_every : std::max(1L, o_.steps / o_.snapshots);
      ls_.S = o_.steps / ls_.every;
      ls_.s_first = ls_.every;
      ls_.total = o_.steps;
    }
  }

  // A warm start: the steady state of this scene at another speed V0, its velocities and
  // spins times V / V0. In the dense, rate-independent flow next to the vane the velocity
  // field scales with Omega and T with Omega^2; where that is not exact the spin-up's
  // steady-state test still runs its blocks before sampling (docs/campaign.md).
  void warm_start(InitState& init) const {
    const std::string src = "--warm-start: --init " + o_.init;
    if (!(init.speed > 0))
      throw Error(src + " is not a run at a vane speed (speed " + fmt("%g", init.speed) +
                  "): start a pack cold, without --warm-start");
    if (init.scene_toml.empty()) throw Error(src + " holds no scene to compare with this one");
    Scene there;
    try {
      there = parse_scene(init.scene_toml);
    } catch (const std::exception& e) {
      throw Error(src + ": its stored scene is unreadable: " + e.what());
    }
    // another cell or grains are refused by make_engine; another material would start from a
    // state that is not this material's flow
    const std::string diff = first_difference(s_, there, {"geometry", "particles", "material"});
    if (!diff.empty()) throw Error(src + " was run for another scene: " + diff);
    const double f = o_.speed / init.speed;
    for (auto* v : {&init.vx, &init.vy, &init.vz, &init.wx, &init.wy, &init.wz})
      for (double& x : *v) x *= f;
  }

  // The automatic schedule's ingredients: block length from Omega, the detector and the
  // shear estimator (restored on resume), the monitor interval.
  void plan_schedule() {
    n_ = whole().particles().n_real;
    const double d = s_.particles.d_mean;
    omega_ = 0;
    for (const auto& w : e_->walls())
      if (w.vane) omega_ = std::max(omega_, std::fabs(w.omega));
    if (!(omega_ > 0)) omega_ = omega_from_speed(s_, o_.speed);
    Ri_ = s_.geometry.Ri * d;
    sp_.block = o_.steady_block * d / (omega_ * Ri_);
    sp_.agree = o_.steady_agree;
    sp_.tol = o_.steady_tol;
    det_ = std::make_unique<SteadyDetector>(
        sp_, std::vector<std::string>{"vane_torque", "kinetic_energy", "bed_height"}, ls_.t_start);
    shear_ = std::make_unique<ShearEstimator>(Ri_, d, s_.analysis.zmin * d);
    if (!det_rec_.empty()) det_->restore(det_rec_);
    if (!shear_rec_.empty()) shear_->restore(shear_rec_);
    mon_every_ =
        o_.monitor_every > 0 ? o_.monitor_every : (fixed_ ? std::min(ls_.every, 100L) : 100L);
    warned_ = ls_.warned != 0;
    if (e_->steps_done() == 0) check_stability(whole(), s_, &warned_);
  }

  // The run as a whole (this engine, or every rank's of a decomposed run: collective).
  const Engine& whole(bool records = false) { return h_.whole ? h_.whole(*e_, records) : *e_; }

  // Output: written directly without a checkpoint, else snapshots go to sealed segments
  // that finish() assembles.
  void open_output() {
    if (ckpt_) return;
    const Engine& w = whole();  // collective: before the writer's test
    if (!h_.writes) return;
    out_ = std::make_unique<AtomicOutput>(o_.out);
    writer_ = std::make_unique<SampleWriter>(out_->tmp_path(), toml_, w, h_.attrs(w));
  }

  // --- the steps ---------------------------------------------------------------------------
  // The steps up to the next one the loop must look at (a monitor row, a snapshot, a
  // periodic checkpoint, the end of sampling), at most kChunk, go to the engine in one call:
  // within a call each step's final kick and the next one's drift are one pass over the rows
  // (bit for bit the same state), and the steps of a call share one parallel region. The
  // wall clock and signals are looked at after each call: 64 steps are ~0.3 s of the
  // 72,000-particle paper wedge at 1 thread (16 before: 2,500 box bed at 2 threads 3-5 %
  // slower, the vane wedge 0-4 %).
  static constexpr long kChunk = 64;
  long steps_to_event(long done) const {
    // the first step after `done` of the form from + k every (k >= 0)
    auto up = [done](long every, long from) {
      return done < from ? from : from + ((done - from) / every + 1) * every;
    };
    long next = std::min(done + kChunk, up(mon_every_, mon_every_));
    if (ls_.phase == 1) {
      next = std::min(next, ls_.total);
      if (ls_.snaps < ls_.S) next = std::min(next, up(ls_.every, ls_.s_first));
    }
    if (ckpt_ && o_.checkpoint_every > 0)
      next = std::min(next, up(o_.checkpoint_every, o_.checkpoint_every));
    return std::max(1L, next - done);
  }

  void advance() {
    const long k = steps_to_event(e_->steps_done());
    const long next = e_->steps_done() + k;
    const bool snap = ls_.phase == 1 && ls_.snaps < ls_.S && next >= ls_.s_first &&
                      (next - ls_.s_first) % ls_.every == 0;
    if (snap) {
      // (the snapshot's contacts are those of its own step's evaluation)
      if (k > 1) e_->step(k - 1);
      e_->record_next();
      e_->step(1);
    } else
      e_->step(k);
    if (snap || next % mon_every_ == 0) monitor(next, snap);
    if (snap) snapshot();
    progress(next);
    // (decomposed: wall clock and signals agreed at monitor rows, so every rank checkpoints
    // and stops at the same step)
    const bool agreed = h_.ranks == 1 || next % mon_every_ == 0;
    if (ckpt_ && (o_.checkpoint_every > 0
                      ? next % o_.checkpoint_every == 0
                      : agreed && agree(since(last_ck_) >= o_.checkpoint_wall ? 1 : 0) != 0))
      take_checkpoint();
    if (agreed) poll();
  }

  long agree(long v) const { return h_.agree ? h_.agree(v) : v; }

  // Runs body on every rank; if it threw on any, every rank throws the error of the lowest
  // rank that failed (decomposed runs: rank 0 prints it, the others are silent). One process:
  // body itself.
  void together(const std::function<void()>& body) const {
    if (!h_.first_error) return body();
    std::string mine;
    try {
      body();
    } catch (const std::exception& e) {
      mine = e.what();
      if (mine.empty()) mine = "failed";
    }
    const std::string first = h_.first_error(mine);
    if (!first.empty()) throw Error(first);
  }

  // Rank k's state in the checkpoint's generation, checked against the checksum F lists.
  // No earlier generation is kept to fall back to (it is removed once F names the next), so
  // a damaged one ends the resume: docs/reliability.md "Decomposed runs".
  Checkpoint domain_state(const Checkpoint& c, long k) const {
    const std::string p = domain_path(o_.checkpoint, c.generation, k);
    const std::string advice = "it is rank " + std::to_string(k) + "'s part of generation " +
                               std::to_string(c.generation) + " of " + o_.checkpoint +
                               ": restore it, or remove " + o_.checkpoint +
                               " and its .seg and .g files to start afresh";
    if (!file_exists(p)) throw Error("checkpoint " + p + " is missing; " + advice);
    Checkpoint d = read_checkpoint(p, advice);
    if (static_cast<size_t>(k) > c.domain_sums.size() ||
        checksum(d) != c.domain_sums[static_cast<size_t>(k - 1)])
      throw Error(p + ": does not match checkpoint " + o_.checkpoint +
                  " (left by another run); remove the checkpoint and its files to start afresh");
    return d;
  }

  // A signal received since the last step: a final checkpoint (the state between two steps,
  // as a periodic one), then one line and the exit status of docs/DESIGN.md §10.
  void poll(bool collective = true) {
    const int sig = collective ? static_cast<int>(agree(signals::pending())) : signals::pending();
    if (!sig) return;
    const std::string at =
        "at step " + std::to_string(e_->steps_done()) + " (t = " + fmt("%.6g", e_->time()) + " s)";
    if (!ckpt_)
      throw Interrupted("interrupted by " + signals::name(sig) + " " + at +
                            ": no --checkpoint given, nothing saved (give --checkpoint FILE to "
                            "make a run resumable)",
                        128 + sig);
    if (ls_.phase < 2 || !final_ck_) take_checkpoint();
    throw Interrupted("interrupted by " + signals::name(sig) + " " + at + ": checkpoint " +
                          o_.checkpoint +
                          " written; to continue, run the same command again with --resume",
                      kExitInterrupted);
  }

  // A monitor row; in spin-up it feeds the steady-state test and the shear estimate, and
  // ends the spin-up (automatic: when steady or at the cap; fixed: after spinup_blocks).
  void monitor(long next, bool snap) {
    const Engine& w = whole(snap);  // (with the contacts the step's snapshot writes)
    check_stability(w, s_, &warned_);
    MonitorRow row = monitor_row(w);
    e_->reset_stats();
    if (ls_.phase == 0) {
      const long b = det_->block_of(row.time);
      shear_->add(b, w.particles());
      det_->add(row.time, {row.vane_torque, row.kinetic_energy, row.bed_height});
      const bool done = o_.spinup_blocks > 0
                            ? det_->blocks() >= o_.spinup_blocks
                            : det_->steady() || det_->blocks() >= o_.max_spinup_blocks;
      if (done) start_sampling(next);
    }
    mon_.push_back(std::move(row));
  }

  void snapshot() {
    const Engine& w = whole(true);
    if (writer_)
      writer_->snapshot(w);
    else if (ckpt_ && h_.writes) {
      if (!seg_) seg_ = std::make_unique<SegmentWriter>(segment_path(o_.checkpoint, ls_.nseg), n_);
      seg_->snapshot(w);
    }
    ++ls_.snaps;
  }

  // The switch from spin-up to sampling: the shear rate over the steady blocks sizes the
  // window (or --window / --sample-every fix it).
  void start_sampling(long st) {
    const double d = s_.particles.d_mean;
    ls_.steady_reached = det_->steady();
    ls_.steady_time = det_->steady() ? det_->steady_time() : e_->time();
    const long nb = det_->blocks();
    // shear rate over the steady blocks (the last K + 1 completed ones)
    ls_.gamma = shear_->gamma_dot(nb - o_.steady_agree - 1, nb - 1, &ls_.gamma_samples);
    if (!(ls_.gamma > 0)) {
      // no usable profile (no particles next to the tip?): a conservative rate, Omega Ri over
      // a 10 d wide shear band, gives a longer window than the real one
      ls_.gamma = 0.1 * omega_ * Ri_ / d;
      warn("simulate",
           "could not estimate the shear rate next to the vane tip (no particles in r = Ri .. Ri + "
           "2 d "
           "above analysis.zmin?); using the conservative gamma_dot = 0.1 Omega Ri / d = " +
               fmt("%.4g", ls_.gamma) + " 1/s");
    }
    if (!det_->steady())
      warn("simulate", "no steady state after " + std::to_string(nb) + " blocks (" +
                           fmt("%.4g", e_->time() - ls_.t_start) +
                           " s): sampling anyway (steady_reached = 0); " + det_->describe());
    SamplePlan plan = o_.window > 0 ? plan_window(o_.window * d / (omega_ * Ri_), ls_.gamma,
                                                  o_.snapshots, e_->dt())
                                    : plan_sampling(ls_.gamma, o_.strain, o_.snapshots, e_->dt());
    if (o_.sample_every > 0) {
      plan.sample_every = o_.sample_every;
      plan.window = (o_.snapshots - 1) * o_.sample_every * e_->dt();
      plan.strain = ls_.gamma * plan.window;
    }
    ls_.every = plan.sample_every;
    ls_.S = plan.snapshots;
    ls_.window = plan.window;
    ls_.strain = plan.strain;
    ls_.s_first = st + ls_.every;
    ls_.total = ls_.s_first + (ls_.S - 1) * ls_.every;
    ls_.phase = 1;
    if (!o_.quiet)
      std::fprintf(stderr,
                   "simulate: %s at t = %.6g s; gamma_dot next to the tip = %.4g 1/s; sampling %ld "
                   "snapshots every %ld steps "
                   "(window %.4g s, strain %.3g)\n",
                   det_->steady() ? "steady" : "NOT steady", ls_.steady_time, ls_.gamma, ls_.S,
                   ls_.every, ls_.window, ls_.strain);
  }

  void progress(long next) {
    if (!prog_->due()) return;
    const double el = since(t_wall0_);
    const double rate = el > 0 ? double(next - step0_) * n_ / el : 0;
    if (ls_.phase == 0) {
      const auto m = det_->last_means();
      std::fprintf(stderr,
                   "simulate: spin-up  t = %.6g s  block %ld (max %ld): torque %.4g N m, KE %.4g "
                   "J, bed %.4g m  %.3g "
                   "particle-steps/s\n",
                   e_->time(), det_->blocks(), o_.max_spinup_blocks, m[0], m[1], m[2], rate);
    } else {
      const double left = double(ls_.total - next), eta = rate > 0 ? left * n_ / rate : 0;
      Progress::percent_line(100.0 * next / std::max(1L, ls_.total), e_->time(), rate, eta);
    }
  }

  void take_checkpoint() {
    if (seg_) {
      seg_->seal();
      seg_sums_.push_back(seg_->checksum());
      seg_.reset();
      ++ls_.nseg;
    }
    Checkpoint c;
    c.scene = toml_;
    c.fingerprint = fp_;
    c.dt = e_->dt();
    c.engine = e_->save_state();
    ls_.warned = warned_;
    c.loop = ls_.save();
    if (!fixed_) {
      c.schedule["detector"] = det_->save();
      c.schedule["shear"] = shear_->save();
    }
    c.monitor = mon_;
    c.segments = ls_.nseg;
    c.wall_seconds = wall_before_ + since(t_wall0_);
    c.engine_version = git_version();
    c.variant = e_->variant();
    c.contact_law = e_->params().law.name();
    c.n_particles = static_cast<long>(e_->particles().n_real);
    c.init_particles = init_n_;
    c.segment_sums = seg_sums_;
    if (h_.ranks > 1) {
      // every rank's state in a new generation of files, then F naming them, then the old
      // generation removed: F names a complete set whenever the run is killed
      c.ranks = h_.ranks;
      c.generation = gen_ + 1;
      c.init_particles = init_n_;
      // A write that fails on one rank (its disk full) fails the checkpoint on all: the new
      // generation's files go, F still names the previous one, and rank 0 says which rank
      // and file failed.
      const std::string mine = domain_path(o_.checkpoint, c.generation, h_.rank);
      const std::string kept = gen_ > 0 ? "; checkpoint " + o_.checkpoint +
                                              " still names generation " + std::to_string(gen_) +
                                              " (rerun with --resume to continue from it)"
                                        : "; no checkpoint of this run was complete yet";
      auto failed = [&](const Error& e) {
        if (h_.rank != 0) std::remove(mine.c_str());
        return Error(std::string(e.what()) + kept);
      };
      try {
        together([&] {
          if (h_.rank != 0) write_checkpoint(mine, c);
        });
        const std::vector<uint64_t> sums = h_.gather_sums(h_.rank != 0 ? checksum(c) : 0);
        together([&] {
          if (h_.rank != 0) return;
          c.domain_sums.assign(sums.begin() + 1, sums.end());
          write_checkpoint(o_.checkpoint, c);
        });
      } catch (const Error& e) { throw failed(e); }
      // F is written before any rank goes on (the barrier above); the old generation goes
      if (h_.rank == 0)
        for (long k = 1; k < h_.ranks && gen_ > 0; ++k)
          std::remove(domain_path(o_.checkpoint, gen_, k).c_str());
      ++gen_;
    } else {
      write_checkpoint(o_.checkpoint, c);
    }
    if (h_.writes) remove_stale();
    last_ck_ = Clock::now();
  }

  // --- the output file ---------------------------------------------------------------------
  long finish() {
    const Engine& w = whole();
    const double wall = wall_before_ + since(t_wall0_);
    const long steps_here = e_->steps_done() - step0_;
    const double rate = since(t_wall0_) > 0 ? double(steps_here) * n_ / since(t_wall0_) : 0;
    if (!o_.quiet)
      std::fprintf(stderr,
                   "simulate: %ld steps of %zu particles (dt = %.4g s, %d threads, %s) in %.2f s: "
                   "%.4g particle-steps/s\n",
                   steps_here, n_, e_->dt(), e_->params().threads, e_->variant().c_str(),
                   since(t_wall0_), rate);
    if (ckpt_) {
      take_checkpoint();  // phase 2: a resume from here only assembles the file
      final_ck_ = true;
      poll();
      if (!h_.writes) return ls_.snaps;
      out_ = std::make_unique<AtomicOutput>(o_.out);
      writer_ = std::make_unique<SampleWriter>(out_->tmp_path(), toml_, w, h_.attrs(w));
      for (long k = 0; k < ls_.nseg; ++k) {
        append_segment(*writer_, segment_path(o_.checkpoint, k), n_);
        poll(false);
      }
    }
    if (!h_.writes) return ls_.snaps;
    if (writer_->snapshots() != ls_.snaps)
      throw Error("internal: " + std::to_string(writer_->snapshots()) + " snapshots assembled, " +
                  std::to_string(ls_.snaps) + " taken");
    for (const auto& r : mon_) writer_->monitor(r);
    h5::File& f = writer_->file();
    f.set_attr("/", "schedule", std::string(fixed_ ? "fixed" : "automatic"));
    f.set_attr("/", "sample_every", static_cast<int64_t>(ls_.every));
    f.set_attr("/", "monitor_every", static_cast<int64_t>(mon_every_));
    // the speed whose steady state this run started from, velocities scaled (0: cold)
    f.set_attr("/", "warm_start_speed", ls_.warm_speed);
    if (!fixed_) {
      f.set_attr("/", "steady_reached", static_cast<int64_t>(ls_.steady_reached));
      f.set_attr("/", "steady_time", ls_.steady_time);
      // a fixed spin-up ends at its block count, not when the criterion first fired
      f.set_attr("/", "spinup_time",
                 o_.spinup_blocks > 0 && ls_.every > 0 ? double(ls_.s_first - ls_.every) * e_->dt()
                                                       : ls_.steady_time - ls_.t_start);
      f.set_attr("/", "spinup_blocks_fixed", static_cast<int64_t>(o_.spinup_blocks));
      f.set_attr("/", "steady_criterion", det_->describe());
      f.set_attr("/", "steady_block", sp_.block);
      f.set_attr("/", "steady_deviation", det_->deviation());
      f.set_attr("/", "steady_means", det_->last_means());
      f.set_attr("/", "sample_window", ls_.window);
      f.set_attr("/", "gamma_dot_estimate", ls_.gamma);
      f.set_attr("/", "strain_estimate", ls_.strain);
      f.set_attr("/", "strain_requested", o_.strain);
    }
    const long ns = writer_->snapshots();
    writer_->finish(bed_height(w.particles()), {{"steps", double(e_->steps_done())},
                                                {"wall_seconds", wall},
                                                {"particle_steps_per_second", rate},
                                                {"threads", double(e_->params().threads)},
                                                {"rebuilds", double(e_->stats().rebuilds)}});
    writer_.reset();
    out_->commit();
    write_xdmf(o_.out);
    if (ckpt_) remove_checkpoint();
    return ns;
  }

  void remove_checkpoint() {
    for (long k = 0;; ++k) {  // sealed segments, and any stale ones of a killed interval
      const std::string p = segment_path(o_.checkpoint, k);
      const bool had = file_exists(p) || file_exists(p + ".tmp");
      std::remove(p.c_str());
      std::remove((p + ".tmp").c_str());
      if (!had && k >= ls_.nseg) break;
    }
    std::remove(o_.checkpoint.c_str());
    for (long k = 1; k < h_.ranks; ++k) std::remove(domain_path(o_.checkpoint, gen_, k).c_str());
    remove_stale();
  }
  // the domain files of a checkpoint this run resumed on another rank count
  void remove_stale() {
    for (const auto& p : stale_) std::remove(p.c_str());
    stale_.clear();
  }

  const Scene& s_;
  const std::string& toml_;
  const RunOptions& o_;
  const RunHooks& h_;
  const bool fixed_, ckpt_;
  const std::string fp_;
  std::unique_ptr<Engine> e_;
  LoopState ls_;
  std::vector<MonitorRow> mon_;
  std::vector<double> det_rec_, shear_rec_;
  std::vector<uint64_t> seg_sums_;  // checksums of the sealed segments
  long init_n_ = -1;                // particles of the --init file
  long gen_ = 0;                    // generation of the last checkpoint (decomposed runs)
  std::vector<std::string> stale_;  // domain files of a checkpoint of another rank count
  bool final_ck_ = false;           // the phase-2 checkpoint is written
  double wall_before_ = 0;
  size_t n_ = 0;
  double omega_ = 0, Ri_ = 0;
  SteadyParams sp_;
  std::unique_ptr<SteadyDetector> det_;
  std::unique_ptr<ShearEstimator> shear_;
  long mon_every_ = 100;
  bool warned_ = false;
  std::unique_ptr<AtomicOutput> out_;
  std::unique_ptr<SampleWriter> writer_;
  std::unique_ptr<SegmentWriter> seg_;
  Clock::time_point t_wall0_, last_ck_;
  std::unique_ptr<Progress> prog_;  // progress lines, from the start of stepping
  long step0_ = 0;
};

}  // namespace

long run_loop(const Scene& s, const std::string& scene_toml, const RunOptions& o,
              const RunHooks& h) {
  check_options(o, s, h.automatic_schedule);
  // every output writable and not written by another process, before any work
  // (the checkpoint's lock covers its segments and its .tmp)
  OutputClaim claim;
  if (h.writes) {
    claim.add(o.out);
    claim.add(o.checkpoint);
  }
  return RunLoop(s, scene_toml, o, h).run();
}

}  // namespace vc::sim
