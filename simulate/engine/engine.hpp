// The DEM engine (docs/DESIGN.md §5): contact laws composed of parts (contact.hpp) with
// their history, analytic rotating walls, gravity, velocity-Verlet for translation and
// rotation, linked cells plus a half Verlet list with a skin and a displacement-based
// rebuild, contact candidates inside it (an inner list, rebuilt from it), OpenMP without
// races.
//
// Its parts, one file each: setup and step (engine.cpp), rebuild of the lists (rebuild.cpp),
// the force pass (forces.cpp, its steps over batches of contacts in contact_batch.hpp),
// velocity Verlet (integrate.cpp), checkpoint and resume (state.cpp); the named constants in
// tuning.hpp.
//
// Usage:
//   Engine e(params);                       // law, dt, skin, gravity, threads
//   e.particles().add(x, y, z, r, rho) ...  // or fill the arrays directly
//   e.add_wall(Wall::plane("bottom", 0,0,0, 0,0,1));
//   e.setup();                              // picks the compile-time variant, first forces
//   e.step(n);                              // advance n steps
//
// Where things live:
// - Particle-particle contact history (the tangential spring xi) is stored beside the
//   contact candidates of the half Verlet list (Candidates::h: the entries that may touch
//   before the candidates are built again), and carried from one build of the candidates to
//   the next by list entry. At a rebuild the springs of touching pairs are gathered by (id,
//   partner id), the particles are sorted spatially, the list and its candidates are rebuilt
//   and the springs are put back by matching ids; a pair seen from the other side after the
//   rebuild gets -xi. A checkpoint holds them per list entry (EngineState, PairList::hist).
// - Particle-wall history lives beside the wall neighbour list (WallList), one entry per
//   (particle, wall) pair within the skin, carried across rebuilds by (id, wall index).
// - Ghost layer (rotational-periodic wedge, DESIGN §5): rows [n_real, size()) of Particles are
//   ghosts. A GhostLayer creates them at every rebuild (after the spatial sort) and moves
//   them every step (rotated images of their owners). The list builder pairs every real
//   particle with the ghosts in range in a separate ghost list (GhostList), evaluated
//   "full style": the force acts on the real particle only, the owner receives its share from
//   its own image pair across the other seam. Ghost springs are keyed by the ghost's key
//   (image << 32 | owner id) so they survive rebuilds as well.
#pragma once
#include <atomic>
#include <cmath>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "simulate/contact/contact.hpp"
#include "simulate/engine/pages.hpp"
#include "simulate/engine/particles.hpp"
#include "simulate/engine/walls.hpp"

namespace vc::sim {

struct EngineParams {
  ContactLaw law;        // particle-particle law (friction mu inside)
  double dt = 0;         // time step / s
  double skin = 0;       // Verlet skin / m
  double gravity = 0;    // m s-2 along -z (0: off)
  double gravity_x = 0;  // m s-2 along +x: the along-slope part of a tilted chute's (0: off)
  int threads = 1;       // OpenMP threads (>= 1)
};

/// One contact as written to /contacts: ids of i and j (j = -(k+1) for wall k), force on i,
/// branch vector (centre of i to centre of j, or to the wall contact point), contact point.
/// Ids are held as 32 bits (rows are 32-bit throughout the engine) and written as 64.
struct ContactRecord {
  int32_t i, j;
  double f[3], branch[3], point[3];
};

/// Contact records in consecutive pieces, in order: records held elsewhere (a snapshot read
/// back), or made on demand a piece at a time (the engine's, from its compact records), so
/// that a snapshot's records are never all held as whole records. Readers go through the
/// pieces with each(); a source made on demand makes its pieces again at every each().
struct ContactSpan {
  const ContactRecord* p;
  size_t n;
};
class ContactSpans {
 public:
  using Piece = std::function<void(const ContactRecord*, size_t)>;
  ContactSpans() = default;
  /// records held elsewhere, in these pieces
  ContactSpans(std::initializer_list<ContactSpan> spans)
      : make_([v = std::vector<ContactSpan>(spans)](const Piece& fn) {
          for (const auto& s : v) fn(s.p, s.n);
        }) {
    for (const auto& s : spans) n_ += s.n;
  }
  /// n records that make(fn) hands to fn piece by piece, in order
  ContactSpans(size_t n, std::function<void(const Piece&)> make) : n_(n), make_(std::move(make)) {}
  size_t size() const { return n_; }
  void each(const Piece& fn) const {
    if (make_) make_(fn);
  }

