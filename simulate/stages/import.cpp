#include "simulate/stages/import.hpp"

#include <glob.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <numeric>
#include <set>
#include <sstream>

#include "atomic.hpp"
#include "error.hpp"
#include "format.hpp"
#include "h5.hpp"
#include "layout.hpp"
#include "provenance.hpp"
#include "simulate/cell/cell.hpp"
#include "simulate/cell/scene_engine.hpp"
#include "simulate/contact/scene_law.hpp"
#include "simulate/run/io.hpp"

namespace vc::sim {

namespace L = vc::layout::samples;

namespace {

// --- text input: plain or gzipped (zlib reads both) -----------------------------------------

class LineReader {
 public:
  explicit LineReader(const std::string& path) : path_(path) {
    gz_ = gzopen(path.c_str(), "rb");
    if (!gz_) throw Error(path + ": cannot open (missing or unreadable)");
    gzbuffer(gz_, 1 << 17);
  }
  ~LineReader() {
    if (gz_) gzclose(gz_);
  }
  LineReader(const LineReader&) = delete;
  LineReader& operator=(const LineReader&) = delete;
  /// Next line without its newline; false at the end of the file.
  bool next(std::string& line) {
    line.clear();
    char buf[8192];
    while (gzgets(gz_, buf, sizeof buf)) {
      line += buf;
      if (!line.empty() && line.back() == '\n') {
        line.pop_back();
        if (!line.empty() && line.back() == '\r') line.pop_back();
        ++lineno_;
        return true;
      }
    }
    int err = 0;
    gzerror(gz_, &err);
    if (err != Z_OK && err != Z_STREAM_END) fail("read error (corrupt gzip?)");
    if (line.empty()) return false;
    ++lineno_;  // last line without a newline
    return true;
  }
  /// Next line; the end of the file here is a truncated file.
  std::string need(const std::string& what) {
    std::string l;
    if (!next(l)) fail("truncated file: expected " + what);
    return l;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(path_ + ":" + std::to_string(lineno_) + ": " + what);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  gzFile gz_ = nullptr;
  long lineno_ = 0;
};

std::vector<std::string> words(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> w;
  for (std::string t; in >> t;) w.push_back(t);
  return w;
}

bool starts_with(const std::string& s, const std::string& head) {
  return s.compare(0, head.size(), head) == 0;
}

double number(LineReader& in, const std::string& tok) {
  char* end = nullptr;
  const double v = std::strtod(tok.c_str(), &end);
  if (end == tok.c_str() || *end != '\0') in.fail("not a number: '" + tok + "'");
  if (!std::isfinite(v)) in.fail("non-finite value '" + tok + "'");
  return v;
}

long integer(LineReader& in, const std::string& tok, const std::string& what) {
  char* end = nullptr;
  const long v = std::strtol(tok.c_str(), &end, 10);
  if (end == tok.c_str() || *end != '\0')
    in.fail("expected an integer " + what + ", got '" + tok + "'");
  return v;
}

/// Files matching a glob pattern (a plain name matches itself), or an error naming it.
std::vector<std::string> expand(const std::string& pattern, const std::string& what) {
  glob_t g{};
  const int rc = glob(pattern.c_str(), 0, nullptr, &g);
  std::vector<std::string> files;
  if (rc == 0)
    for (size_t k = 0; k < g.gl_pathc; ++k) files.emplace_back(g.gl_pathv[k]);
  globfree(&g);
  if (files.empty()) throw Error(pattern + ": no " + what + " file matches");
  return files;
}

// Common header of a dump snapshot: TIMESTEP, NUMBER OF ATOMS|ENTRIES, BOX BOUNDS.
struct Header {
  long timestep = 0;
  long count = 0;
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  bool periodic[3] = {false, false, false};
  std::vector<std::string> columns;
};

// Reads one snapshot header; false at a clean end of file. `kind` is "ATOMS" or "ENTRIES".
bool read_header(LineReader& in, Header& h, const std::string& kind) {
  std::string l;
  do {
    if (!in.next(l)) return false;
  } while (words(l).empty());
  if (!starts_with(l, "ITEM: TIMESTEP")) {
    if (starts_with(l, "ITEM:")) in.fail("expected 'ITEM: TIMESTEP', got '" + l + "'");
    in.fail("not a LAMMPS/LIGGGHTS text dump (expected 'ITEM: TIMESTEP')");
  }
  {
    const auto w = words(in.need("the timestep"));
    if (w.size() != 1) in.fail("expected one timestep");
    h.timestep = integer(in, w[0], "timestep");
  }
  l = in.need("ITEM: NUMBER OF ...");
  const std::string want = kind == "ATOMS" ? "ITEM: NUMBER OF ATOMS" : "ITEM: NUMBER OF ENTRIES";
  if (!starts_with(l, want)) {
    if (kind == "ATOMS" && starts_with(l, "ITEM: NUMBER OF ENTRIES"))
      in.fail(
          "this is a local dump (dump local, e.g. of contacts); --dump expects a dump custom of "
          "the particles");
    if (kind == "ENTRIES" && starts_with(l, "ITEM: NUMBER OF ATOMS"))
      in.fail(
          "this is a particle dump (dump custom); --contacts expects a dump local of "
          "pair/gran/local or pair/local");
    in.fail("expected '" + want + "', got '" + l + "'");
  }
  {
    const auto w = words(in.need("the count"));
    if (w.size() != 1) in.fail("expected one count");
    h.count = integer(in, w[0], "count");
    if (h.count < 0) in.fail("negative count");
  }
  l = in.need("ITEM: BOX BOUNDS");
  if (!starts_with(l, "ITEM: BOX BOUNDS")) in.fail("expected 'ITEM: BOX BOUNDS', got '" + l + "'");
  const auto bw = words(l.substr(16));
  for (const auto& t : bw)
    if (t == "xy" || t == "xz" || t == "yz")
      in.fail("triclinic box (tilt factors xy xz yz): only orthogonal boxes can be imported");
  for (int c = 0; c < 3 && c < static_cast<int>(bw.size()); ++c) h.periodic[c] = bw[c] == "pp";
  for (int c = 0; c < 3; ++c) {
    const auto w = words(in.need("box bounds"));
    if (w.size() == 3)
      in.fail(
          "triclinic box (a tilt factor on the bounds line): only orthogonal boxes can be "
          "imported");
    if (w.size() != 2) in.fail("expected 'lo hi' box bounds");
    h.lo[c] = number(in, w[0]);
    h.hi[c] = number(in, w[1]);
    if (!(h.hi[c] > h.lo[c])) in.fail("box bounds hi <= lo");
  }
  l = in.need("ITEM: " + kind);
  if (!starts_with(l, "ITEM: " + kind)) {
    if (kind == "ATOMS" && starts_with(l, "ITEM: ENTRIES"))
      in.fail("this is a local dump (dump local); --dump expects a dump custom of the particles");
    in.fail("expected 'ITEM: " + kind + " ...', got '" + l + "'");
  }
  h.columns = words(l.substr(6 + kind.size()));
  return true;
}

// --- particle dumps ---------------------------------------------------------------------------

// Per-atom attributes a dump may carry that the samples do not need (ignored). Any other
// column is refused: a typo or a compute whose meaning the importer cannot know.
const std::set<std::string>& ignorable_columns() {
  static const std::set<std::string> s = {
      "type", "mol",     "proc",    "procp1",  "element", "mass", "density", "q",
      "ix",   "iy",      "iz",      "fx",      "fy",      "fz",   "tqx",     "tqy",
      "tqz",  "angmomx", "angmomy", "angmomz", "xs",      "ys",   "zs"};
  return s;
}

struct AtomColumns {
  int id = -1, x[3] = {-1, -1, -1}, v[3] = {-1, -1, -1}, w[3] = {-1, -1, -1}, radius = -1,
      diameter = -1;
  bool scaled = false;  // positions as xs ys zs (fractions of the box)
};

AtomColumns atom_columns(LineReader& in, const std::vector<std::string>& cols) {
  AtomColumns c;
  std::set<std::string> seen;
  bool has_x = false;
  for (const auto& n : cols) has_x |= n == "x" || n == "xu";
  for (size_t k = 0; k < cols.size(); ++k) {
    const std::string& n = cols[k];
    if (!seen.insert(n).second) in.fail("column '" + n + "' appears twice");
    const int i = static_cast<int>(k);
    if (n == "id")
      c.id = i;
    else if (n == "x" || n == "xu")
      c.x[0] = i;
    else if (n == "y" || n == "yu")
      c.x[1] = i;
    else if (n == "z" || n == "zu")
      c.x[2] = i;
    else if (!has_x && (n == "xs" || n == "ys" || n == "zs")) {
      c.x[n[0] - 'x'] = i;
      c.scaled = true;
    } else if (n == "vx")
      c.v[0] = i;
    else if (n == "vy")
      c.v[1] = i;
    else if (n == "vz")
      c.v[2] = i;
    else if (n == "omegax")
      c.w[0] = i;
    else if (n == "omegay")
      c.w[1] = i;
    else if (n == "omegaz")
      c.w[2] = i;
    else if (n == "radius")
      c.radius = i;
    else if (n == "diameter")
      c.diameter = i;
    else if (!ignorable_columns().count(n))
      in.fail("unknown column '" + n +
              "' (the importer reads id x y z vx vy vz omegax omegay omegaz radius|diameter)");
  }
  std::vector<std::string> missing;
  if (c.id < 0) missing.push_back("id");
  for (int d = 0; d < 3; ++d) {
    if (c.x[d] < 0) missing.push_back(std::string(1, char('x' + d)));
    if (c.v[d] < 0) missing.push_back(std::string("v") + char('x' + d));
    if (c.w[d] < 0) missing.push_back(std::string("omega") + char('x' + d));
  }
  if (c.radius < 0 && c.diameter < 0) missing.push_back("radius");
  if (!missing.empty()) {
    std::string m;
    for (const auto& s : missing) m += (m.empty() ? "" : " ") + s;
    const bool atom_style = c.v[0] < 0 && c.v[1] < 0 && c.v[2] < 0;
    in.fail("missing column(s) " + m +
            (atom_style ? " (a 'dump atom' or a dump without velocities; write 'dump custom ... id "
                          "x y z vx vy vz omegax omegay omegaz radius')"
                        : ""));
  }
  return c;
}

void read_particle_file(const std::string& path, std::vector<DumpSnapshot>& out) {
  LineReader in(path);
  Header h;
  bool any = false;
  while (read_header(in, h, "ATOMS")) {
    any = true;
    const AtomColumns c = atom_columns(in, h.columns);
    const size_t n = static_cast<size_t>(h.count), nc = h.columns.size();
    std::vector<std::vector<double>> rows(n, std::vector<double>(nc));
    for (size_t r = 0; r < n; ++r) {
      const auto w = words(in.need("atom " + std::to_string(r + 1) + " of " + std::to_string(n) +
                                   " of timestep " + std::to_string(h.timestep)));
      if (w.size() != nc)
        in.fail("expected " + std::to_string(nc) + " values (the ITEM: ATOMS columns), got " +
                std::to_string(w.size()) + (w.size() < nc ? " (truncated?)" : ""));
      for (size_t k = 0; k < nc; ++k) rows[r][k] = number(in, w[k]);
    }
    std::vector<size_t> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(),
              [&](size_t a, size_t b) { return rows[a][c.id] < rows[b][c.id]; });
    DumpSnapshot s;
    s.timestep = h.timestep;
    for (int d = 0; d < 3; ++d) {
      s.lo[d] = h.lo[d];
      s.hi[d] = h.hi[d];
      s.periodic[d] = h.periodic[d];
    }
    for (size_t r : order) {
      const auto& v = rows[r];
      const double idv = v[c.id];
      if (idv != std::floor(idv) || idv < 0)
        in.fail("particle id " + fmt("%g", idv) + " is not a non-negative integer");
      if (!s.id.empty() && static_cast<int64_t>(idv) == s.id.back())
        in.fail("particle id " + fmt("%.0f", idv) + " appears twice in timestep " +
                std::to_string(h.timestep));
      s.id.push_back(static_cast<int64_t>(idv));
      for (int d = 0; d < 3; ++d) {
        double x = v[c.x[d]];
        if (c.scaled) x = h.lo[d] + x * (h.hi[d] - h.lo[d]);
        s.pos.push_back(x);
      }
      for (int d = 0; d < 3; ++d) s.vel.push_back(v[c.v[d]]);
      for (int d = 0; d < 3; ++d) s.ang.push_back(v[c.w[d]]);
      const double rad = c.radius >= 0 ? v[c.radius] : 0.5 * v[c.diameter];
      if (!(rad > 0)) in.fail("particle id " + fmt("%.0f", idv) + ": radius must be > 0");
      s.radius.push_back(rad);
    }
    out.push_back(std::move(s));
  }
  if (!any) in.fail("empty file (no ITEM: TIMESTEP)");
}

// --- contact dumps ----------------------------------------------------------------------------

struct ContactColumns {
  int id1 = -1, id2 = -1, f[3] = {-1, -1, -1};
};

// Column names a contact dump may carry, by meaning ('-' or any other name: ignored when the
// columns are named by --contact-columns).
ContactColumns named_contact_columns(const std::vector<std::string>& names) {
  ContactColumns c;
  for (size_t k = 0; k < names.size(); ++k) {
    const std::string& n = names[k];
    const int i = static_cast<int>(k);
    if (n == "id1" || n == "patom1")
      c.id1 = i;
    else if (n == "id2" || n == "patom2")
      c.id2 = i;
    else if (n == "fx")
      c.f[0] = i;
    else if (n == "fy")
      c.f[1] = i;
    else if (n == "fz")
      c.f[2] = i;
  }
  return c;
}

bool complete(const ContactColumns& c) {
  return c.id1 >= 0 && c.id2 >= 0 && c.f[0] >= 0 && c.f[1] >= 0 && c.f[2] >= 0;
}

// Splits "c_name[k]" into name and k; false for anything else.
bool compute_column(const std::string& s, std::string& name, int& k) {
  if (!starts_with(s, "c_")) return false;
  const auto b = s.find('['), e = s.find(']');
  if (b == std::string::npos || e != s.size() - 1 || e <= b + 1) return false;
  name = s.substr(2, b - 2);
  k = std::atoi(s.substr(b + 1, e - b - 1).c_str());
  return k > 0;
}

std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> v;
  std::string cur;
  for (char ch : s) {
    if (ch == ',') {
      v.push_back(cur);
      cur.clear();
    } else if (ch != ' ')
      cur += ch;
  }
  v.push_back(cur);
  return v;
}

// The meaning of the columns of a contact dump's ITEM: ENTRIES header:
//  * named columns (dump_modify colname, or --contact-columns naming every column);
//  * LIGGGHTS `compute ID all pair/gran/local pos id force` dumped whole (12 columns
//    c_ID[1..12]: x1 y1 z1 x2 y2 z2 id1 id2 periodic fx fy fz), or `id force` (6 columns);
//  * LAMMPS `compute P all property/local patom1 patom2` and `compute F all pair/local fx fy fz`
//    dumped as c_P[1] c_P[2] c_F[1] c_F[2] c_F[3] (an `index` column may lead).
ContactColumns contact_columns(LineReader& in, const std::vector<std::string>& cols,
                               const std::string& spec) {
  if (spec != "auto") {
    const auto names = split_commas(spec);
    if (names.size() != cols.size())
      in.fail("--contact-columns names " + std::to_string(names.size()) +
              " columns, the dump has " + std::to_string(cols.size()));
    ContactColumns c = named_contact_columns(names);
    if (!complete(c)) in.fail("--contact-columns must name id1, id2, fx, fy and fz");
    return c;
  }
  ContactColumns c = named_contact_columns(cols);
  if (complete(c)) return c;
  std::vector<std::string> comp;
  std::vector<int> idx;
  const size_t first = !cols.empty() && cols[0] == "index" ? 1 : 0;
  bool all_compute = true;
  for (size_t k = first; k < cols.size() && all_compute; ++k) {
    std::string name;
    int j = 0;
    all_compute = compute_column(cols[k], name, j);
    comp.push_back(name);
    idx.push_back(j);
  }
  if (!all_compute) comp.clear();
  const size_t n = comp.size();
  auto one_compute = [&](size_t from, size_t count) {
    for (size_t k = 0; k < count; ++k)
      if (comp[from + k] != comp[from] || idx[from + k] != static_cast<int>(k + 1)) return false;
    return true;
  };
  // the columns of id1, id2 and fx (fy, fz follow) in the dumps LIGGGHTS and LAMMPS write
  auto at = [&](int id1, int id2, int fx) {
    const int o = static_cast<int>(first);
    c.id1 = o + id1;
    c.id2 = o + id2;
    for (int k = 0; k < 3; ++k) c.f[k] = o + fx + k;
    return c;
  };
  if (n == 12 && one_compute(0, 12)) return at(6, 7, 9);  // pair/gran/local 'pos id force'
  if (n == 6 && one_compute(0, 6)) return at(0, 1, 3);    // pair/gran/local 'id force'
  // property/local patom1 patom2 + pair/local fx fy fz
  if (n == 5 && one_compute(0, 2) && one_compute(2, 3) && comp[0] != comp[2]) return at(0, 1, 2);
  in.fail(
      "cannot tell the meaning of the contact dump's columns; dump the whole compute "
      "pair/gran/local "
      "'pos id force' (12 columns) or 'id force' (6), or LAMMPS property/local patom1 patom2 + "
      "pair/local fx fy fz, "
      "or name every column with --contact-columns id1,id2,fx,fy,fz,...");
}

void read_contact_file(const std::string& path, const std::string& spec,
                       std::vector<ContactSnapshot>& out) {
  LineReader in(path);
  Header h;
  bool any = false;
  while (read_header(in, h, "ENTRIES")) {
    any = true;
    const ContactColumns c = contact_columns(in, h.columns, spec);
    const size_t nc = h.columns.size();
    ContactSnapshot s;
    s.timestep = h.timestep;
    for (long r = 0; r < h.count; ++r) {
      const auto w =
          words(in.need("contact " + std::to_string(r + 1) + " of " + std::to_string(h.count) +
                        " of timestep " + std::to_string(h.timestep)));
      if (w.size() != nc)
        in.fail("expected " + std::to_string(nc) + " values (the ITEM: ENTRIES columns), got " +
                std::to_string(w.size()) + (w.size() < nc ? " (truncated?)" : ""));
      const double a = number(in, w[c.id1]), b = number(in, w[c.id2]);
      if (a != std::floor(a) || b != std::floor(b) || a < 0 || b < 0)
        in.fail("particle ids of a contact must be non-negative integers (are the columns right?)");
      s.id1.push_back(static_cast<int64_t>(a));
      s.id2.push_back(static_cast<int64_t>(b));
      for (int d = 0; d < 3; ++d) s.force.push_back(number(in, w[c.f[d]]));
    }
    out.push_back(std::move(s));
  }
  if (!any) in.fail("empty file (no ITEM: TIMESTEP)");
}

// Files in timestep order, then every snapshot strictly increasing: a timestep repeated or
// going backwards is an error naming the file.
template <class Snap, class ReadFile>
std::vector<Snap> read_all(const std::string& pattern, const std::string& what,
                           ReadFile&& read_file) {
  std::vector<std::pair<std::string, std::vector<Snap>>> files;
  for (const auto& p : expand(pattern, what)) {
    std::vector<Snap> v;
    read_file(p, v);
    for (size_t k = 1; k < v.size(); ++k)
      if (v[k].timestep <= v[k - 1].timestep)
        throw Error(p + ": timestep " + std::to_string(v[k].timestep) + " after " +
                    std::to_string(v[k - 1].timestep) + " (timesteps must increase)");
    files.emplace_back(p, std::move(v));
  }
  std::stable_sort(files.begin(), files.end(), [](const auto& a, const auto& b) {
    return a.second.front().timestep < b.second.front().timestep;
  });
  std::vector<Snap> all;
  for (auto& [p, v] : files) {
    if (!all.empty() && v.front().timestep <= all.back().timestep)
      throw Error(p + ": timestep " + std::to_string(v.front().timestep) +
                  " repeats or goes back behind timestep " + std::to_string(all.back().timestep) +
                  " of another file");
    for (auto& s : v) all.push_back(std::move(s));
  }
  return all;
}

}  // namespace

