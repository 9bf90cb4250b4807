#include "simulate/run/io.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <sstream>

#include "error.hpp"
#include "layout.hpp"
#include "provenance.hpp"

namespace vc::sim {

namespace L = vc::layout::samples;

InitState read_table(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error("cannot open particle table " + path);
  InitState s;
  std::string line;
  long lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ls(line);
    std::vector<double> v;
    std::string tok;
    while (ls >> tok) {
      char* end = nullptr;
      const double d = std::strtod(tok.c_str(), &end);
      if (end == tok.c_str() || *end != '\0')
        throw Error(path + ":" + std::to_string(lineno) + ": not a number: '" + tok + "'");
      v.push_back(d);
    }
    if (v.empty()) continue;
    if (v.size() != 10)
      throw Error(path + ":" + std::to_string(lineno) +
                  ": expected 10 columns (x y z vx vy vz wx wy wz radius), got " +
                  std::to_string(v.size()));
    for (double d : v)
      if (!std::isfinite(d))
        throw Error(path + ":" + std::to_string(lineno) + ": non-finite value");
    if (!(v[9] > 0)) throw Error(path + ":" + std::to_string(lineno) + ": radius must be > 0");
    s.x.push_back(v[0]);
    s.y.push_back(v[1]);
    s.z.push_back(v[2]);
    s.vx.push_back(v[3]);
    s.vy.push_back(v[4]);
    s.vz.push_back(v[5]);
    s.wx.push_back(v[6]);
    s.wy.push_back(v[7]);
    s.wz.push_back(v[8]);
    s.radius.push_back(v[9]);
  }
  if (s.size() == 0) throw Error("particle table " + path + " holds no particles");
  return s;
}

InitState read_samples(const std::string& path) {
  h5::File f = h5::File::open(path);
  require_schema(f, L::schema);
  InitState s;
  s.radius = f.read<double>(L::radius);
  const size_t n = s.radius.size();
  if (n == 0) f.fail(L::radius, "no particles");
  const auto sh = f.shape(L::position);
  if (sh.size() != 3 || sh[1] != n || sh[2] != 3) f.fail(L::position, "unexpected shape");
  if (sh[0] == 0) f.fail(L::position, "no snapshots");
  const hsize_t last = sh[0] - 1;
  auto pos = f.read_rows<double>(L::position, last, 1);
  auto vel = f.read_rows<double>(L::velocity, last, 1);
  auto ang = f.read_rows<double>(L::angular_velocity, last, 1);
  if (vel.size() != 3 * n) f.fail(L::velocity, "unexpected shape");
  if (ang.size() != 3 * n) f.fail(L::angular_velocity, "unexpected shape");
  for (size_t i = 0; i < n; ++i) {
    s.x.push_back(pos[3 * i]);
    s.y.push_back(pos[3 * i + 1]);
    s.z.push_back(pos[3 * i + 2]);
    s.vx.push_back(vel[3 * i]);
    s.vy.push_back(vel[3 * i + 1]);
    s.vz.push_back(vel[3 * i + 2]);
    s.wx.push_back(ang[3 * i]);
    s.wy.push_back(ang[3 * i + 1]);
    s.wz.push_back(ang[3 * i + 2]);
    for (double d :
         {pos[3 * i], pos[3 * i + 1], pos[3 * i + 2], vel[3 * i], ang[3 * i], s.radius[i]})
      if (!std::isfinite(d)) f.fail(L::position, "non-finite value");
    if (!(s.radius[i] > 0)) f.fail(L::radius, "radius must be > 0");
  }
  if (f.exists(L::id)) {
    s.id = f.read<uint64_t>(L::id);
    if (s.id.size() != n) f.fail(L::id, "one id per particle expected");
  }
  if (f.has_attr("/", "scene")) s.scene_toml = f.attr_string("/", "scene");
  if (f.has_attr("/", L::attr_speed)) s.speed = f.attr_double("/", L::attr_speed);
  if (f.has_attr("/", L::attr_omega)) {
    const auto t = f.read_rows<double>(L::time, last, 1);
    s.vane_angle = f.attr_double("/", L::attr_omega) * t.at(0);
    if (!std::isfinite(s.vane_angle)) f.fail(L::time, "non-finite time or omega");
  }
  if (f.has_attr("/", L::attr_shear_velocity)) {
    const auto t = f.read_rows<double>(L::time, last, 1);
    s.shear_offset = f.attr_double("/", L::attr_shear_velocity) * t.at(0);
    if (!std::isfinite(s.shear_offset)) f.fail(L::time, "non-finite time or shear_velocity");
  }
  if (f.has_attr("/", L::attr_fixed_particles)) {
    const double k = f.attr_double("/", L::attr_fixed_particles);
    if (!(k >= 0 && k <= double(n) && k == std::floor(k)))
      f.fail("/", "attribute 'fixed_particles' must be a count of the file's particles");
    s.fixed_count = static_cast<size_t>(k);
  }
  return s;
}

