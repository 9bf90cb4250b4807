#include "run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "atomic.hpp"
#include "checkpoint.hpp"
#include "error.hpp"
#include "format.hpp"
#include "schedule.hpp"
#include "xdmf.hpp"

namespace vc::sim {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

bool file_exists(const std::string& p) { return std::ifstream(p).good(); }

// Loop state beyond the engine, saved in checkpoints as one record ("run").
struct LoopState {
  int phase = 0;             // 0 spin-up, 1 sampling, 2 done
  long s_first = 0;          // step of the first snapshot
  long every = 0;            // steps between snapshots
  long S = 0;                // snapshots to write
  long snaps = 0;            // snapshots written
  long total = 0;            // last step (valid in phase >= 1)
  int steady_reached = 0;
  double steady_time = 0, gamma = 0, gamma_samples = 0, window = 0, strain = 0;
  double t_start = 0;        // simulated time at the start of the run
  int warned = 0;
  long threads = 0;
  long nseg = 0;             // sealed segments (checkpointed runs)
  std::vector<double> save() const {
    return {double(phase), double(s_first), double(every), double(S), double(snaps), double(total),
            double(steady_reached), steady_time, gamma, gamma_samples, window, strain, t_start,
            double(warned), double(threads), double(nseg)};
  }
  void restore(const std::vector<double>& v) {
    if (v.size() != 16) throw Error("checkpoint: corrupt run record");
    phase = int(v[0]); s_first = long(v[1]); every = long(v[2]); S = long(v[3]); snaps = long(v[4]);
    total = long(v[5]); steady_reached = int(v[6]); steady_time = v[7]; gamma = v[8]; gamma_samples = v[9];
    window = v[10]; strain = v[11]; t_start = v[12]; warned = int(v[13]); threads = long(v[14]); nseg = long(v[15]);
  }
};

std::string fingerprint(const RunOptions& o) {
  std::ostringstream f;
  f.precision(17);
  f << "steps=" << o.steps << " sample_every=" << o.sample_every << " snapshots=" << o.snapshots
    << " strain=" << o.strain << " monitor_every=" << o.monitor_every << " speed=" << o.speed
    << " steady_block=" << o.steady_block << " steady_agree=" << o.steady_agree << " steady_tol=" << o.steady_tol
    << " max_spinup_blocks=" << o.max_spinup_blocks << " spinup_blocks=" << o.spinup_blocks
    << " window=" << o.window;
  return f.str();
}

}  // namespace