std::vector<DumpSnapshot> read_particle_dumps(const std::string& pattern) {
  std::vector<std::string> source;  // file of each snapshot, for messages
  auto all = read_all<DumpSnapshot>(
      pattern, "particle dump",
      [&](const std::string& p, std::vector<DumpSnapshot>& v) { read_particle_file(p, v); });
  for (size_t k = 1; k < all.size(); ++k) {
    const auto& a = all[0];
    const auto& b = all[k];
    const std::string at = pattern + ": timestep " + std::to_string(b.timestep) + ": ";
    if (b.id.size() != a.id.size())
      throw Error(at + std::to_string(b.id.size()) + " particles, timestep " +
                  std::to_string(a.timestep) + " has " + std::to_string(a.id.size()) +
                  " (every snapshot must hold the same particles)");
    if (b.id != a.id)
      throw Error(at + "other particle ids than timestep " + std::to_string(a.timestep));
    for (size_t i = 0; i < a.radius.size(); ++i)
      if (b.radius[i] != a.radius[i])
        throw Error(at + "the radius of particle id " + std::to_string(a.id[i]) + " changed");
  }
  return all;
}

std::vector<ContactSnapshot> read_contact_dumps(const std::string& pattern,
                                                const std::string& columns) {
  return read_all<ContactSnapshot>(pattern, "contact dump",
                                   [&](const std::string& p, std::vector<ContactSnapshot>& v) {
                                     read_contact_file(p, columns, v);
                                   });
}