 private:
  size_t n_ = 0;
  std::function<void(const Piece&)> make_;  // empty: no records
};
inline size_t count(const ContactSpans& c) { return c.size(); }

/// A particle-particle or seam contact as the force pass keeps it until it is written (32
/// bytes instead of a ContactRecord's 80): the rows of i and j and the force on i. The branch
/// vector and the contact point follow from the rows' positions, which do not change before
/// the next force evaluation, when the records are dropped.
struct CompactContact {
  uint32_t i, j;
  double f[3];
};
/// One thread's records of an evaluation, in its order: the pairs and seam pairs, then the
/// records kept whole (wall contacts, whose point is the wall's; on the MPI writer, the
/// records gathered from every rank).
struct ThreadRecords {
  std::vector<CompactContact> pairs;
  std::vector<ContactRecord> whole;
};

/// Load on a wall accumulated over one force evaluation (reaction of the particles' forces).
struct WallLoad {
  double f[3] = {0, 0, 0};  // force on the wall / N
  double torque_z = 0;      // torque about the z axis / N m
};

/// Largest contact history of any law: tangential spring + rolling torque.
inline constexpr int kMaxHist = 6;

/// The stored history of one contact between rebuilds, keyed by (owner id, partner key).
/// Partner keys: a real particle's id; a ghost's key (image shift << 32 | owner id); a wall
/// k: kWallKey | k. xi is in the lab frame at the owner's position, seen from the owner.
struct Spring {
  uint64_t owner, partner;
  double xi[kMaxHist];
};
inline constexpr uint64_t kWallKey = uint64_t(1) << 63;

/// Periodic images (rotational-periodic wedge, DESIGN §5). An image is labelled by an integer
/// shift s modulo period() (the wedge: rotation about z by s * alpha); ghost g carries the key
/// (s << 32) | owner id. The engine calls wrap() then build() at every rebuild (after it has
/// gathered the contact springs, before the spatial sort) and update() at every other step.
/// Called outside the force loop only.
class GhostLayer {
 public:
  virtual ~GhostLayer() = default;
  /// Moves every real particle that left the primary cell to its image inside it (position,
  /// velocity, angular velocity); shift[i] = the image shift applied to row i (0: none).
  virtual void wrap(Particles& p, double time, std::vector<int>& shift) = 0;
  /// Appends ghosts after p.n_real (p.resize keeps n_real); keys[g] identifies ghost g.
  virtual void build(Particles& p, std::vector<uint64_t>& keys, double time) = 0;
  /// Moves existing ghosts to their owners' current images (every step, after the drift; time:
  /// the positions', for images that move with it).
  virtual void update(Particles& p, double time) = 0;
  /// Whether update() is a copy from this domain's rows, ghost g from an owner row that does
  /// not decrease with g: threads then move the ghosts of their own rows (update_ghosts),
  /// inside the force pass and with no serial step. Not so for ghosts that arrive from other
  /// domains.
  virtual bool splits() const { return false; }
  /// Where splits(): the number of ghosts whose owner row is below `row`, and update() of
  /// ghosts [g0, g1) only.
  virtual size_t ghosts_below(size_t /*row*/) const { return 0; }
  virtual void update_ghosts(Particles& p, size_t /*g0*/, size_t /*g1*/, double time) {
    update(p, time);
  }
  /// Where splits(): the real row whose image ghost g is.
  virtual size_t owner(size_t /*g*/) const { return 0; }
  /// Where splits(), and where it can: update_ghosts() of ghosts [g0, g1) done on the
  /// engine's per-row records instead of the particles' arrays (rec: row r at rec + stride r,
  /// x y z r | vx vy vz m | wx wy wz 0), each image from its owner's record by the same
  /// arithmetic; returns false where it cannot (the engine then goes through the arrays).
  /// The images' arrays are then not moved.
  virtual bool update_ghost_records(double* /*rec*/, size_t /*stride*/, size_t /*n_real*/,
                                    size_t /*g0*/, size_t /*g1*/, double /*time*/) const {
    return false;
  }
  /// Number of distinct images (shifts are taken modulo this).
  virtual int period() const = 0;
  /// Shift s + wa - wb (the partner's image after both wrapped): modulo period() for the
  /// rotations of the wedge.
  virtual int compose(int s, int wa, int wb) const {
    const long P = period();
    return static_cast<int>(((long(s) + wa - wb) % P + P) % P);
  }
  /// Whether shift s is an image a ghost can be (the neighbours of the primary cell).
  virtual bool adjacent(int s) const { return s == 1 || s == period() - 1; }
  /// Angular speed of the seams (rad/s): a seam sweeping past particles at rest must trigger
  /// a rebuild like a moving particle, or seam-crossing contacts are missed between rebuilds.
  virtual double seam_omega() const { return 0.0; }
  /// How far an image can have moved relative to its owner's own motion in `elapsed` seconds
  /// since the rebuild (rho_max: the largest distance from the z axis then): the seams'
  /// sweep, |omega| elapsed rho_max.
  virtual double image_drift(double elapsed, double rho_max) const {
    return std::fabs(seam_omega()) * elapsed * rho_max;
  }
  /// Applies the linear part of image transform s to a vector in place (springs).
  virtual void transform_vector(int s, double* v) const = 0;