InitState read_init(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot open init file " + path);
  char sig[8] = {0};
  in.read(sig, 8);
  static const char hdf5_sig[8] = {'\x89', 'H', 'D', 'F', '\r', '\n', '\x1a', '\n'};
  if (in.gcount() == 8 && std::memcmp(sig, hdf5_sig, 8) == 0) return read_samples(path);
  const auto dot = path.rfind('.');
  if (dot != std::string::npos && (path.substr(dot) == ".h5" || path.substr(dot) == ".hdf5"))
    throw Error("init file " + path + " is not an HDF5 file (corrupt?)");
  return read_table(path);
}

double bed_height(const Particles& p) {
  const size_t n = p.n_real;
  if (n == 0) return 0;
  std::vector<double> top(n);
  for (size_t i = 0; i < n; ++i) top[i] = p.z[i] + p.radius[i];
  const size_t k = std::min(n - 1, static_cast<size_t>(0.99 * (n - 1) + 0.5));
  std::nth_element(top.begin(), top.begin() + k, top.end());
  return top[k];
}

MonitorRow monitor_row(const Engine& e) {
  MonitorRow m;
  m.time = e.time();
  m.kinetic_energy = e.kinetic_energy();
  m.vane_torque = 0;
  const auto& w = e.walls();
  const auto& ld = e.wall_loads();
  for (size_t k = 0; k < w.size(); ++k) {
    if (w[k].vane) m.vane_torque += ld[k].torque_z;
    m.wall_torque.push_back(ld[k].torque_z);
    for (int c = 0; c < 3; ++c) m.wall_force.push_back(ld[k].f[c]);
  }
  m.bed_height = bed_height(e.particles());
  m.max_overlap = e.stats().max_overlap;
  // a real pair gives each partner one contact; a seam pair is seen once from each side
  m.coordination = (2.0 * e.stats().pair_contacts + e.stats().ghost_contacts) /
                   std::max<size_t>(1, e.particles().n_real);
  return m;
}

std::string snapshot_view(long s, const std::string& set) {
  return std::string(L::snapshot_views) + "/" + std::to_string(s) + "/" +
         set.substr(set.rfind('/') + 1);
}

void write_sample_attrs(h5::File& f, const SampleAttrs& a) {
  f.set_attr("/", L::attr_speed, a.speed);
  f.set_attr("/", L::attr_omega, a.omega);
  f.set_attr("/", L::attr_d_mean, a.d_mean);
  f.set_attr("/", L::attr_rho_p, a.rho_p);
  f.set_attr("/", L::attr_gravity, a.gravity);
  f.set_attr("/", L::attr_Ri, a.Ri);
  f.set_attr("/", L::attr_Ro, a.Ro);
  f.set_attr("/", L::attr_wedge_angle, a.wedge_angle);
  f.set_attr("/", L::attr_blades, a.blades);
  f.set_attr("/", L::attr_dt, a.dt);
  f.set_attr("/", "kind", a.kind);
  if (a.kind == "shear") f.set_attr("/", L::attr_shear_velocity, a.shear_velocity);
  if (a.kind == "chute") f.set_attr("/", L::attr_fixed_particles, a.fixed_particles);
}

SampleWriter::SampleWriter(const std::string& path, const std::string& scene_toml, const Engine& e,
                           const SampleAttrs& a)
    : f_(h5::File::create(path)) {
  const Particles& p = e.particles();
  n_ = p.n_real;
  nwalls_ = e.walls().size();
  write_provenance(f_, L::schema, "simulate", scene_toml);
  write_sample_attrs(f_, a);
  f_.set_attr("/", "variant", e.variant());
  std::vector<double> r(n_);
  std::vector<uint64_t> id(n_);
  for (size_t i = 0; i < n_; ++i) {
    if (p.id[i] >= n_) throw Error("internal: particle ids are not 0..N-1");
    r[p.id[i]] = p.radius[i];
    id[p.id[i]] = p.id[i];
  }
  f_.write(L::radius, r);
  f_.write(L::id, id);
  std::vector<std::string> names;
  for (const auto& w : e.walls()) names.push_back(w.name);
  f_.write_strings(L::wall_name, names);
  f_.create_dataset<double>(L::time, {0}, true, 1024);
  for (const char* d : {L::position, L::velocity, L::angular_velocity})
    f_.create_dataset<double>(d, {0, n_, 3}, true, 1);
  f_.create_dataset<int64_t>(L::contact_i, {0}, true, 65536);
  f_.create_dataset<int64_t>(L::contact_j, {0}, true, 65536);
  for (const char* d : {L::contact_force, L::contact_branch, L::contact_point})
    f_.create_dataset<double>(d, {0, 3}, true, 16384);
}

const char* const kStateSets[3] = {L::position, L::velocity, L::angular_velocity};