namespace {

// The dump's box and particles must fit the scene's cell (kind box: the same walls).
void check_against_scene(const Scene& s, const DumpSnapshot& snap, const std::string& dump,
                         double vane_angle) {
  const double d = s.particles.d_mean;
  const std::string at = dump + ": timestep " + std::to_string(snap.timestep) + ": ";
  if (s.geometry.kind == "box") {
    for (int c = 0; c < 3; ++c) {
      const double L = s.geometry.box.at(c) * d;
      const double tol = 1e-6 * d;
      if (std::fabs(snap.lo[c]) > tol || std::fabs(snap.hi[c] - L) > tol)
        throw Error(at + "box bounds " + fmt("%g", snap.lo[c]) + " " + fmt("%g", snap.hi[c]) +
                    " along " + std::string(1, char('x' + c)) + " do not match the scene (0 " +
                    fmt("%g", L) + " m: geometry.box * particles.d_mean)");
    }
  }
  // sizes: diameters within the scene's d_mean (1 -+ polydispersity) (1e-6 relative slack)
  const double dlo = d * (1 - s.particles.polydispersity) * (1 - 1e-6),
               dhi = d * (1 + s.particles.polydispersity) * (1 + 1e-6);
  for (size_t i = 0; i < snap.radius.size(); ++i)
    if (2 * snap.radius[i] < dlo || 2 * snap.radius[i] > dhi)
      throw Error(at + "particle id " + std::to_string(snap.id[i]) + " has diameter " +
                  fmt("%g", 2 * snap.radius[i]) +
                  " m, outside the scene's d_mean (1 -+ polydispersity) = " + fmt("%g", dlo) +
                  " .. " + fmt("%g", dhi) + " m");
  // positions: the cell's own check of an initial state (outside the box, the outer wall, ...)
  InitState st;
  for (size_t i = 0; i < snap.radius.size(); ++i) {
    st.x.push_back(snap.pos[3 * i]);
    st.y.push_back(snap.pos[3 * i + 1]);
    st.z.push_back(snap.pos[3 * i + 2]);
    st.vx.push_back(0);
    st.vy.push_back(0);
    st.vz.push_back(0);
    st.wx.push_back(0);
    st.wy.push_back(0);
    st.wz.push_back(0);
    st.radius.push_back(snap.radius[i]);
    st.id.push_back(static_cast<uint64_t>(snap.id[i]));
  }
  st.vane_angle = vane_angle;
  try {
    make_cell(s)->place_initial(st, s);
  } catch (const Error& e) { throw Error(at + e.what() + " (does the scene match the dump?)"); }
}

double percentile_top(const DumpSnapshot& s) {
  const size_t n = s.radius.size();
  std::vector<double> top(n);
  for (size_t i = 0; i < n; ++i) top[i] = s.pos[3 * i + 2] + s.radius[i];
  const size_t k = std::min(n - 1, static_cast<size_t>(0.99 * (n - 1) + 0.5));
  std::nth_element(top.begin(), top.begin() + k, top.end());
  return top[k];
}

// The contact snapshots of o.contacts in the order of the particle snapshots (timesteps
// matched one to one).
std::vector<ContactSnapshot> matched_contacts(const ImportOptions& o,
                                              const std::vector<DumpSnapshot>& snaps) {
  std::vector<ContactSnapshot> contacts = read_contact_dumps(o.contacts, o.contact_columns);
  std::map<long, size_t> by_step;
  for (size_t k = 0; k < contacts.size(); ++k) by_step[contacts[k].timestep] = k;
  std::vector<ContactSnapshot> matched;
  for (const auto& sn : snaps) {
    auto it = by_step.find(sn.timestep);
    if (it == by_step.end())
      throw Error(o.contacts + ": no contact snapshot of timestep " + std::to_string(sn.timestep) +
                  " of the particle dumps");
    matched.push_back(std::move(contacts[it->second]));
  }
  if (contacts.size() != snaps.size())
    throw Error(o.contacts + ": " + std::to_string(contacts.size()) + " contact snapshots for " +
                std::to_string(snaps.size()) +
                " particle snapshots (timesteps must match one to one)");
  return matched;
}

// The root attributes of the imported file: the scene's cell at the given speed and dt.
SampleAttrs import_attrs(const Scene& s, const ImportOptions& o, double dt) {
  SampleAttrs a;
  a.kind = s.geometry.kind;
  a.speed = o.speed;
  a.d_mean = s.particles.d_mean;
  a.rho_p = s.particles.density;
  a.gravity = s.run.gravity;
  a.wedge_angle = 2 * kPi;
  make_cell(s)->attrs(a, s, o.speed);
  a.dt = dt;
  return a;
}

// The contacts of all snapshots as simulate writes them: rows, force, branch, point.
struct ImportedContacts {
  std::vector<uint64_t> offset{0};
  std::vector<int64_t> ci, cj;
  std::vector<double> cf, cb, cp;
};

// Snapshot sn's contacts c appended to ic: branch from the dump's centres (minimum image
// along periodic axes), point where simulate puts it, on the branch at R_i - overlap/2 from
// the centre of i. Returns the largest overlap / smaller radius.
double append_contacts(const ImportOptions& o, const DumpSnapshot& sn, const ContactSnapshot& c,
                       const std::map<int64_t, int64_t>& row, ImportedContacts& ic) {
  double max_ov = 0;
  auto& ci = ic.ci;
  auto& cj = ic.cj;
  auto& cf = ic.cf;
  auto& cb = ic.cb;
  auto& cp = ic.cp;
  for (size_t q = 0; q < c.id1.size(); ++q) {
    auto a1 = row.find(c.id1[q]), a2 = row.find(c.id2[q]);
    if (a1 == row.end() || a2 == row.end())
      throw Error(o.contacts + ": timestep " + std::to_string(c.timestep) +
                  ": contact of particle id " +
                  std::to_string(a1 == row.end() ? c.id1[q] : c.id2[q]) +
                  ", which the particle dump does not hold");
    const int64_t i = a1->second, j = a2->second;
    double b[3], len2 = 0;
    for (int d = 0; d < 3; ++d) {
      b[d] = sn.pos[3 * j + d] - sn.pos[3 * i + d];
      if (sn.periodic[d]) {
        const double Lp = sn.hi[d] - sn.lo[d];
        b[d] -= Lp * std::round(b[d] / Lp);
      }
      len2 += b[d] * b[d];
    }
    const double len = std::sqrt(len2);
    const double ri = sn.radius[i], rj = sn.radius[j];
    if (!(len > 0))
      throw Error(o.contacts + ": timestep " + std::to_string(c.timestep) +
                  ": contact of coincident particles");
    const double overlap = ri + rj - len;
    max_ov = std::max(max_ov, overlap / std::min(ri, rj));
    const double ai = ri - 0.5 * overlap;
    ci.push_back(i);
    cj.push_back(j);
    for (int d = 0; d < 3; ++d) {
      cf.push_back(c.force[3 * q + d]);
      cb.push_back(b[d]);
      cp.push_back(sn.pos[3 * i + d] + ai * b[d] / len);
    }
  }
  return max_ov;
}

// Translational plus rotational kinetic energy of a snapshot's particles / J.
double kinetic_energy(const DumpSnapshot& sn, double density) {
  const size_t n = sn.radius.size();
  double e = 0;
  for (size_t i = 0; i < n; ++i) {
    const double r = sn.radius[i], m = density * 4.0 / 3.0 * kPi * r * r * r;
    const double I = 0.4 * m * r * r;
    double v2 = 0, w2 = 0;
    for (int d = 0; d < 3; ++d) {
      v2 += sn.vel[3 * i + d] * sn.vel[3 * i + d];
      w2 += sn.ang[3 * i + d] * sn.ang[3 * i + d];
    }
    e += 0.5 * m * v2 + 0.5 * I * w2;
  }
  return e;
}

}  // namespace