  // --- domain decomposition (simulate/parallel/domain.hpp: one domain per MPI rank; ghosts are
  // then also the other domains' particles near this one). The defaults are a single domain.
  /// The wraps of every domain at this rebuild as (id, shift): this domain's from shift
  /// (per row, as wrap() made it) and the others' (a spring's partner may wrap elsewhere).
  virtual void all_wraps(const Particles& p, const std::vector<int>& shift,
                         std::vector<std::pair<uint64_t, int>>& out) const {
    out.clear();
    for (size_t i = 0; i < p.n_real; ++i)
      if (shift[i]) out.emplace_back(p.id[i], shift[i]);
  }
  /// Hands every real row that lies in another domain, with the springs it owns, to that
  /// domain and appends the rows and springs that arrive (after wrap(), before the sort).
  virtual void migrate(Particles& /*p*/, std::vector<Spring>& /*springs*/, double /*time*/) {}
  /// True in every domain if b is true in any: the rebuild decision must be common.
  virtual bool any(bool b) const { return b; }
};

/// A neighbour list and the contact history per entry: the wall list's, and an EngineState's
/// (a checkpoint holds the history per list entry). The engine's pair and seam lists keep
/// their history beside their contact candidates (Candidates) and leave hist and touch empty.
struct PairList {
  std::vector<uint32_t> start;  // CSR offsets per particle i (size n_real + 1)
  std::vector<uint32_t> j;      // partner rows
  std::vector<double> hist;     // Model::kHist per entry: [the parts' in slot order: ContactModel]
  std::vector<uint8_t> touch;   // 1 if the pair was in contact at the last evaluation
};

/// The touching pairs of one thread's rows, compacted from a neighbour list, their law
/// inputs copied into one contiguous array per quantity, and the force and torques of each:
/// the law then runs over contiguous memory, vectorised without gathers (contact_batch.hpp).
struct ContactBatch {
  std::vector<uint32_t> i, j, k;  // rows and candidate index of each touching pair
  // law inputs, by quantity (see the In enum in contact_batch.hpp): x_i - x_j, radii, masses,
  // v_i - v_j, omega_i, omega_j
  static constexpr int kIn = 16;
  std::vector<double> in[kIn];
  std::vector<double> h[kMaxHist];        // contact history, by component
  std::vector<double> f[9];               // force on i, torque on i, torque on j
  std::vector<double> overlap, approach;  // delta / min radius, -v_n (statistics)
  void reserve(size_t n);
};

/// The touching wall contacts of one thread's rows, by quantity, for the law over them in
/// one vectorised loop (contact_batch.hpp, eval_walls): inputs, history, outputs, each indexed by
/// the WIn and WOut enums of contact_batch.hpp.
struct WallBatch {
  static constexpr int kIn = 13, kOut = 10;
  std::vector<uint32_t> k;      // wall list entry
  std::vector<double> in[kIn];  // nx ny nz delta Rs ms vx vy vz wx wy wz mu
  std::vector<double> h[kMaxHist];
  std::vector<double> out[kOut];  // fx fy fz ftx fty ftz mx my mz vn
  std::vector<double> arm, q[3];  // centre to contact distance D, contact point
  void reserve(size_t n);
};

/// The contact candidates of one thread's rows in a neighbour list: the entries (row i,
/// partner j, entry k) whose gap was below the inner skin at their last build, in list
/// order, and where each tile of rows starts (contact_batch.hpp, build_candidates). They hold the
/// pairs' contact history: only a candidate can be touching, and there are ~4 of them per
/// particle against ~6-8 list entries, so the history costs 40 % less than beside the list.
/// A thread's list holds its own rows' entries whose partner is its own too, in tiles, then
/// from `in0` on the entries of earlier threads' rows whose partner is its own (inbound:
/// it evaluates every pair whose partner it owns, so that each row's sums but those of the
/// rows that later threads' inbound pairs reach are its own thread's).
struct Candidates {
  std::vector<uint32_t> i, j, k;
  std::vector<double> h;       // history, H doubles per candidate (as PairList::hist)
  std::vector<uint8_t> touch;  // 1 if in contact at the last evaluation
  std::vector<size_t> tile;
  std::vector<uint32_t> reach;  // per tile: the largest partner row (0: none)
  size_t in0 = 0;               // the first inbound entry
  uint32_t in_reach = 0;        // the largest partner row of the inbound entries (0: none)
};

/// Statistics gathered during force evaluations since the last reset_stats().
struct StepStats {
  double max_overlap = 0;   // max overlap / smaller radius
  double max_approach = 0;  // max normal approach speed of a contact / m s-1
  long pair_contacts = 0;   // pair contacts at the last evaluation
  long wall_contacts = 0;   // wall contacts at the last evaluation
  long rebuilds = 0;        // neighbour-list rebuilds
  long ghost_contacts = 0;  // real-ghost contacts at the last evaluation (each seen once
                            // from each side of the seam: a pair counts as 2 halves)
  long wraps = 0;           // particles wrapped across a seam (periodic wedge)
  long lost_springs = 0;    // springs dropped at a wrap (no image of the partner wall)
};

/// The complete dynamic state of an engine between two steps (checkpoint and resume). It is
/// a raw copy: rows in their current order, the neighbour lists with their springs and touch
/// flags, the positions of the last rebuild and the rebuild bookkeeping, so that an engine
/// built again from the same scene and given this state continues bit for bit as if it had
/// never stopped (same thread count). Ghost rows are not stored: restore_state() re-creates
/// them with the GhostLayer from the positions of the last rebuild (the state its build()
/// saw) and moves them with update(), then checks the ghost keys against the stored ones.
struct EngineState {
  double time = 0;
  long steps = 0;
  Particles particles;                 // real rows only, in engine row order
  PairList pairs, ghost_pairs, walls;  // as in the engine
  std::vector<uint64_t> ghost_keys;
  std::vector<double> x0, y0, z0;  // positions at the last rebuild
  double t_build = 0, max_disp2 = 0, rho_max_build = 0;
  StepStats stats;
  std::vector<WallLoad> loads;
};

class EngineMirror;  // domain_mpi.hpp

class Engine {
 public:
  explicit Engine(const EngineParams& prm);
  ~Engine();
  Engine(Engine&&) = default;
  Engine& operator=(Engine&&) = default;

