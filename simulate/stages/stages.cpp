#include "simulate/stages/stages.hpp"

#include <memory>
#include <vector>

#include "error.hpp"
#include "output_guard.hpp"
#include "simulate/cell/cell.hpp"
#include "simulate/cell/scene_engine.hpp"
#include "simulate/parallel/domain_mpi.hpp"
#include "simulate/run/run.hpp"

namespace vc::sim {

long run_stage(const Scene& s, const std::string& scene_toml, const RunOptions& o) {
  check_scene(s);
  // the schedule, checkpoints and output live in run.cpp; the scene-specific parts here
  RunHooks h;
  h.make_engine = [&](const InitState& init) { return make_engine(s, init, o.speed); };
  h.resume_engine = [&](const EngineState& st, const std::string& source) {
    return resume_engine(s, st, o.speed, source);
  };
  h.rejoin_engine = [&](const std::vector<EngineState>& pieces, const std::string& source) {
    return rejoin_engine(s, pieces, o.speed, source);
  };
  h.attrs = [&](const Engine& e) { return sample_attrs(s, e, o.speed); };
  h.automatic_schedule = make_cell(s)->has_vane();
#ifdef VC_MPI
  // a decomposed run: the loop reads the run as a whole, rank 0 writes
  std::unique_ptr<Engine> whole;
  if (mpi_ranks() > 1) {
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    h.writes = rank == 0;
    h.rank = rank;
    h.ranks = mpi_ranks();
    h.agree = [](long v) {
      long r = 0;
      MPI_Allreduce(&v, &r, 1, MPI_LONG, MPI_MAX, MPI_COMM_WORLD);
      return r;
    };
    h.gather_sums = [ranks = h.ranks](uint64_t v) {
      std::vector<uint64_t> all(static_cast<size_t>(ranks));
      MPI_Gather(&v, 1, MPI_UINT64_T, all.data(), 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
      return all;
    };
    h.first_error = [ranks = h.ranks, rank](const std::string& mine) {
      // the lowest rank that failed sends its message to every rank
      int first = mine.empty() ? ranks : rank, lowest = ranks;
      MPI_Allreduce(&first, &lowest, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
      if (lowest == ranks) return std::string();
      long len = static_cast<long>(mine.size());
      MPI_Bcast(&len, 1, MPI_LONG, lowest, MPI_COMM_WORLD);
      std::string text = rank == lowest ? mine : std::string(static_cast<size_t>(len), ' ');
      MPI_Bcast(text.data(), static_cast<int>(len), MPI_CHAR, lowest, MPI_COMM_WORLD);
      return "rank " + std::to_string(lowest) + ": " + text;
    };
    // gathered once per step: the monitor row and the snapshot of a step share it
    h.whole = [&whole, step = -1L, with_records = false](const Engine& local,
                                                         bool records) mutable -> const Engine& {
      if (!whole) whole = std::make_unique<Engine>(local.params());
      if (local.steps_done() != step || (records && !with_records)) {
        EngineMirror::refresh(*whole, local, MPI_COMM_WORLD, records);
        step = local.steps_done();
        with_records = records;
      }
      return *whole;
    };
  }
#endif
  return run_loop(s, scene_toml, o, h);
}

void pack_stage(const Scene& s, const std::string& scene_toml, const PackOptions& o) {
  check_scene(s);
  if (mpi_ranks() > 1)
    throw Error(
        "simulate pack runs on one rank (the pour is not decomposed); run it without mpirun");
  OutputClaim claim{o.out};  // writable and not written by another process, before the pour
  make_cell(s)->pack(s, scene_toml, o);
}

}  // namespace vc::sim
