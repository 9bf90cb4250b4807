#ifdef VC_MPI
#include "simulate/parallel/domain_mpi.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <numeric>
#include <thread>
#include <unordered_map>
#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#endif

#include "error.hpp"

namespace vc::sim {

namespace {
// ids and keys travel inside the double buffers bit for bit
double as_double(uint64_t u) {
  double d;
  std::memcpy(&d, &u, sizeof d);
  return d;
}
uint64_t as_u64(double d) {
  uint64_t u;
  std::memcpy(&u, &d, sizeof u);
  return u;
}

// the per-row fields a migrating particle carries (forces are recomputed after a rebuild)
constexpr int kRow = 15;
void pack_row(const Particles& p, size_t i, double* b) {
  const double v[kRow] = {
      p.x[i],    p.y[i],        p.z[i],       p.vx[i],          p.vy[i],
      p.vz[i],   p.wx[i],       p.wy[i],      p.wz[i],          p.radius[i],
      p.mass[i], p.inv_mass[i], p.inertia[i], p.inv_inertia[i], as_double(p.id[i])};
  std::memcpy(b, v, sizeof v);
}
void unpack_row(Particles& p, size_t i, const double* b) {
  p.x[i] = b[0];
  p.y[i] = b[1];
  p.z[i] = b[2];
  p.vx[i] = b[3];
  p.vy[i] = b[4];
  p.vz[i] = b[5];
  p.wx[i] = b[6];
  p.wy[i] = b[7];
  p.wz[i] = b[8];
  p.radius[i] = b[9];
  p.mass[i] = b[10];
  p.inv_mass[i] = b[11];
  p.inertia[i] = b[12];
  p.inv_inertia[i] = b[13];
  p.id[i] = as_u64(b[14]);
}
// Every rank's `mine`, concatenated in rank order, on every rank.
template <class T>
std::vector<T> allgather(const std::vector<T>& mine, MPI_Datatype type, MPI_Comm comm) {
  int size = 1;
  MPI_Comm_size(comm, &size);
  int cnt = static_cast<int>(mine.size());
  std::vector<int> counts(size), displ(size);
  MPI_Allgather(&cnt, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
  int tot = 0;
  for (int q = 0; q < size; ++q) {
    displ[q] = tot;
    tot += counts[q];
  }
  std::vector<T> all(static_cast<size_t>(tot));
  MPI_Allgatherv(mine.data(), cnt, type, all.data(), counts.data(), displ.data(), type, comm);
  return all;
}

// Alltoallv's arguments for rows of `width` doubles: counts and displacements in doubles;
// returns the total.
int layout(const std::vector<int>& rows, int width, std::vector<int>& count,
           std::vector<int>& displ) {
  count.resize(rows.size());
  displ.resize(rows.size());
  int total = 0;
  for (size_t q = 0; q < rows.size(); ++q) {
    count[q] = rows[q] * width;
    displ[q] = total;
    total += count[q];
  }
  return total;
}

constexpr int kSpring = sizeof(Spring) / sizeof(double);
static_assert(sizeof(Spring) % sizeof(double) == 0, "Spring travels as doubles");
// what a ghost needs every step: position, velocity, spin (9), with its image's rotation
constexpr int kMove = 9;
}  // namespace

DomainGhosts::DomainGhosts(MPI_Comm comm, const Decomposition& d,
                           std::unique_ptr<WedgeGhosts> wedge, bool replicated)
    : comm_(comm), d_(d), wedge_(std::move(wedge)), replicated_(replicated) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
  if (d_.parts != size_) throw Error("domains: decomposition and communicator sizes differ");
  send_count_.assign(size_, 0);
  recv_count_.assign(size_, 0);
  // the image rotations, once (Decomposition::image's cos and sin for every shift)
  for (int k = 0; k < std::max(1, period()); ++k) {
    double c = 1, sn = 0;
    d_.image(k, c, sn);
    cos_.push_back(c);
    sin_.push_back(sn);
  }
}

void DomainGhosts::rotate(int s, double* b) const {
  if (s == 0) return;
  const double c = cos_[s], sn = sin_[s];
  for (int v = 0; v < 9; v += 3) {  // position, velocity, spin: x and y
    const double x = c * b[v] - sn * b[v + 1], y = sn * b[v] + c * b[v + 1];
    b[v] = x;
    b[v + 1] = y;
  }
}

void DomainGhosts::transform_vector(int s, double* v) const {
  if (wedge_) wedge_->transform_vector(s, v);
}

int DomainGhosts::partners() const {
  int k = 0;
  for (int q = 0; q < size_; ++q) k += (send_count_[q] > 0 || recv_count_[q] > 0) && q != rank_;
  return k;
}

bool DomainGhosts::any(bool b) const {
  int v = b ? 1 : 0, r = 0;
  MPI_Allreduce(&v, &r, 1, MPI_INT, MPI_LOR, comm_);
  return r != 0;
}

void DomainGhosts::exchange(const std::vector<int>& scount, const std::vector<double>& sbuf,
                            int width, std::vector<int>& rcount, std::vector<double>& rbuf) const {
  // counts in rows, then the rows; Alltoallv keeps the source order (deterministic rows)
  rcount.assign(size_, 0);
  MPI_Alltoall(scount.data(), 1, MPI_INT, rcount.data(), 1, MPI_INT, comm_);
  std::vector<int> sc, sd, rc, rd;
  layout(scount, width, sc, sd);
  rbuf.resize(static_cast<size_t>(layout(rcount, width, rc, rd)));
  MPI_Alltoallv(sbuf.data(), sc.data(), sd.data(), MPI_DOUBLE, rbuf.data(), rc.data(), rd.data(),
                MPI_DOUBLE, comm_);
}

void DomainGhosts::wrap(Particles& p, double time, std::vector<int>& shift) {
  if (wedge_)
    wedge_->wrap(p, time, shift);
  else
    shift.assign(p.n_real, 0);
}

void DomainGhosts::all_wraps(const Particles& p, const std::vector<int>& shift,
                             std::vector<std::pair<uint64_t, int>>& out) const {
  std::vector<int64_t> mine;
  for (size_t i = 0; i < p.n_real; ++i)
    if (shift[i]) {
      mine.push_back(static_cast<int64_t>(p.id[i]));
      mine.push_back(shift[i]);
    }
  const std::vector<int64_t> all = allgather(mine, MPI_INT64_T, comm_);
  out.clear();
  for (size_t k = 0; k + 1 < all.size(); k += 2)
    out.emplace_back(static_cast<uint64_t>(all[k]), static_cast<int>(all[k + 1]));
}

void DomainGhosts::migrate(Particles& p, std::vector<Spring>& springs, double time) {
  const size_t n = p.n_real;
  std::vector<int> dest(n);
  for (size_t i = 0; i < n; ++i) dest[i] = d_.owner(p.x[i], p.y[i], p.z[i], time);
  // rows that stay, in their order
  std::vector<uint32_t> keep;
  keep.reserve(n);
  for (size_t i = 0; i < n; ++i)
    if (dest[i] == rank_) keep.push_back(static_cast<uint32_t>(i));
  std::vector<int> scount(size_, 0), rcount;
  std::vector<double> sbuf, rbuf;
  std::vector<int> kcount(size_, 0), krcount;
  std::vector<double> kbuf, krbuf;
  if (!replicated_) {
    // the rows that leave, grouped by destination, and the springs they own
    std::unordered_map<uint64_t, int> leaving;
    std::vector<std::vector<uint32_t>> by(size_);
    for (size_t i = 0; i < n; ++i)
      if (dest[i] != rank_) {
        by[dest[i]].push_back(static_cast<uint32_t>(i));
        leaving[p.id[i]] = dest[i];
      }
    for (int q = 0; q < size_; ++q) {
      scount[q] = static_cast<int>(by[q].size());
      for (uint32_t i : by[q]) {
        sbuf.resize(sbuf.size() + kRow);
        pack_row(p, i, &sbuf[sbuf.size() - kRow]);
      }
    }
    std::vector<std::vector<Spring>> sp(size_);
    size_t out = 0;
    for (const Spring& s : springs) {
      const auto it = leaving.find(s.owner);
      if (it == leaving.end())
        springs[out++] = s;
      else
        sp[it->second].push_back(s);
    }
    springs.resize(out);
    for (int q = 0; q < size_; ++q) {
      kcount[q] = static_cast<int>(sp[q].size());
      const size_t o = kbuf.size();
      kbuf.resize(o + kSpring * sp[q].size());
      if (!sp[q].empty()) std::memcpy(&kbuf[o], sp[q].data(), sizeof(Spring) * sp[q].size());
    }
  }
  // every rank takes part in the exchange, even with nothing to send (collectives)
  exchange(scount, sbuf, kRow, rcount, rbuf);
  exchange(kcount, kbuf, kSpring, krcount, krbuf);
  replicated_ = false;
  const size_t nkeep = keep.size(), nin = rbuf.size() / kRow;
  // compact the staying rows to the front (keep is increasing, so in place), then the arrivals
  std::vector<double> row(kRow);
  for (size_t k = 0; k < nkeep; ++k)
    if (keep[k] != k) {
      pack_row(p, keep[k], row.data());
      unpack_row(p, k, row.data());
    }
  p.resize(nkeep + nin);
  for (size_t k = 0; k < nin; ++k) unpack_row(p, nkeep + k, &rbuf[kRow * k]);
  p.n_real = nkeep + nin;
  const size_t sin = krbuf.size() / kSpring, s0 = springs.size();
  springs.resize(s0 + sin);
  if (sin) std::memcpy(&springs[s0], krbuf.data(), sizeof(Spring) * sin);
}

void DomainGhosts::build(Particles& p, std::vector<uint64_t>& keys, double time) {
  const size_t n = p.n_real;
  // the halo: for each destination, the rows (and image shifts) it needs, in row order
  std::vector<std::vector<std::pair<uint32_t, int>>> by(size_);
  std::vector<std::pair<int, int>> targets;
  for (size_t i = 0; i < n; ++i) {
    d_.halo_targets(rank_, p.x[i], p.y[i], p.z[i], time, targets);
    for (const auto& t : targets) by[t.first].emplace_back(static_cast<uint32_t>(i), t.second);
  }
  send_row_.clear();
  send_shift_.clear();
  for (int q = 0; q < size_; ++q) {
    send_count_[q] = static_cast<int>(by[q].size());
    for (const auto& e : by[q]) {
      send_row_.push_back(e.first);
      send_shift_.push_back(e.second);
    }
  }
  // first exchange: what a ghost keeps until the next rebuild (and its state now)
  constexpr int kBuild = kRow + 1;
  std::vector<double> sbuf(kBuild * send_row_.size()), rbuf;
  for (size_t k = 0; k < send_row_.size(); ++k) {
    double* b = &sbuf[kBuild * k];
    pack_row(p, send_row_[k], b);
    rotate(send_shift_[k], b);
    b[kRow] = send_shift_[k];
  }
  exchange(send_count_, sbuf, kBuild, recv_count_, rbuf);
  recv_total_ = rbuf.size() / kBuild;
  // what every update() until the next rebuild sends and receives
  layout(send_count_, kMove, move_sc_, move_sd_);
  layout(recv_count_, kMove, move_rc_, move_rd_);
  p.resize(n + recv_total_);
  keys.assign(recv_total_, 0);
  const uint64_t P = static_cast<uint64_t>(std::max(1, period()));
  for (size_t g = 0; g < recv_total_; ++g) {
    const double* b = &rbuf[kBuild * g];
    unpack_row(p, n + g, b);
    const int s = static_cast<int>(b[kRow]);
    // the wedge's key convention: image s (mod P) << 32 | owner id; s = 0 is the real one
    const uint64_t sm = static_cast<uint64_t>((s % static_cast<int>(P) + P) % P);
    keys[g] = (sm << 32) | p.id[n + g];
  }
}

void DomainGhosts::update(Particles& p, double) {
  const size_t n = p.n_real;
  sbuf_.resize(kMove * send_row_.size());
  for (size_t k = 0; k < send_row_.size(); ++k) {
    const size_t i = send_row_[k];
    double* b = &sbuf_[kMove * k];
    b[0] = p.x[i];
    b[1] = p.y[i];
    b[2] = p.z[i];
    b[3] = p.vx[i];
    b[4] = p.vy[i];
    b[5] = p.vz[i];
    b[6] = p.wx[i];
    b[7] = p.wy[i];
    b[8] = p.wz[i];
    rotate(send_shift_[k], b);
  }
  rbuf_.resize(kMove * recv_total_);
  MPI_Alltoallv(sbuf_.data(), move_sc_.data(), move_sd_.data(), MPI_DOUBLE, rbuf_.data(),
                move_rc_.data(), move_rd_.data(), MPI_DOUBLE, comm_);
  for (size_t g = 0; g < recv_total_; ++g) {
    const double* b = &rbuf_[kMove * g];
    const size_t r = n + g;
    p.x[r] = b[0];
    p.y[r] = b[1];
    p.z[r] = b[2];
    p.vx[r] = b[3];
    p.vy[r] = b[4];
    p.vz[r] = b[5];
    p.wx[r] = b[6];
    p.wy[r] = b[7];
    p.wz[r] = b[8];
  }
}

void EngineMirror::refresh(Engine& W, const Engine& L, MPI_Comm comm, bool records) {
  int size = 1, rank = 0;
  MPI_Comm_size(comm, &size);
  MPI_Comm_rank(comm, &rank);
  // what the run loop reads besides the rows: parameters, walls, variant flags, clock
  W.prm_ = L.prm_;
  W.walls_ = L.walls_;
  W.poses_ = L.poses_;
  W.friction_ = L.friction_;
  W.gravity_ = L.gravity_;
  W.walls_on_ = L.walls_on_;
  W.H_ = L.H_;
  W.nthreads_ = L.nthreads_;
  W.time_ = L.time_;
  W.steps_ = L.steps_;
  // every rank's rows, placed by id
  const Particles& p = L.p_;
  std::vector<double> mine(kRow * p.n_real);
  for (size_t i = 0; i < p.n_real; ++i) pack_row(p, i, &mine[kRow * i]);
  const std::vector<double> all = allgather(mine, MPI_DOUBLE, comm);
  const size_t n = all.size() / kRow;
  Particles& w = W.p_;
  w.resize(n);
  w.n_real = n;
  for (size_t k = 0; k < n; ++k) {
    const uint64_t id = as_u64(all[kRow * k + 14]);
    if (id >= n) throw Error("domains: particle ids are not 0 .. N-1");
    unpack_row(w, id, &all[kRow * k]);
  }
  // wall loads and statistics, reduced in rank order
  const size_t nw = L.loads_.size();
  std::vector<double> ld(4 * nw + 8);
  for (size_t k = 0; k < nw; ++k) {
    for (int c = 0; c < 3; ++c) ld[4 * k + c] = L.loads_[k].f[c];
    ld[4 * k + 3] = L.loads_[k].torque_z;
  }
  const StepStats& st = L.stats_;
  const double extra[8] = {
      st.max_overlap,           st.max_approach,           double(st.pair_contacts),
      double(st.wall_contacts), double(st.ghost_contacts), double(st.wraps),
      double(st.lost_springs),  double(st.rebuilds)};
  std::copy(extra, extra + 8, ld.begin() + 4 * nw);
  const std::vector<double> lds = allgather(ld, MPI_DOUBLE, comm);
  W.loads_.assign(nw, WallLoad{});
  StepStats sum;
  const size_t stride = ld.size();
  for (int q = 0; q < size; ++q) {
    const double* b = &lds[stride * q];
    for (size_t k = 0; k < nw; ++k) {
      for (int c = 0; c < 3; ++c) W.loads_[k].f[c] += b[4 * k + c];
      W.loads_[k].torque_z += b[4 * k + 3];
    }
    const double* e = b + 4 * nw;
    sum.max_overlap = std::max(sum.max_overlap, e[0]);
    sum.max_approach = std::max(sum.max_approach, e[1]);
    sum.pair_contacts += static_cast<long>(e[2]);
    sum.wall_contacts += static_cast<long>(e[3]);
    sum.ghost_contacts += static_cast<long>(e[4]);
    sum.wraps += static_cast<long>(e[5]);
    sum.lost_springs += static_cast<long>(e[6]);
    sum.rebuilds = static_cast<long>(e[7]);  // every rank rebuilds together
  }
  W.stats_ = sum;
  // contact records, to rank 0 (the writer)
  W.records_.clear();
  if (records) {
    static_assert(sizeof(ContactRecord) % sizeof(double) == 0, "records travel as doubles");
    constexpr int kRec = sizeof(ContactRecord) / sizeof(double);
    std::vector<ContactRecord> rc;  // this rank's threads' records, in order
    const ContactSpans mine = L.contacts();
    rc.reserve(count(mine));
    mine.each([&](const ContactRecord* p, size_t n) { rc.insert(rc.end(), p, p + n); });
    int cnt = static_cast<int>(rc.size() * kRec);
    std::vector<int> counts(size), displ(size);
    MPI_Gather(&cnt, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm);
    int tot = 0;
    for (int q = 0; q < size; ++q) {
      displ[q] = tot;
      tot += counts[q];
    }
    std::vector<ContactRecord> got(rank == 0 ? static_cast<size_t>(tot / kRec) : 0);
    MPI_Gatherv(rc.data(), cnt, MPI_DOUBLE, got.data(), counts.data(), displ.data(), MPI_DOUBLE, 0,
                comm);
    W.records_.clear();
    W.records_.emplace_back();
    W.records_.back().whole = std::move(got);
  }
  W.ready_ = false;  // a picture: never stepped
}

int mpi_ranks() {
  int init = 0, fin = 0;
  MPI_Initialized(&init);
  MPI_Finalized(&fin);
  if (!init || fin) return 1;
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

namespace {
// (a scope in which LeakSanitizer ignores allocations; nothing without the sanitizer)
struct LeaksIgnored {
#if defined(__SANITIZE_ADDRESS__)
  LeaksIgnored() { __lsan_disable(); }
  ~LeaksIgnored() { __lsan_enable(); }
#endif
};
}  // namespace

void mpi_init(int* argc, char*** argv) {
  [[maybe_unused]] LeaksIgnored ignored;
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
}
void mpi_finalize() {
  [[maybe_unused]] LeaksIgnored ignored;
  MPI_Finalize();
}

MpiRuntime::MpiRuntime(int* argc, char*** argv) {
  // one rank (or none) is the serial engine: MPI only for a launch of several
  if (launcher_ranks() <= 1) return;
  mpi_init(argc, argv);
  active = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
}

bool MpiRuntime::finish(int rc) {
  if (!active) return true;
  // one non-blocking barrier for every rank, failed or not, so that they all match
  MPI_Request req;
  MPI_Ibarrier(MPI_COMM_WORLD, &req);
  if (rc == 0) {
    MPI_Wait(&req, MPI_STATUS_IGNORE);
    return true;
  }
  for (int k = 0; k < 500; ++k) {  // 5 s
    int done = 0;
    MPI_Test(&req, &done, MPI_STATUS_IGNORE);
    if (done) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

MpiRuntime::~MpiRuntime() {
  if (active) mpi_finalize();
}

}  // namespace vc::sim
#endif