  Particles& particles() { return p_; }
  const Particles& particles() const { return p_; }
  /// Adds a wall; returns its index k (contacts with it are written as j = -(k+1)).
  size_t add_wall(const Wall& w);
  const std::vector<Wall>& walls() const { return walls_; }
  void set_ghost_layer(std::unique_ptr<GhostLayer> g);
  /// The gravity from the next setup() on: m s-2 along -z and along +x (a chute poured
  /// upright and then tilted).
  void set_gravity(double gz, double gx) {
    prm_.gravity = gz;
    prm_.gravity_x = gx;
  }

  /// Call once after particles and walls are set: chooses the variant, builds the lists,
  /// computes the forces of the initial state (velocity Verlet needs them).
  void setup();
  /// Advances n time steps.
  void step(long n = 1);
  /// The next force evaluation records every contact (see contacts()).
  void record_next() { record_ = true; }
  /// The contacts recorded at the last evaluation, thread by thread, made whole a few
  /// thousand at a time from the compact records (valid until the particles move).
  ContactSpans contacts() const;
  /// Wall loads of the last force evaluation.
  const std::vector<WallLoad>& wall_loads() const { return loads_; }

  double time() const { return time_; }
  void set_time(double t) { time_ = t; }
  long steps_done() const { return steps_; }
  double dt() const { return prm_.dt; }
  const EngineParams& params() const { return prm_; }
  const StepStats& stats() const { return stats_; }
  void reset_stats();
  /// Multiplies the velocity and spin of every real particle by f (a drag applied between
  /// steps: simulate pack's settling, never a run).
  void scale_velocities(double f);
  /// Translational plus rotational kinetic energy of the real particles / J.
  double kinetic_energy() const;
  /// Gravitational potential energy m g z of the real particles / J.
  double potential_energy() const;
  /// True if every position, velocity and angular velocity is finite.
  bool state_finite() const;
  /// The law and loops in use (e.g. "hertz+mindlin+gravity+walls").
  std::string variant() const;
  /// History doubles per contact of the law in use.
  int history_size() const { return H_; }
  /// Particle-pair list (for tests and diagnostics).
  const PairList& pair_list() const { return pairs_; }
  /// Real-ghost pair list (full style) and wall list (j = wall index), for tests.
  const PairList& ghost_pair_list() const { return ghost_pairs_; }
  const PairList& wall_list() const { return wall_list_; }
  /// Key of ghost row g >= n_real: (image shift << 32) | owner id.
  uint64_t ghost_key(size_t row) const { return ghost_keys_[row - p_.n_real]; }

