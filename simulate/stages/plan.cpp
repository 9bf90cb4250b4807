#include "simulate/stages/plan.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "error.hpp"
#include "simulate/cell/cell.hpp"
#include "simulate/cell/scene_engine.hpp"
#include "simulate/run/io.hpp"

namespace vc::sim {

PlanRow plan_domains(const Decomposition& d, const std::vector<double>& x,
                     const std::vector<double>& y, const std::vector<double>& z,
                     const PlanModel& m) {
  const int K = d.parts;
  const size_t n = x.size();
  std::vector<long> real(K, 0), ghosts(K, 0), sent(K, 0);
  // partners[q]: the ranks q sends to (a message each per step)
  std::vector<std::vector<char>> partner(K, std::vector<char>(K, 0));
  std::vector<std::pair<int, int>> targets;
  for (size_t i = 0; i < n; ++i) {
    const int q = d.owner(x[i], y[i], z[i], 0);
    ++real[q];
    d.halo_targets(q, x[i], y[i], z[i], 0, targets);
    for (const auto& t : targets) {
      ++ghosts[t.first];
      ++sent[q];
      partner[q][t.first] = 1;
    }
  }
  PlanRow r;
  r.ranks = K;
  r.particles = static_cast<long>(n);
  long gsum = 0;
  double worst = 0;  // slowest rank's step time
  for (int q = 0; q < K; ++q) {
    gsum += ghosts[q];
    r.per_rank_max = std::max(r.per_rank_max, double(real[q]));
    r.halo_max = std::max(r.halo_max, double(ghosts[q]));
    const double bytes = 9.0 * sizeof(double) * sent[q];
    double msgs = 0;
    for (int p = 0; p < K; ++p) msgs += partner[q][p] && p != q;
    r.bytes_max = std::max(r.bytes_max, bytes);
    r.messages_max = std::max(r.messages_max, msgs);
    const double t = m.c * (real[q] + m.ghost_weight * ghosts[q]) + msgs * m.latency +
                     bytes / m.bandwidth + (K > 1 ? std::ceil(std::log2(K)) * m.latency : 0.0);
    worst = std::max(worst, t);
  }
  r.per_rank_mean = double(n) / K;
  r.halo_mean = double(gsum) / K;
  r.halo_fraction = n ? double(gsum) / n : 0;
  r.efficiency = worst > 0 ? m.c * n / (K * worst) : 0;
  return r;
}

void plan_stage(const Scene& s, const PlanOptions& o) {
  check_scene(s);
  if (o.ranks.empty()) throw Error("plan: --ranks needs at least one rank count");
  for (int k : o.ranks)
    if (k < 1) throw Error("plan: --ranks must be >= 1");
  if (!(o.model.c > 0) || !(o.model.latency >= 0) || !(o.model.bandwidth > 0) ||
      !(o.model.ghost_weight >= 0))
    throw Error("plan: --cost and --bandwidth must be > 0, --latency and --ghost-weight >= 0");
  const auto cell = make_cell(s);
  std::vector<double> x, y, z;
  double rmax = 0.5 * s.particles.d_mean * (1 + s.particles.polydispersity);
  if (!o.init.empty()) {
    InitState in = read_init(o.init);
    x = in.x;
    y = in.y;
    z = in.z;
    for (double r : in.radius) rmax = std::max(rmax, r);
  } else {
    cell->fill_uniform(s, o.phi, o.seed, x, y, z);
  }
  if (x.empty()) throw Error("plan: no particles");
  std::printf(
      "ranks\tparticles\tper_rank_mean\tper_rank_max\thalo_mean\thalo_max\thalo_fraction\t"
      "bytes_per_step_max\tmessages_per_step_max\tefficiency\n");
  for (int k : o.ranks) {
    const PlanRow r = plan_domains(cell->domains(s, 0, rmax, k), x, y, z, o.model);
    std::printf("%d\t%ld\t%.1f\t%.0f\t%.1f\t%.0f\t%.4f\t%.0f\t%.0f\t%.3f\n", r.ranks, r.particles,
                r.per_rank_mean, r.per_rank_max, r.halo_mean, r.halo_max, r.halo_fraction,
                r.bytes_max, r.messages_max, r.efficiency);
  }
}

}  // namespace vc::sim
