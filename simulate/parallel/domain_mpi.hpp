// The engine on MPI (docs/DESIGN.md §5 "Domains"): one domain of a Decomposition per rank,
// OpenMP inside it. Built only when an MPI compiler is present (VC_MPI, Makefile).
//
// DomainGhosts is the engine's GhostLayer for a decomposed cell:
// - ghosts are the particles of other ranks within the cutoff of this rank's part (and,
//   in a periodic wedge, the rotated images of particles near the other seam, of any rank,
//   this one included: with one rank it is the wedge's own ghost layer). They are chosen at
//   every rebuild by the owner (Decomposition::halo_targets) and sent with their rotation
//   applied; every step afterwards the owners send the same rows' positions, velocities and
//   spins again (update(), the halo exchange). Forces act on real particles only, so a pair
//   that spans two ranks is evaluated on both, each for its own particle (the engine's
//   full-style ghost list), and nothing is sent back.
// - migration at a rebuild: a row whose position now lies in another part goes there with
//   the springs it owns (Spring, keyed by ids, so the receiver puts them back like its own);
//   a spring whose partner left stays and finds the partner as a ghost (same key).
// - wraps of the periodic wedge are shared (all_wraps) so that every rank re-keys the
//   springs of a partner that wrapped on another rank.
// - the rebuild decision is a logical or over the ranks (any()).
#pragma once
#ifdef VC_MPI
#include <mpi.h>

#include <cstdint>
#include <memory>
#include <vector>

#include "simulate/engine/engine.hpp"
#include "simulate/engine/wedge.hpp"
#include "simulate/parallel/domain.hpp"

namespace vc::sim {

class DomainGhosts : public GhostLayer {
 public:
  /// d: the decomposition (parts = ranks of comm); wedge: the wedge's own ghost layer, used
  /// for its wrap and its transforms (null for a full cell or a box). replicated: every rank
  /// starts holding every particle (all read the same initial file); the first migrate()
  /// keeps each rank's own and drops the rest.
  DomainGhosts(MPI_Comm comm, const Decomposition& d, std::unique_ptr<WedgeGhosts> wedge,
               bool replicated);
  void wrap(Particles& p, double time, std::vector<int>& shift) override;
  void build(Particles& p, std::vector<uint64_t>& keys, double time) override;
  void update(Particles& p, double time) override;
  int period() const override { return d_.kind == Decomposition::Kind::Sectors ? d_.period : 1; }
  double seam_omega() const override {
    return d_.kind == Decomposition::Kind::Sectors ? d_.omega : 0;
  }
  void transform_vector(int s, double* v) const override;
  void all_wraps(const Particles& p, const std::vector<int>& shift,
                 std::vector<std::pair<uint64_t, int>>& out) const override;
  void migrate(Particles& p, std::vector<Spring>& springs, double time) override;
  bool any(bool b) const override;

  const Decomposition& decomposition() const { return d_; }
  size_t ghosts() const { return recv_total_; }
  /// Bytes this rank sent in the last update() (the halo traffic of one step).
  size_t halo_bytes() const { return 9 * sizeof(double) * send_row_.size(); }
  int partners() const;

 private:
  void exchange(const std::vector<int>& scount, const std::vector<double>& sbuf, int width,
                std::vector<int>& rcount, std::vector<double>& rbuf) const;
  // rotates the position, velocity and spin of a row block (x y z vx vy vz wx wy wz) by image s
  void rotate(int s, double* b) const;

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  Decomposition d_;
  std::unique_ptr<WedgeGhosts> wedge_;
  bool replicated_;
  // the halo of the last build: what this rank sends to each rank (rows and image shifts,
  // grouped by destination), how many rows it receives from each (ghost rows in source order)
  std::vector<uint32_t> send_row_;
  std::vector<int> send_shift_;
  std::vector<int> send_count_, recv_count_;
  size_t recv_total_ = 0;
  std::vector<int> move_sc_, move_sd_, move_rc_, move_rd_;  // update()'s Alltoallv layout
  std::vector<double> cos_, sin_;                           // rotation of image s
  mutable std::vector<double> sbuf_, rbuf_;
};

/// A decomposed run as a whole, for its monitor and output: every rank's real particles (row =
/// id), the wall loads and statistics summed (in rank order, so every rank gets the same bits
/// and takes the same schedule decisions) and, with records, every contact record (on rank 0).
/// The picture is an engine built like the local one that is never stepped. Collective.
class EngineMirror {
 public:
  static void refresh(Engine& whole, const Engine& local, MPI_Comm comm, bool records);
};

/// MPI_Init_thread (FUNNELED) and MPI_Finalize. Under LeakSanitizer (make test-sanitize)
/// what Open MPI allocates in them is not leak-checked: its components keep their state to
/// the end and are unloaded before the check runs, so their frames cannot even be named in a
/// suppression (tests/fuzz/lsan.supp names the libraries for the rest).
void mpi_init(int* argc, char*** argv);
void mpi_finalize();

/// MPI_Init when an MPI launcher started the process as one of several ranks
/// (launcher_ranks()); the communicator's size and rank (1 and 0 otherwise). Finalises at
/// exit.
struct MpiRuntime {
  MpiRuntime(int* argc, char*** argv);
  ~MpiRuntime();
  MpiRuntime(const MpiRuntime&) = delete;
  MpiRuntime& operator=(const MpiRuntime&) = delete;
  /// The end of a rank's work with exit status rc. Success waits for every rank. A failure
  /// that every rank shares (a refused option, a guard that runs on the run as a whole)
  /// meets the others within a few seconds and ends normally; a failure of this rank alone
  /// (the others wait in an exchange) returns false: the caller aborts every rank.
  bool finish(int rc);
  bool active = false;
  int rank = 0, size = 1;
};

}  // namespace vc::sim
#endif