void for_each_state_array(const Engine& e, const std::function<void(int, const double*)>& fn) {
  const Particles& p = e.particles();
  if (!e.state_finite()) throw Error("internal: refusing to write a non-finite state");
  const size_t n = p.n_real;
  const std::vector<double>* cols[3][3] = {
      {&p.x, &p.y, &p.z}, {&p.vx, &p.vy, &p.vz}, {&p.wx, &p.wy, &p.wz}};
  std::vector<double> buf(3 * n);
  for (int q = 0; q < 3; ++q) {
    const double *cx = cols[q][0]->data(), *cy = cols[q][1]->data(), *cz = cols[q][2]->data();
    for (size_t i = 0; i < n; ++i) {
      const size_t r = p.id[i];
      buf[3 * r] = cx[i];
      buf[3 * r + 1] = cy[i];
      buf[3 * r + 2] = cz[i];
    }
    fn(q, buf.data());
  }
}

void write_contacts(h5::File& f, uint64_t first, const ContactSpans& c) {
  constexpr size_t kChunk = 8192;  // rows per write: 720 kB of buffers
  std::vector<int64_t> ci, cj;
  std::vector<double> cf, cb, cp;
  auto flush = [&] {
    const size_t n = ci.size();
    f.write_rows(L::contact_i, first, n, ci.data());
    f.write_rows(L::contact_j, first, n, cj.data());
    f.write_rows(L::contact_force, first, n, cf.data());
    f.write_rows(L::contact_branch, first, n, cb.data());
    f.write_rows(L::contact_point, first, n, cp.data());
    first += n;
    ci.clear();
    cj.clear();
    cf.clear();
    cb.clear();
    cp.clear();
  };
  c.each([&](const ContactRecord* p, size_t n) {
    for (size_t k = 0; k < n; ++k) {
      const ContactRecord& r = p[k];
      ci.push_back(r.i);
      cj.push_back(r.j);
      cf.insert(cf.end(), r.f, r.f + 3);
      cb.insert(cb.end(), r.branch, r.branch + 3);
      cp.insert(cp.end(), r.point, r.point + 3);
      if (ci.size() == kChunk) flush();
    }
  });
  flush();  // (also extends the datasets when there are no contacts)
}

void SampleWriter::snapshot(const Engine& e) {
  if (e.particles().n_real != n_) throw Error("internal: snapshot of another particle count");
  const double t = e.time();
  f_.write_rows(L::time, nsnap_, 1, &t);
  for_each_state_array(e,
                       [&](int q, const double* b) { f_.write_rows(kStateSets[q], nsnap_, 1, b); });
  contacts(e.contacts());
}

void SampleWriter::append(const SnapshotData& s, const ContactSpans& c) {
  if (s.pos.size() != 3 * n_ || s.vel.size() != 3 * n_ || s.ang.size() != 3 * n_)
    throw Error("internal: snapshot of another particle count");
  f_.write_rows(L::time, nsnap_, 1, &s.time);
  f_.write_rows(L::position, nsnap_, 1, s.pos.data());
  f_.write_rows(L::velocity, nsnap_, 1, s.vel.data());
  f_.write_rows(L::angular_velocity, nsnap_, 1, s.ang.data());
  contacts(c);
}

void SampleWriter::contacts(const ContactSpans& c) {
  write_contacts(f_, ncontacts_, c);
  ncontacts_ += count(c);
  offsets_.push_back(ncontacts_);
  ++nsnap_;
}

void SampleWriter::finish(double bed, const std::vector<std::pair<std::string, double>>& extra) {
  f_.write(L::contact_offset, offsets_);
  const size_t m = mon_.size();
  std::vector<double> t(m), ke(m), vt(m), bh(m), mo(m), co(m), wt(m * nwalls_), wf(3 * m * nwalls_);
  for (size_t k = 0; k < m; ++k) {
    t[k] = mon_[k].time;
    ke[k] = mon_[k].kinetic_energy;
    vt[k] = mon_[k].vane_torque;
    bh[k] = mon_[k].bed_height;
    mo[k] = mon_[k].max_overlap;
    co[k] = mon_[k].coordination;
    for (size_t w = 0; w < nwalls_; ++w) {
      wt[k * nwalls_ + w] = mon_[k].wall_torque[w];
      for (int c = 0; c < 3; ++c) wf[(k * nwalls_ + w) * 3 + c] = mon_[k].wall_force[3 * w + c];
    }
  }
  f_.write(L::monitor_time, t);
  f_.write(L::monitor_kinetic_energy, ke);
  f_.write(L::monitor_vane_torque, vt);
  f_.write(L::monitor_bed_height, bh);
  f_.write(L::monitor_max_overlap, mo);
  f_.write(L::monitor_coordination, co);
  f_.write(L::monitor_wall_torque, wt, {m, nwalls_});
  f_.write(L::monitor_wall_force, wf, {m, nwalls_, 3});
  f_.set_attr("/", L::attr_bed_height, bed);
  for (const auto& [k, v] : extra) f_.set_attr("/", k, v);
  for (long s = 0; s < nsnap_; ++s)
    for (const char* set : {L::position, L::velocity, L::angular_velocity})
      f_.write_view(snapshot_view(s, set), set, static_cast<hsize_t>(s));
  f_.close();  // a failed write (full disk) throws here, before the caller renames the file
}

}  // namespace vc::sim
