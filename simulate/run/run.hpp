// The run loop of `simulate run`: schedule (schedule.hpp), monitor, snapshots, stability
// guards, progress, checkpoints and resume (checkpoint.hpp), the output file and its .xdmf
// sidecar. stages/stages.cpp's run_stage() supplies how an engine and the file attributes are made
// for the scene, so this loop is the same for every geometry kind.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "simulate/engine/engine.hpp"
#include "simulate/run/io.hpp"
#include "simulate/run/options.hpp"

namespace vc::sim {

struct RunHooks {
  std::function<std::unique_ptr<Engine>(const InitState&)>
      make_engine;  // fresh start, not yet set up
  // resume: an engine restored from a checkpoint's state (argument 2 names the file)
  std::function<std::unique_ptr<Engine>(const EngineState&, const std::string&)> resume_engine;
  std::function<SampleAttrs(const Engine&)> attrs;
  bool automatic_schedule = false;  // the cell has a vane (the window is sized from its shear)
  // a decomposed run (MPI, domain_mpi.hpp): `whole` gives what the loop reads of the run as
  // a whole (every rank's particles, loads and statistics, with records the contacts) and is
  // collective; only the process with `writes` claims and writes the output. Empty `whole`:
  // the engine itself.
  std::function<const Engine&(const Engine& local, bool records)> whole;
  bool writes = true;
  int rank = 0, ranks = 1;
  // decomposed runs: the largest of a value over the ranks (schedule decisions that depend
  // on a rank's own clock or signals), and the checkpoint checksums of every rank on rank 0
  std::function<long(long)> agree;
  std::function<std::vector<uint64_t>(uint64_t)> gather_sums;
  // decomposed runs: what failed on one rank made known to all (collective): every rank gives
  // its own error ("" for none) and gets back that of the lowest rank that failed, prefixed
  // "rank k: " ("" when none did), so rank 0 can print it and no rank is left waiting
  std::function<std::string(const std::string&)> first_error;
  // resume on another rank count: an engine of every particle and spring of the states of a
  // checkpoint's domains (argument 2 names the file)
  std::function<std::unique_ptr<Engine>(const std::vector<EngineState>&, const std::string&)>
      rejoin_engine;
};

/// Runs the schedule; returns the number of snapshots written.
long run_loop(const Scene& s, const std::string& scene_toml, const RunOptions& o,
              const RunHooks& h);

}  // namespace vc::sim