  /// Checkpoint: a copy of the dynamic state (call between steps, after setup()).
  EngineState save_state() const;
  /// Resume: replaces setup() on an engine built with the same particles' scene, walls and
  /// ghost layer; the next step() continues exactly where save_state() was taken.
  void restore_state(const EngineState& s);
  /// Every real particle of the states of a decomposed run's domains, rows by id.
  static Particles join_particles(const std::vector<EngineState>& pieces);
  /// Resume on another rank count (or on one process from a decomposed run): replaces
  /// setup() on an engine holding join_particles(pieces); every contact spring of the
  /// pieces is carried into fresh lists (by ids, as across a rebuild), time and step count
  /// continue, forces are evaluated afresh. The same particles and contacts continue, not
  /// bit for bit.
  void setup_rejoined(const std::vector<EngineState>& pieces);

 private:
  friend class EngineMirror;  // the picture of a decomposed run as a whole (domain_mpi.hpp)
  // what the force pass does last, each thread on its own rows: nothing, the step's final
  // half kick, or that kick and the next step's half kick and drift
  // (Start: the half kick and drift that open a call's first step, drift_kick)
  enum class Tail { None, Kick, KickDrift, Start };
  // One force evaluation (steps = 1), or those of up to `steps` steps of one call in one
  // parallel region: each but the call's last ends with Tail::KickDrift, that one with
  // `last`. Returns the steps evaluated: the pass stops before a step that needs a rebuild
  // (time_ is then the last evaluated step's).
  template <class Model>
  long forces(Tail last, long steps);
  // its threads' shared state and steps (forces.cpp), a class of the engine's own
  template <class Model>
  struct ForcePass;
  long compute_forces(Tail last = Tail::None, long steps = 1);
  void drift_kick();
  // (rec: the rows' state in the per-row records, hot_, else in the particles' arrays)
  void kick_rows(Tail tail, const double* const F[6], size_t f0, size_t i0, size_t i1, double& m2,
                 double& m1, double* rec = nullptr);
  void records_to_arrays(size_t a, size_t b);
  // (row i's sums at FA + kAcc * (i & mask): the thread's ring, Buffer)
  void finish_rows(Tail tail, double* FA, size_t mask, size_t a, size_t b, double& m2, double& m1,
                   double* rec);
  void index_wall_rows();
  bool large_heap() const;
  void trim_heap(long step);  // (after a build of large candidates, at step)
  void partition_rows();
  bool need_rebuild() const { return need_rebuild(max_disp2_, time_); }
  // (disp2: the largest squared displacement since the last rebuild, at time)
  bool need_rebuild(double disp2, double time) const;
  void rebuild();
  template <class S>
  void rebuild_with();  // rebuild() with springs of type S (rebuild.cpp), in its steps:
  template <class S>
  void gather_springs(std::vector<S>& act) const;
  void sort_rows();
  template <class S>
  void restore_springs(const std::vector<S>& act, uint64_t nid);
  void mark_rebuild();
  void build_lists();
  // the contact candidates of every thread from the rows' present positions, with no
  // history (rebuild and resume put it in), and their reference positions x1_..z1_
  void build_all_candidates();
  void configure();  // variant flags and per-wall arrays (part of setup)
  // the tangential part run: the law's, or none where it exerts no force (friction_)
  int tangential_part() const {
    return friction_ ? prm_.law.tangential : part_index<NoTangential>();
  }
  void size_buffers();

