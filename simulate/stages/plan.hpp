// `simulate plan`: the decomposition of a cell over K ranks built without running it
// (docs/DESIGN.md §5 "Domains"): particles and halo per rank, what the halo exchange sends
// every step, and the parallel efficiency a simple cost model projects from them. Works on one
// process for any K, so the halo of the paper's full cell or of a 10-million-particle cell at
// 1,024 ranks can be measured on this machine.
#pragma once
#include <string>
#include <vector>

#include "scene.hpp"
#include "simulate/parallel/domain.hpp"

namespace vc::sim {

/// What one decomposition costs, from particle positions at one instant.
struct PlanRow {
  int ranks = 0;
  long particles = 0;
  double per_rank_mean = 0, per_rank_max = 0;  // real particles of a rank
  double halo_mean = 0, halo_max = 0;          // ghosts a rank receives
  double halo_fraction = 0;                    // ghosts / real particles, all ranks
  double bytes_max = 0;                        // bytes a rank sends per step (halo update)
  double messages_max = 0;                     // messages a rank sends per step
  double efficiency = 0;                       // projected (PlanModel)
};

/// The cost model of a step on K ranks (its projections: docs/mpi.md, "The halo at scale";
/// its constants: docs/DESIGN.md §13 "The plan's cost per particle-step"): compute c per
/// real particle and c_g
/// per ghost (its pairs are evaluated on both sides, half the work each), and for the
/// exchange a latency per message, the bytes over a bandwidth, and one allreduce (the common
/// rebuild decision) of log2 K latencies. Efficiency = T(1) / (K T(K)) of the slowest rank.
struct PlanModel {
  double c = 1.0 / 7.3e6;     // s per particle-step, one core (the paper wedge, 2026-12-15)
  double ghost_weight = 0.5;  // a ghost costs this fraction of a real particle
  double latency = 2e-6;      // s per message (shared memory ~1e-6, InfiniBand ~2e-6)
  double bandwidth = 5e9;     // bytes/s per rank
};

/// Counts the decomposition d of particles at (x, y, z) (time 0).
PlanRow plan_domains(const Decomposition& d, const std::vector<double>& x,
                     const std::vector<double>& y, const std::vector<double>& z,
                     const PlanModel& m);

struct PlanOptions {
  std::vector<int> ranks{2, 8, 64};  // rank counts to plan
  std::string init;                  // particle file or table (empty: fill the cell)
  double phi = 0.6;                  // solid fraction of the fill without --init
  uint64_t seed = 1;                 // of the fill
  PlanModel model;
};

/// `simulate plan`: one TSV row per rank count on stdout (a count the cell cannot hold is
/// refused with the reason, one line).
void plan_stage(const Scene& s, const PlanOptions& o);

}  // namespace vc::sim