void import_stage(const Scene& s, const std::string& scene_toml, const ImportOptions& o) {
  check_scene(s);
  auto snaps = read_particle_dumps(o.dump);
  const size_t n = snaps.front().radius.size();
  if (n == 0) throw Error(o.dump + ": the dumps hold no particles");
  double rmin = snaps.front().radius[0];
  for (double r : snaps.front().radius) rmin = std::min(rmin, r);
  const double dt = o.dt > 0 ? o.dt : time_step(s, rmin);
  const double omega = s.geometry.kind == "vane" ? omega_from_speed(s, o.speed) : 0.0;
  for (const auto& sn : snaps) check_against_scene(s, sn, o.dump, omega * sn.timestep * dt);
  std::vector<ContactSnapshot> contacts;
  const bool with_contacts = !o.contacts.empty();
  if (with_contacts) contacts = matched_contacts(o, snaps);

  // rows: particles in id order; the row of each id
  std::map<int64_t, int64_t> row;
  for (size_t i = 0; i < n; ++i) row[snaps.front().id[i]] = static_cast<int64_t>(i);

  const SampleAttrs a = import_attrs(s, o, dt);
  if (!with_contacts)
    warn("simulate", "no --contacts: " + o.out +
                         " holds no contacts, average will give the kinetic stress only (attribute "
                         "contacts = none)");
  AtomicOutput out(o.out);
  {
    h5::File f = h5::File::create(out.tmp_path());
    write_provenance(f, L::schema, "simulate import", scene_toml);
    write_sample_attrs(f, a);
    f.set_attr("/", "imported_from", o.dump);
    f.set_attr("/", L::attr_contacts,
               with_contacts ? std::string(L::contacts_pairs) : std::string(L::contacts_none));
    if (with_contacts) f.set_attr("/", "imported_contacts", o.contacts);
    f.write(L::radius, snaps.front().radius);
    std::vector<uint64_t> ids(snaps.front().id.begin(), snaps.front().id.end());
    f.write(L::id, ids);
    const size_t S = snaps.size();
    std::vector<double> time(S), pos, vel, ang;
    for (size_t k = 0; k < S; ++k) {
      time[k] = static_cast<double>(snaps[k].timestep) * dt;
      pos.insert(pos.end(), snaps[k].pos.begin(), snaps[k].pos.end());
      vel.insert(vel.end(), snaps[k].vel.begin(), snaps[k].vel.end());
      ang.insert(ang.end(), snaps[k].ang.begin(), snaps[k].ang.end());
    }
    f.write(L::time, time);
    f.write(L::position, pos, {S, n, 3});
    f.write(L::velocity, vel, {S, n, 3});
    f.write(L::angular_velocity, ang, {S, n, 3});
    ImportedContacts ic;
    std::vector<double> ke(S), coord(S), max_ov(S, 0.0);
    for (size_t k = 0; k < S; ++k) {
      const auto& sn = snaps[k];
      if (with_contacts) {
        max_ov[k] = append_contacts(o, sn, contacts[k], row, ic);
        coord[k] = 2.0 * contacts[k].id1.size() / n;
      }
      ic.offset.push_back(ic.ci.size());
      ke[k] = kinetic_energy(sn, s.particles.density);
    }
    const size_t C = ic.ci.size();
    f.write(L::contact_offset, ic.offset);
    f.write(L::contact_i, ic.ci, {C});
    f.write(L::contact_j, ic.cj, {C});
    f.write(L::contact_force, ic.cf, {C, 3});
    f.write(L::contact_branch, ic.cb, {C, 3});
    f.write(L::contact_point, ic.cp, {C, 3});
    f.write_strings(L::wall_name, {});
    std::vector<double> bh(S);
    for (size_t k = 0; k < S; ++k) bh[k] = percentile_top(snaps[k]);
    f.write(L::monitor_time, time);
    f.write(L::monitor_kinetic_energy, ke);
    f.write(L::monitor_bed_height, bh);
    if (with_contacts) {
      f.write(L::monitor_max_overlap, max_ov);
      f.write(L::monitor_coordination, coord);
    }
    f.set_attr("/", L::attr_bed_height, bh.back());
    f.flush();
  }
  out.commit();
  if (!o.quiet)
    std::fprintf(stderr, "simulate: imported %zu snapshots of %zu particles%s into %s\n",
                 snaps.size(), n, with_contacts ? " with contacts" : "", o.out.c_str());
}

}  // namespace vc::sim
