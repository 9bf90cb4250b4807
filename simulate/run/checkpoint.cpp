#include "simulate/run/checkpoint.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <type_traits>

#include "error.hpp"
#include "layout.hpp"
#include "provenance.hpp"
#include "signals.hpp"

namespace vc::sim {

namespace L = vc::layout::samples;

namespace {

// The dataset of the engine's step count (read alone by checkpoint_steps).
constexpr const char* kStepsPath = "/engine/steps";

// The Particles arrays of doubles, in a fixed order (names in the file).
struct Column {
  const char* name;
  std::vector<double> Particles::*v;
};
const Column kColumns[] = {{"x", &Particles::x},
                           {"y", &Particles::y},
                           {"z", &Particles::z},
                           {"vx", &Particles::vx},
                           {"vy", &Particles::vy},
                           {"vz", &Particles::vz},
                           {"wx", &Particles::wx},
                           {"wy", &Particles::wy},
                           {"wz", &Particles::wz},
                           {"fx", &Particles::fx},
                           {"fy", &Particles::fy},
                           {"fz", &Particles::fz},
                           {"tx", &Particles::tx},
                           {"ty", &Particles::ty},
                           {"tz", &Particles::tz},
                           {"radius", &Particles::radius},
                           {"mass", &Particles::mass},
                           {"inv_mass", &Particles::inv_mass},
                           {"inertia", &Particles::inertia},
                           {"inv_inertia", &Particles::inv_inertia}};

template <class T>
std::vector<int64_t> to_i64(const std::vector<T>& v) {
  return std::vector<int64_t>(v.begin(), v.end());
}

void write_list(h5::File& f, const std::string& g, const PairList& l) {
  f.write(g + "/start", to_i64(l.start));
  f.write(g + "/j", to_i64(l.j));
  f.write(g + "/hist", l.hist);
  f.write(g + "/touch", l.touch);
}

PairList read_list(const h5::File& f, const std::string& g) {
  PairList l;
  for (int64_t v : f.read<int64_t>(g + "/start")) l.start.push_back(static_cast<uint32_t>(v));
  for (int64_t v : f.read<int64_t>(g + "/j")) l.j.push_back(static_cast<uint32_t>(v));
  l.hist = f.read<double>(g + "/hist");
  l.touch = f.read<uint8_t>(g + "/touch");
  return l;
}

// POD records stored as raw bytes (their layout is checked by size on reading).
template <class T>
void write_pod(h5::File& f, const std::string& d, const T* p, size_t count) {
  static_assert(std::is_trivially_copyable<T>::value, "raw record");
  std::vector<uint8_t> b(sizeof(T) * count);
  if (count) std::memcpy(b.data(), p, b.size());
  f.write(d, b);
}
template <class T>
std::vector<T> read_pod(const h5::File& f, const std::string& d) {
  const auto b = f.read<uint8_t>(d);
  if (b.size() % sizeof(T) != 0) f.fail(d, "record size differs (checkpoint of another build?)");
  std::vector<T> v(b.size() / sizeof(T));
  if (!v.empty()) std::memcpy(v.data(), b.data(), b.size());
  return v;
}

// FNV-1a 64 over the bytes of every field, each preceded by its size (so that moving bytes
// between neighbouring fields changes the sum).
struct Hasher {
  uint64_t h = 1469598103934665603ull;
  void bytes(const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t k = 0; k < n; ++k) {
      h ^= b[k];
      h *= 1099511628211ull;
    }
  }
  void size(size_t n) {
    const uint64_t v = n;
    bytes(&v, sizeof v);
  }
  template <class T>
  void pod(const T& v) {
    bytes(&v, sizeof v);
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    size(v.size());
    if (!v.empty()) bytes(v.data(), v.size() * sizeof(T));
  }
  void str(const std::string& s) {
    size(s.size());
    bytes(s.data(), s.size());
  }
  void list(const PairList& l) {
    vec(l.start);
    vec(l.j);
    vec(l.hist);
    vec(l.touch);
  }
};

// The contacts are hashed column by column, as one array each (size, then bytes), which is
// what hashing the file's columns gives: the sum does not depend on how records are split.
void hash_contacts(Hasher& H, const ContactSpans& c) {
  const size_t nc = count(c);
  auto column = [&](size_t per, auto&& field) {
    H.size(per * nc);
    c.each([&](const ContactRecord* p, size_t n) {
      for (size_t k = 0; k < n; ++k) H.bytes(field(p[k]), per * sizeof(double));
    });
  };
  // (ids as the file's 64-bit integers)
  for (int which = 0; which < 2; ++which) {
    H.size(nc);
    c.each([&](const ContactRecord* p, size_t n) {
      for (size_t k = 0; k < n; ++k) {
        const int64_t v = which == 0 ? p[k].i : p[k].j;
        H.bytes(&v, sizeof v);
      }
    });
  }
  column(3, [](const ContactRecord& r) { return static_cast<const void*>(r.f); });
  column(3, [](const ContactRecord& r) { return static_cast<const void*>(r.branch); });
  column(3, [](const ContactRecord& r) { return static_cast<const void*>(r.point); });
}

void hash_snapshot(Hasher& H, const SnapshotData& s, const ContactSpans& c) {
  H.pod(s.time);
  H.vec(s.pos);
  H.vec(s.vel);
  H.vec(s.ang);
  hash_contacts(H, c);
}

std::string hex(uint64_t v) {
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

}  // namespace

uint64_t checksum(const Checkpoint& c) {
  Hasher H;
  H.str(c.scene);
  H.str(c.fingerprint);
  H.pod(c.dt);
  const EngineState& e = c.engine;
  H.pod(e.time);
  H.pod(e.t_build);
  H.pod(e.max_disp2);
  H.pod(e.rho_max_build);
  const int64_t steps = e.steps;
  H.pod(steps);
  for (const auto& col : kColumns) H.vec(e.particles.*col.v);
  H.vec(e.particles.id);
  H.list(e.pairs);
  H.list(e.ghost_pairs);
  H.list(e.walls);
  H.vec(e.ghost_keys);
  H.vec(e.x0);
  H.vec(e.y0);
  H.vec(e.z0);
  H.pod(e.stats);
  H.vec(e.loads);
  H.size(c.schedule.size());
  for (const auto& [k, v] : c.schedule) {
    H.str(k);
    H.vec(v);
  }
  H.size(c.loop.size());
  for (const auto& [k, v] : c.loop) {
    H.str(k);
    H.pod(v);
  }
  H.size(c.monitor.size());
  for (const auto& r : c.monitor) {
    for (double v :
         {r.time, r.kinetic_energy, r.vane_torque, r.bed_height, r.max_overlap, r.coordination})
      H.pod(v);
    H.vec(r.wall_torque);
    H.vec(r.wall_force);
  }
  const int64_t segs = c.segments, np = c.n_particles, ni = c.init_particles;
  H.pod(segs);
  H.pod(c.wall_seconds);
  H.str(c.engine_version);
  H.str(c.variant);
  H.str(c.contact_law);
  H.pod(np);
  H.pod(ni);
  H.vec(c.segment_sums);
  if (c.ranks > 1) {  // (a one-process checkpoint hashes as before domains existed)
    const int64_t r = c.ranks, g = c.generation;
    H.pod(r);
    H.pod(g);
    H.vec(c.domain_sums);
  }
  return H.h;
}

std::string domain_path(const std::string& ckpt, long generation, long k) {
  return ckpt + ".g" + std::to_string(generation) + ".r" + std::to_string(k);
}

std::string segment_path(const std::string& ckpt, long k) {
  return ckpt + ".seg" + std::to_string(k);
}

void write_checkpoint(const std::string& path, const Checkpoint& c) {
  const std::string tmp = path + ".tmp";
  signals::track(tmp);  // a signal that ends the process removes it
  try {
    h5::File f = h5::File::create(tmp);
    write_provenance(f, kCheckpointSchema, "simulate", c.scene);
    f.set_attr("/", "checksum", hex(checksum(c)));
    f.set_attr("/", "engine_version", c.engine_version);
    f.set_attr("/", "variant", c.variant);
    f.set_attr("/", "contact_law", c.contact_law);
    f.set_attr("/", "n_particles", static_cast<int64_t>(c.n_particles));
    f.set_attr("/", "init_particles", static_cast<int64_t>(c.init_particles));
    f.write("/segments/checksum",
            c.segment_sums.empty() ? std::vector<uint64_t>{0} : c.segment_sums);
    f.set_attr("/segments/checksum", "count", static_cast<int64_t>(c.segment_sums.size()));
    f.set_attr("/", "fingerprint", c.fingerprint);
    f.set_attr("/", "dt", c.dt);
    f.set_attr("/", "segments", static_cast<int64_t>(c.segments));
    f.set_attr("/", "wall_seconds", c.wall_seconds);
    if (c.ranks > 1) {
      f.set_attr("/", "ranks", static_cast<int64_t>(c.ranks));
      f.set_attr("/", "generation", static_cast<int64_t>(c.generation));
      f.write("/domains/checksum",
              c.domain_sums.empty() ? std::vector<uint64_t>{0} : c.domain_sums);
      f.set_attr("/domains/checksum", "count", static_cast<int64_t>(c.domain_sums.size()));
    }
    const EngineState& e = c.engine;
    f.write("/engine/scalars",
            std::vector<double>{e.time, e.t_build, e.max_disp2, e.rho_max_build});
    f.write(kStepsPath, std::vector<int64_t>{e.steps});
    for (const auto& col : kColumns)
      f.write(std::string("/engine/particles/") + col.name, e.particles.*col.v);
    f.write("/engine/particles/id", e.particles.id);
    write_list(f, "/engine/pairs", e.pairs);
    write_list(f, "/engine/ghost_pairs", e.ghost_pairs);
    write_list(f, "/engine/walls", e.walls);
    f.write("/engine/ghost_keys", e.ghost_keys);
    f.write("/engine/x0", e.x0);
    f.write("/engine/y0", e.y0);
    f.write("/engine/z0", e.z0);
    write_pod(f, "/engine/stats", &e.stats, 1);
    write_pod(f, "/engine/loads", e.loads.data(), e.loads.size());
    for (const auto& [k, v] : c.schedule) f.write("/schedule/" + k, v);
    for (const auto& [k, v] : c.loop) f.write("/loop/" + k, std::vector<double>{v});
    // monitor rows: time ke torque bed overlap coordination | K torques | 3K forces
    const size_t m = c.monitor.size(), K = m ? c.monitor[0].wall_torque.size() : 0;
    std::vector<double> rows;
    rows.reserve(m * (6 + 4 * K));
    for (const auto& r : c.monitor) {
      for (double v :
           {r.time, r.kinetic_energy, r.vane_torque, r.bed_height, r.max_overlap, r.coordination})
        rows.push_back(v);
      rows.insert(rows.end(), r.wall_torque.begin(), r.wall_torque.end());
      rows.insert(rows.end(), r.wall_force.begin(), r.wall_force.end());
    }
    f.write("/monitor/rows", rows);
    f.set_attr("/monitor/rows", "rows", static_cast<int64_t>(m));
    f.set_attr("/monitor/rows", "walls", static_cast<int64_t>(K));
    f.close();  // a failed write (full disk) throws here, before the rename
  } catch (...) {
    std::remove(tmp.c_str());  // the previous checkpoint stays as it was
    signals::untrack(tmp);
    throw;
  }
  signals::untrack(tmp);
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw Error("cannot rename " + tmp + " to " + path + ": " + std::strerror(errno));
}

namespace {
Checkpoint read_fields(const h5::File& f);
}

long checkpoint_steps(const std::string& path) {
  if (!std::ifstream(path).good()) return -1;
  try {
    return static_cast<long>(h5::File::open(path).read<int64_t>(kStepsPath, {1})[0]);
  } catch (const std::exception&) { return -1; }
}

Checkpoint read_checkpoint(const std::string& path, const std::string& advice) {
  std::string stored;
  Checkpoint c;
  try {
    h5::File f = h5::File::open(path);
    require_schema(f, kCheckpointSchema);
    if (!f.has_attr("/", "checksum"))
      throw Error(path +
                  ": checkpoint without a checksum (written by an older simulate); remove it and "
                  "start afresh");
    stored = f.attr_string("/", "checksum");
    c = read_fields(f);
  } catch (const Error& e) {
    const std::string m = e.what();
    if (m.find("schema") != std::string::npos || m.find("checksum") != std::string::npos ||
        m.find("cannot open (missing") != std::string::npos)
      throw;
    throw Error("checkpoint " + path + " is truncated or corrupt, it cannot be read (" + m + "); " +
                advice);
  }
  if (hex(checksum(c)) != stored)
    throw Error("checkpoint " + path +
                ": checksum mismatch, its contents were altered (bit flip, partial copy or "
                "edit); " +
                advice);
  return c;
}

namespace {
Checkpoint read_fields(const h5::File& f) {
  Checkpoint c;
  c.scene = f.attr_string("/", "scene");
  c.fingerprint = f.attr_string("/", "fingerprint");
  c.dt = f.attr_double("/", "dt");
  c.segments = f.attr_int("/", "segments");
  c.wall_seconds = f.attr_double("/", "wall_seconds");
  EngineState& e = c.engine;
  const auto sc = f.read<double>("/engine/scalars", {4});
  e.time = sc[0];
  e.t_build = sc[1];
  e.max_disp2 = sc[2];
  e.rho_max_build = sc[3];
  e.steps = f.read<int64_t>(kStepsPath, {1})[0];
  e.particles.id = f.read<uint64_t>("/engine/particles/id");
  const size_t n = e.particles.id.size();
  for (const auto& col : kColumns) {
    const std::string d = std::string("/engine/particles/") + col.name;
    e.particles.*col.v = f.read<double>(d, {n});
  }
  e.particles.n_real = n;
  e.pairs = read_list(f, "/engine/pairs");
  e.ghost_pairs = read_list(f, "/engine/ghost_pairs");
  e.walls = read_list(f, "/engine/walls");
  e.ghost_keys = f.read<uint64_t>("/engine/ghost_keys");
  e.x0 = f.read<double>("/engine/x0", {n});
  e.y0 = f.read<double>("/engine/y0", {n});
  e.z0 = f.read<double>("/engine/z0", {n});
  const auto st = read_pod<StepStats>(f, "/engine/stats");
  if (st.size() != 1) f.fail("/engine/stats", "record size differs (checkpoint of another build?)");
  e.stats = st[0];
  e.loads = read_pod<WallLoad>(f, "/engine/loads");
  if (f.exists("/schedule"))
    for (const auto& k : f.children("/schedule")) c.schedule[k] = f.read<double>("/schedule/" + k);
  if (f.exists("/loop"))
    for (const auto& k : f.children("/loop")) c.loop[k] = f.read<double>("/loop/" + k, {1})[0];
  const size_t m = static_cast<size_t>(f.attr_int("/monitor/rows", "rows"));
  const size_t K = static_cast<size_t>(f.attr_int("/monitor/rows", "walls"));
  const auto rows = f.read<double>("/monitor/rows", {m * (6 + 4 * K)});
  size_t k = 0;
  for (size_t r = 0; r < m; ++r) {
    MonitorRow row;
    row.time = rows[k++];
    row.kinetic_energy = rows[k++];
    row.vane_torque = rows[k++];
    row.bed_height = rows[k++];
    row.max_overlap = rows[k++];
    row.coordination = rows[k++];
    row.wall_torque.assign(rows.begin() + k, rows.begin() + k + K);
    k += K;
    row.wall_force.assign(rows.begin() + k, rows.begin() + k + 3 * K);
    k += 3 * K;
    c.monitor.push_back(std::move(row));
  }
  c.engine_version = f.attr_string("/", "engine_version");
  c.variant = f.attr_string("/", "variant");
  c.contact_law = f.attr_string("/", "contact_law");
  c.n_particles = f.attr_int("/", "n_particles");
  c.init_particles = f.attr_int("/", "init_particles");
  const auto ns = f.attr_int("/segments/checksum", "count");
  c.segment_sums = f.read<uint64_t>("/segments/checksum");
  if (ns < 0 || static_cast<size_t>(ns) > c.segment_sums.size())
    f.fail("/segments/checksum", "count out of range");
  c.segment_sums.resize(static_cast<size_t>(ns));
  if (f.has_attr("/", "ranks")) {
    c.ranks = f.attr_int("/", "ranks");
    c.generation = f.attr_int("/", "generation");
    const auto nd = f.attr_int("/domains/checksum", "count");
    c.domain_sums = f.read<uint64_t>("/domains/checksum");
    if (c.ranks < 1 || nd < 0 || static_cast<size_t>(nd) > c.domain_sums.size())
      f.fail("/domains/checksum", "count out of range");
    c.domain_sums.resize(static_cast<size_t>(nd));
  }
  return c;
}
}  // namespace

// --- segments -------------------------------------------------------------------------------

SegmentWriter::SegmentWriter(const std::string& final_path, size_t n)
    : final_(final_path), tmp_(final_path + ".tmp"), sum_(Hasher().h), n_(n) {
  signals::track(tmp_);
  f_ = new h5::File(h5::File::create(tmp_));
  f_->create_dataset<double>(L::time, {0}, true, 1024);
  for (const char* d : {L::position, L::velocity, L::angular_velocity})
    f_->create_dataset<double>(d, {0, n_, 3}, true, 1);
  f_->create_dataset<int64_t>(L::contact_i, {0}, true, 65536);
  f_->create_dataset<int64_t>(L::contact_j, {0}, true, 65536);
  for (const char* d : {L::contact_force, L::contact_branch, L::contact_point})
    f_->create_dataset<double>(d, {0, 3}, true, 16384);
}

SegmentWriter::~SegmentWriter() {
  if (f_) {
    delete f_;
    std::remove(tmp_.c_str());
  }
  signals::untrack(tmp_);
}

void SegmentWriter::snapshot(const Engine& e) {
  if (e.particles().n_real != n_) throw Error("internal: segment of another particle count");
  Hasher H;
  H.h = sum_;
  const double t = e.time();
  H.pod(t);
  f_->write_rows(L::time, nsnap_, 1, &t);
  for_each_state_array(e, [&](int q, const double* b) {
    H.size(3 * n_);
    H.bytes(b, 3 * n_ * sizeof(double));
    f_->write_rows(kStateSets[q], nsnap_, 1, b);
  });
  const ContactSpans c = e.contacts();
  hash_contacts(H, c);
  sum_ = H.h;
  contacts(c);
}

void SegmentWriter::contacts(const ContactSpans& c) {
  write_contacts(*f_, ncont_, c);
  ncont_ += count(c);
  offsets_.push_back(ncont_);
  ++nsnap_;
}

void SegmentWriter::seal() {
  f_->write(L::contact_offset, offsets_);
  f_->close();  // a failed write (full disk) throws here, before the rename
  delete f_;
  f_ = nullptr;
  if (std::rename(tmp_.c_str(), final_.c_str()) != 0)
    throw Error("cannot rename " + tmp_ + " to " + final_ + ": " + std::strerror(errno));
}

namespace {
// Every snapshot of a segment file, in order, read as the writer wrote it (the checksum of a
// resume and the final assembly of the samples file read segments the same way).
template <class Fn>
size_t for_each_segment_snapshot(const std::string& seg_path, size_t n, Fn&& fn) {
  h5::File f = h5::File::open(seg_path);
  const auto t = f.read<double>(L::time);
  const auto off = f.read<uint64_t>(L::contact_offset, {t.size() + 1});
  for (size_t s = 0; s < t.size(); ++s) {
    SnapshotData d;
    d.time = t[s];
    d.pos = f.read_rows<double>(L::position, s, 1);
    d.vel = f.read_rows<double>(L::velocity, s, 1);
    d.ang = f.read_rows<double>(L::angular_velocity, s, 1);
    if (d.pos.size() != 3 * n) f.fail(L::position, "segment of another particle count");
    if (off[s + 1] < off[s]) f.fail(L::contact_offset, "offsets decrease");
    const hsize_t a = off[s], nc = off[s + 1] - off[s];
    const auto ci = f.read_rows<int64_t>(L::contact_i, a, nc);
    const auto cj = f.read_rows<int64_t>(L::contact_j, a, nc);
    const auto cf = f.read_rows<double>(L::contact_force, a, nc);
    const auto cb = f.read_rows<double>(L::contact_branch, a, nc);
    const auto cp = f.read_rows<double>(L::contact_point, a, nc);
    std::vector<ContactRecord> rec(nc);
    for (size_t k = 0; k < nc; ++k) {
      rec[k].i = static_cast<int32_t>(ci[k]);
      rec[k].j = static_cast<int32_t>(cj[k]);
      for (int q = 0; q < 3; ++q) {
        rec[k].f[q] = cf[3 * k + q];
        rec[k].branch[q] = cb[3 * k + q];
        rec[k].point[q] = cp[3 * k + q];
      }
    }
    fn(d, ContactSpans{{rec.data(), rec.size()}});
  }
  return t.size();
}
}  // namespace

uint64_t segment_checksum(const std::string& seg_path, size_t n) {
  Hasher H;
  for_each_segment_snapshot(
      seg_path, n, [&](const SnapshotData& d, const ContactSpans& c) { hash_snapshot(H, d, c); });
  return H.h;
}

long append_segment(SampleWriter& w, const std::string& seg_path, size_t n) {
  return static_cast<long>(for_each_segment_snapshot(
      seg_path, n, [&](const SnapshotData& d, const ContactSpans& c) { w.append(d, c); }));
}

}  // namespace vc::sim