long run_loop(const Scene& s, const std::string& scene_toml, const RunOptions& o, const RunHooks& h) {
  const bool fixed = o.steps > 0;
  if (o.steps < 0) throw Error("--steps must be > 0");
  if (o.sample_every < 0) throw Error("--sample-every must be > 0");
  if (fixed && o.sample_every > o.steps) throw Error("--sample-every must not exceed --steps");
  if (o.snapshots < 1) throw Error("--snapshots must be >= 1");
  if (!fixed && !h.automatic_schedule)
    throw Error("--steps is required for geometry.kind = " + s.geometry.kind +
                " (the automatic schedule sizes its window from the shear next to a vane)");
  if (!fixed && !(o.speed > 0)) throw Error("--speed must be > 0 for the automatic schedule");
  if (!fixed && o.snapshots < 2) throw Error("--snapshots must be >= 2 for the automatic schedule");
  if (!fixed && !(o.strain > 0)) throw Error("--strain must be > 0");
  if (!(o.steady_block > 0) || o.steady_agree < 1 || !(o.steady_tol >= 0) || o.max_spinup_blocks < o.steady_agree + 1)
    throw Error("invalid steady-state options (--steady-block > 0, --steady-agree >= 1, --steady-tol >= 0, "
                "--max-spinup-blocks > --steady-agree)");
  if (o.spinup_blocks < 0) throw Error("--spinup-blocks must be >= 0 (0: until steady)");
  if (o.spinup_blocks > 0 && o.spinup_blocks < o.steady_agree + 1)
    warn("simulate", "--spinup-blocks " + std::to_string(o.spinup_blocks) + " is shorter than the steady-state test (" +
                         std::to_string(o.steady_agree + 1) + " blocks): steady_reached will be 0");
  if (o.window < 0 || !std::isfinite(o.window)) throw Error("--window must be >= 0 (0: from --strain)");
  if (fixed && (o.spinup_blocks > 0 || o.window > 0))
    throw Error("--spinup-blocks and --window belong to the automatic schedule; they cannot be combined with --steps");
  if (o.resume && o.checkpoint.empty()) throw Error("--resume needs --checkpoint FILE");
  if (!(o.checkpoint_wall > 0) || o.checkpoint_every < 0) throw Error("--checkpoint-every and --checkpoint-wall must be > 0");
  const bool ckpt = !o.checkpoint.empty();
  const std::string fp = fingerprint(o);

  // --- engine: fresh or from the checkpoint
  std::unique_ptr<Engine> e;
  LoopState ls;
  std::vector<MonitorRow> mon;
  std::vector<double> det_rec, shear_rec;
  double wall_before = 0;
  if (o.resume && file_exists(o.checkpoint)) {
    Checkpoint c = read_checkpoint(o.checkpoint);
    if (c.scene != scene_toml)
      throw Error("checkpoint " + o.checkpoint + " belongs to another scene (resume with the same scene and options)");
    if (c.fingerprint != fp)
      throw Error("checkpoint " + o.checkpoint + " was written with other run options (" + c.fingerprint + ")");
    // the checkpoint's state as it is: no fresh-start check against the cell at t = 0 (the
    // vane has turned since; resume_engine checks the state against the cell at its time)
    e = h.resume_engine(c.engine, "checkpoint " + o.checkpoint);
    if (e->dt() != c.dt) throw Error("checkpoint " + o.checkpoint + ": time step differs from the scene's");
    ls.restore(c.schedule.at("run"));
    if (ls.threads != e->params().threads)
      warn("simulate", "resuming with " + std::to_string(e->params().threads) + " threads instead of " +
                           std::to_string(ls.threads) + ": the result will not be bit-identical to an uninterrupted run");
    det_rec = c.schedule.count("detector") ? c.schedule.at("detector") : std::vector<double>{};
    shear_rec = c.schedule.count("shear") ? c.schedule.at("shear") : std::vector<double>{};
    mon = std::move(c.monitor);
    wall_before = c.wall_seconds;
    if (!o.quiet) std::fprintf(stderr, "simulate: resuming from %s at step %ld, t = %.6g s\n", o.checkpoint.c_str(),
                               e->steps_done(), e->time());
  } else {
    if (o.resume) warn("simulate", "no checkpoint " + o.checkpoint + " yet: starting from the beginning");
    InitState init = read_init(o.init);
    e = h.make_engine(init);
    e->setup();
    ls.t_start = e->time();
    ls.threads = e->params().threads;
    if (fixed) {
      ls.phase = 1;
      ls.every = o.sample_every > 0 ? o.sample_every : std::max(1L, o.steps / o.snapshots);
      ls.S = o.steps / ls.every;
      ls.s_first = ls.every;
      ls.total = o.steps;
    }
  }
  const size_t n = e->particles().n_real;
  const double d = s.particles.d_mean;

  // --- the automatic schedule's ingredients
  double omega = 0;
  for (const auto& w : e->walls())
    if (w.vane) omega = std::max(omega, std::fabs(w.omega));
  if (!(omega > 0)) omega = omega_of_speed(o.speed, s.run.gravity, s.geometry.Hm * d, d);
  const double Ri = s.geometry.Ri * d;
  SteadyParams sp;
  sp.block = o.steady_block * d / (omega * Ri);
  sp.agree = o.steady_agree;
  sp.tol = o.steady_tol;
  SteadyDetector det(sp, {"vane_torque", "kinetic_energy", "bed_height"}, ls.t_start);
  ShearEstimator shear(Ri, d, s.analysis.zmin * d);
  if (!det_rec.empty()) det.restore(det_rec);
  if (!shear_rec.empty()) shear.restore(shear_rec);

  const long mon_every = o.monitor_every > 0 ? o.monitor_every : (fixed ? std::min(ls.every, 100L) : 100L);
  bool warned = ls.warned != 0;
  if (e->steps_done() == 0) {
    check_stability(*e, s, &warned);
  }

  // --- outputs: direct (no checkpoint) or segments
  std::unique_ptr<AtomicOutput> out;
  std::unique_ptr<SampleWriter> writer;
  if (!ckpt) {
    out = std::make_unique<AtomicOutput>(o.out);
    writer = std::make_unique<SampleWriter>(out->tmp_path(), scene_toml, *e, h.attrs(*e));
  }
  std::unique_ptr<SegmentWriter> seg;
  const auto t_wall0 = Clock::now();
  auto last_ck = Clock::now();
  auto take_checkpoint = [&] {
    if (seg) { seg->seal(); seg.reset(); ++ls.nseg; }
    Checkpoint c;
    c.scene = scene_toml;
    c.fingerprint = fp;
    c.dt = e->dt();
    c.engine = e->save_state();
    ls.warned = warned;
    c.schedule["run"] = ls.save();
    if (!fixed) { c.schedule["detector"] = det.save(); c.schedule["shear"] = shear.save(); }
    c.monitor = mon;
    c.segments = ls.nseg;
    c.wall_seconds = wall_before + since(t_wall0);
    write_checkpoint(o.checkpoint, c);
    last_ck = Clock::now();
  };

  // the switch from spin-up to sampling
  auto start_sampling = [&](long st) {
    ls.steady_reached = det.steady();
    ls.steady_time = det.steady() ? det.steady_time() : e->time();
    const long nb = det.blocks();
    // shear rate over the steady blocks (the last K + 1 completed ones)
    ls.gamma = shear.gamma_dot(nb - o.steady_agree - 1, nb - 1, &ls.gamma_samples);
    if (!(ls.gamma > 0)) {
      // no usable profile (no particles next to the tip?): a conservative rate, Omega Ri over
      // a 10 d wide shear band, gives a longer window than the real one
      ls.gamma = 0.1 * omega * Ri / d;
      warn("simulate", "could not estimate the shear rate next to the vane tip (no particles in r = Ri .. Ri + 2 d "
                       "above analysis.zmin?); using the conservative gamma_dot = 0.1 Omega Ri / d = " + fmt("%.4g", ls.gamma) + " 1/s");
    }
    if (!det.steady())
      warn("simulate", "no steady state after " + std::to_string(nb) + " blocks (" + fmt("%.4g", e->time() - ls.t_start) +
                           " s): sampling anyway (steady_reached = 0); " + det.describe());
    SamplePlan plan = o.window > 0 ? plan_window(o.window * d / (omega * Ri), ls.gamma, o.snapshots, e->dt())
                                   : plan_sampling(ls.gamma, o.strain, o.snapshots, e->dt());
    if (o.sample_every > 0) {
      plan.sample_every = o.sample_every;
      plan.window = (o.snapshots - 1) * o.sample_every * e->dt();
      plan.strain = ls.gamma * plan.window;
    }
    ls.every = plan.sample_every;
    ls.S = plan.snapshots;
    ls.window = plan.window;
    ls.strain = plan.strain;
    ls.s_first = st + ls.every;
    ls.total = ls.s_first + (ls.S - 1) * ls.every;
    ls.phase = 1;
    if (!o.quiet)
      std::fprintf(stderr, "simulate: %s at t = %.6g s; gamma_dot next to the tip = %.4g 1/s; sampling %ld snapshots every %ld steps "
                           "(window %.4g s, strain %.3g)\n",
                   det.steady() ? "steady" : "NOT steady", ls.steady_time, ls.gamma, ls.S, ls.every, ls.window, ls.strain);
  };

  // --- the loop
  auto last_prog = Clock::now();
  const long step0 = e->steps_done();
  while (ls.phase < 2) {
    const long st = e->steps_done();
    if (ls.phase == 1 && st >= ls.total) { ls.phase = 2; break; }
    const long next = st + 1;
    const bool snap = ls.phase == 1 && ls.snaps < ls.S && next >= ls.s_first && (next - ls.s_first) % ls.every == 0;
    if (snap) e->record_next();
    e->step(1);
    if (snap || next % mon_every == 0) {
      check_stability(*e, s, &warned);
      MonitorRow row = monitor_row(*e);
      e->reset_stats();
      if (ls.phase == 0) {
        const long b = det.block_of(row.time);
        shear.add(b, e->particles());
        det.add(row.time, {row.vane_torque, row.kinetic_energy, row.bed_height});
        // automatic: until steady (or the cap); fixed: exactly spinup_blocks whatever the test says
        const bool done = o.spinup_blocks > 0 ? det.blocks() >= o.spinup_blocks
                                              : det.steady() || det.blocks() >= o.max_spinup_blocks;
        if (done) start_sampling(next);
      }
      mon.push_back(std::move(row));
    }
    if (snap) {
      if (writer) writer->snapshot(*e);
      else {
        if (!seg) seg = std::make_unique<SegmentWriter>(segment_path(o.checkpoint, ls.nseg), n);
        seg->append(gather_snapshot(*e));
      }
      ++ls.snaps;
    }
    if (!o.quiet && since(last_prog) >= 2.0) {
      last_prog = Clock::now();
      const double el = since(t_wall0);
      const double rate = el > 0 ? double(next - step0) * n / el : 0;
      if (ls.phase == 0) {
        const auto m = det.last_means();
        std::fprintf(stderr, "simulate: spin-up  t = %.6g s  block %ld (max %ld): torque %.4g N m, KE %.4g J, bed %.4g m  %.3g particle-steps/s\n",
                     e->time(), det.blocks(), o.max_spinup_blocks, m[0], m[1], m[2], rate);
      } else {
        const double left = double(ls.total - next), eta = rate > 0 ? left * n / rate : 0;
        std::fprintf(stderr, "simulate: %5.1f%%  t = %.6g s  %.3g particle-steps/s  ETA %.0f s\n",
                     100.0 * next / std::max(1L, ls.total), e->time(), rate, eta);
      }
    }
    if (ckpt && (o.checkpoint_every > 0 ? next % o.checkpoint_every == 0 : since(last_ck) >= o.checkpoint_wall))
      take_checkpoint();
  }
  const double wall = wall_before + since(t_wall0);
  const long steps_here = e->steps_done() - step0;
  const double rate = since(t_wall0) > 0 ? double(steps_here) * n / since(t_wall0) : 0;
  if (!o.quiet)
    std::fprintf(stderr, "simulate: %ld steps of %zu particles (dt = %.4g s, %d threads, %s) in %.2f s: %.4g particle-steps/s\n",
                 steps_here, n, e->dt(), e->params().threads, e->variant().c_str(), since(t_wall0), rate);

  // --- the output file
  if (ckpt) {
    take_checkpoint();   // phase 2: a resume from here only assembles the file
    out = std::make_unique<AtomicOutput>(o.out);
    writer = std::make_unique<SampleWriter>(out->tmp_path(), scene_toml, *e, h.attrs(*e));
    for (long k = 0; k < ls.nseg; ++k) append_segment(*writer, segment_path(o.checkpoint, k), n);
  }
  if (writer->snapshots() != ls.snaps)
    throw Error("internal: " + std::to_string(writer->snapshots()) + " snapshots assembled, " + std::to_string(ls.snaps) + " taken");
  for (const auto& r : mon) writer->monitor(r);
  h5::File& f = writer->file();
  f.set_attr("/", "schedule", std::string(fixed ? "fixed" : "automatic"));
  f.set_attr("/", "sample_every", static_cast<int64_t>(ls.every));
  f.set_attr("/", "monitor_every", static_cast<int64_t>(mon_every));
  if (!fixed) {
    f.set_attr("/", "steady_reached", static_cast<int64_t>(ls.steady_reached));
    f.set_attr("/", "steady_time", ls.steady_time);
    // a fixed spin-up ends at its block count, not when the criterion first fired
    f.set_attr("/", "spinup_time", o.spinup_blocks > 0 && ls.every > 0 ? double(ls.s_first - ls.every) * e->dt()
                                                                       : ls.steady_time - ls.t_start);
    f.set_attr("/", "spinup_blocks_fixed", static_cast<int64_t>(o.spinup_blocks));
    f.set_attr("/", "steady_criterion", det.describe());
    f.set_attr("/", "steady_block", sp.block);
    f.set_attr("/", "steady_deviation", det.deviation());
    f.set_attr("/", "steady_means", det.last_means());
    f.set_attr("/", "sample_window", ls.window);
    f.set_attr("/", "gamma_dot_estimate", ls.gamma);
    f.set_attr("/", "strain_estimate", ls.strain);
    f.set_attr("/", "strain_requested", o.strain);
  }
  const long ns = writer->snapshots();
  writer->finish(bed_height(e->particles()),
                 {{"steps", double(e->steps_done())}, {"wall_seconds", wall}, {"particle_steps_per_second", rate},
                  {"threads", double(e->params().threads)}, {"rebuilds", double(e->stats().rebuilds)}});
  writer.reset();
  out->commit();
  write_xdmf(o.out);
  if (ckpt) {
    for (long k = 0;; ++k) {   // sealed segments, and any stale ones of a killed interval
      const std::string p = segment_path(o.checkpoint, k);
      const bool had = file_exists(p) || file_exists(p + ".tmp");
      std::remove(p.c_str());
      std::remove((p + ".tmp").c_str());
      if (!had && k >= ls.nseg) break;
    }
    std::remove(o.checkpoint.c_str());
  }
  return ns;
}

}  // namespace vc::sim