  EngineParams prm_;
  Particles p_;
  std::vector<Wall> walls_;
  std::vector<WallPose> poses_;
  std::unique_ptr<GhostLayer> ghosts_;
  std::vector<uint64_t> ghost_keys_;

  PairList pairs_;
  PairList ghost_pairs_;              // real i with ghost rows (full style)
  PairList wall_list_;                // j = wall index
  std::vector<uint32_t> wall_rows_;   // the row of each entry of wall_list_
  std::vector<double> x0_, y0_, z0_;  // positions at the last rebuild
  double t_build_ = 0;
  double max_disp2_ = 0;      // max squared displacement since the last rebuild
  double cand_disp2_ = 0;     // max squared displacement of a real row since x1_ (the drift)
  double rho_max_build_ = 0;  // max distance from the z axis at the last rebuild

  // what the scene switches on (chosen in setup): the contact model is a compile-time
  // variant (ContactModel of its parts), gravity and walls are loops that run or not
  bool friction_ = false, gravity_ = false, walls_on_ = false;
  int H_ = 0;  // history doubles per contact (ContactModel::kHist)

  // threading: thread t owns rows [chunk_[t], chunk_[t+1]) and evaluates every pair whose
  // partner j is one of them: its inbound pairs come from rows [lo_in_[t], chunk_[t]) of
  // earlier threads, whose share (+F on i) goes to its buffer `back`; from row tail_[t] on,
  // its own rows wait for the buffers of the later threads whose inbound pairs reach them
  int nthreads_ = 1;
  std::vector<size_t> chunk_, lo_in_, tail_;
  // and the ghost rows [n_real + gchunk_[t], n_real + gchunk_[t+1]): where the ghost layer
  // splits, the images of its own rows (it moves them in the force pass), else equal shares
  std::vector<size_t> gchunk_;
  // Per thread, the sums of the pair, seam and wall forces and torques of one evaluation,
  // one cache line per row: fx fy fz - | tx ty tz - (contact_batch.hpp, accumulate), copied into
  // the particles' arrays by the kicks (an evaluation that records its contacts sums into
  // those directly). A row's sums live only from its first pair with an earlier row to its
  // kick, a window of rows that moves along with the tiles: row i sums at slot i & (ring
  // rows - 1) of a ring that holds the widest window (Engine::forces), so the slots stay in
  // cache where one line per row of the bed came from memory at every step (160,000
  // particles: 10 MB). The inbound pairs' share of earlier threads' rows goes to `back`.
  // All zeros between evaluations.
  struct Buffer {
    PageArray back;  // rows [lo_in_t, chunk_t) x 8 doubles
    size_t rows = 0;
    PageArray ring;  // ring_rows x 8 doubles (a power of two)
    size_t ring_rows = 0;
  };
  std::vector<Buffer> buf_;
  // per thread, the evaluation whose inbound pairs it has summed (back complete)
  struct alignas(64) Flag {
    std::atomic<uint64_t> v{0};
  };
  std::unique_ptr<Flag[]> done_;
  uint64_t epoch_ = 0;  // evaluations so far
  // The steps of one call evaluated in one parallel region (forces): the threads meet once
  // per step, at a barrier that spins (an OpenMP barrier wakes its waiters with a system
  // call: 1.3 us against 0.2 us on this 2-core VM; the region's fork and join cost ~4.5 us
  // of a 67 us step of 2,500 particles at 2 threads), and hand each other their largest
  // displacements there, in slots by the step's parity (a thread that runs ahead writes the
  // other one).
  struct SpinBarrier {
    alignas(64) std::atomic<uint32_t> count{0};
    alignas(64) std::atomic<uint32_t> gen{0};
    void wait(int threads);
  };
  struct alignas(64) Slot {
    double m2 = 0, m1 = 0, d2 = 0;  // (as in forces: since the rebuild, the candidates; ghosts)
  };
  std::unique_ptr<SpinBarrier> bar_;
  std::unique_ptr<Slot[]> slots_;  // 2 per thread
  std::vector<WallPose> tposes_;   // per thread, the walls' poses at its step
  // per thread: the touching pairs of its rows (pairs and seam ghosts)
  std::vector<ContactBatch> batch_, gbatch_;
  std::vector<WallBatch> wbatch_;
  // per row, what the pair kernel reads of it in one record (tuning.hpp, kHot), refreshed
  // at every force evaluation; on pages of their own, handed back after an evaluation that
  // recorded its contacts (a snapshot's writer then needs memory, the records do not)
  PageArray hot_;
  // Whether the real rows' records hold their state and the arrays are stale: between two
  // steps of one call the kicks and drift read and write the records only, so the rows'
  // state crosses memory once per step (160,000 particles: the arrays were read for the
  // records and read and written again by the kicks). The arrays are brought up to date
  // where anything else reads them: the last step of a call, a rebuild, the seam images.
  bool hot_fresh_ = false;
  // contact candidates per thread (pairs, seam ghosts) with the pairs' history: built again
  // (the history carried over) after every rebuild of the lists, on resume, and when a row
  // has moved by inner_skin_ / 2 since x1_..z1_ (all rows)
  std::vector<Candidates> cand_, gcand_;
  std::vector<double> x1_, y1_, z1_;
  double inner_skin_ = 0;  // m
  bool cand_dirty_ = true;

  std::vector<Spring> pending_;  // springs the next rebuild puts back (setup_rejoined)
  bool record_ = false;
  std::vector<ThreadRecords> records_;  // per thread, until the next evaluation
  std::vector<size_t> last_found_;      // pair and seam contacts per thread at the last one
  std::vector<WallLoad> loads_;
  StepStats stats_;
  double time_ = 0;
  long steps_ = 0;
  long last_large_build_ = std::numeric_limits<long>::min() / 2;  // its step (trim_heap)
  bool ready_ = false;
};

}  // namespace vc::sim
