#include "h5.hpp"

#include "fault.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <utility>

#include "dataset_docs.hpp"

namespace vc::h5 {

namespace {
// HDF5 prints its own error stack by default; we report through exceptions instead.
struct SilenceHdf5 {
  // No clean-up at exit by the library: after a failed write (full disk) a file cannot be
  // closed, and HDF5's atexit handler then crashes closing it again; every file the tools
  // finish is closed explicitly (File::close, the handles).
  SilenceHdf5() {
    H5dont_atexit();
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
};
const SilenceHdf5 silence_hdf5;

std::vector<std::string> split_path(const std::string& p) {
  std::vector<std::string> parts;
  std::string cur;
  for (char c : p) {
    if (c == '/') {
      if (!cur.empty()) parts.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) parts.push_back(cur);
  return parts;
}

// Files written by other programs (h5py, Fortran codes, big-endian machines) store numbers in
// any width and byte order and strings fixed or variable, ASCII or UTF-8 (docs/DESIGN.md
// "Files written by others"). HDF5 converts numbers between any float and integer formats;
// a float target also takes integers, an integer target only integers.
bool numeric_convertible(hid_t file_type, hid_t mem_type) {
  const H5T_class_t fc = H5Tget_class(file_type), mc = H5Tget_class(mem_type);
  if (fc == mc) return fc == H5T_FLOAT || fc == H5T_INTEGER;
  return mc == H5T_FLOAT && fc == H5T_INTEGER;
}

// Reads the n string elements of an attribute or dataset of string file type ft: variable
// length through a memory type of the file's character set (HDF5 does not convert between
// ASCII and UTF-8), fixed length as null-padded bytes (space padding is removed by HDF5's
// conversion, trailing nulls here). `read(memtype, buf)` reads every element into buf;
// `reclaim(memtype, buf)` frees variable-length memory.
template <class Read, class Reclaim>
bool read_string_elements(hid_t ft, size_t n, std::vector<std::string>& out, Read&& read,
                          Reclaim&& reclaim) {
  out.clear();
  if (n == 0) return true;
  const H5T_cset_t cset = H5Tget_cset(ft);
  Handle mt(H5Tcopy(H5T_C_S1));
  if (cset >= 0) H5Tset_cset(mt.get(), cset);
  if (H5Tis_variable_str(ft) > 0) {
    H5Tset_size(mt.get(), H5T_VARIABLE);
    std::vector<char*> ptrs(n, nullptr);
    if (read(mt.get(), static_cast<void*>(ptrs.data())) < 0) return false;
    for (char* p : ptrs) out.emplace_back(p ? p : "");
    reclaim(mt.get(), static_cast<void*>(ptrs.data()));
    return true;
  }
  const size_t size = H5Tget_size(ft);
  if (size == 0) return false;
  H5Tset_size(mt.get(), size);
  H5Tset_strpad(mt.get(), H5T_STR_NULLPAD);
  std::vector<char> buf(size * n, '\0');
  if (read(mt.get(), static_cast<void*>(buf.data())) < 0) return false;
  for (size_t k = 0; k < n; ++k) {
    const char* b = buf.data() + k * size;
    size_t len = 0;
    while (len < size && b[len] != '\0') ++len;
    out.emplace_back(b, len);
  }
  return true;
}

// File space of rows [first, first + nrows) of a dataset of shape s, and a memory space of
// their shape: the selection shared by row reads and row writes.
std::pair<Handle, Handle> row_spaces(hid_t dataset, const Shape& s, hsize_t first, hsize_t nrows) {
  Handle fs(H5Dget_space(dataset));
  Shape start(s.size(), 0), count = s;
  start[0] = first;
  count[0] = nrows;
  H5Sselect_hyperslab(fs.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
  Handle ms(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr));
  return {std::move(fs), std::move(ms)};
}
}  // namespace

void Handle::reset() {
  if (id_ < 0) return;
  switch (H5Iget_type(id_)) {
    case H5I_FILE:
      H5Fclose(id_);
      break;
    case H5I_GROUP:
      H5Gclose(id_);
      break;
    case H5I_DATASET:
      H5Dclose(id_);
      break;
    case H5I_DATASPACE:
      H5Sclose(id_);
      break;
    case H5I_DATATYPE:
      H5Tclose(id_);
      break;
    case H5I_ATTR:
      H5Aclose(id_);
      break;
    case H5I_GENPROP_LST:
      H5Pclose(id_);
      break;
    default:
      break;
  }
  id_ = -1;
}

size_t element_count(const Shape& s) {
  size_t n = 1;
  for (hsize_t d : s) n *= d;
  return n;
}

void File::fail(const std::string& obj, const std::string& what) const {
  // a full disk or an I/O error under HDF5 shows as a failure to create or open an object:
  // say so (errno is only ever set to these by the write that failed)
  const int err = errno;
  const bool disk = (err == ENOSPC || err == EIO || err == EDQUOT || err == EFBIG) &&
                    what.find(std::strerror(err)) == std::string::npos;
  throw Error(path_ + ": " + (obj.empty() ? std::string() : obj + ": ") + what +
              (disk ? std::string(": ") + std::strerror(err) : std::string()));
}

File File::create(const std::string& path) {
  hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (id < 0) throw Error(path + ": cannot create HDF5 file");
  return File(Handle(id), path);
}

File File::open(const std::string& path, bool writable) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw Error(path + ": cannot open (missing or unreadable)");
  std::fclose(f);
  if (H5Fis_hdf5(path.c_str()) <= 0)
    throw Error(path + ": not an HDF5 file (corrupt or wrong format)");
  hid_t id = H5Fopen(path.c_str(), writable ? H5F_ACC_RDWR : H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) throw Error(path + ": cannot open HDF5 file (corrupt or truncated)");
  return File(Handle(id), path);
}

bool File::exists(const std::string& obj) const {
  if (obj == "/" || obj.empty()) return true;
  std::string cur;
  for (const auto& part : split_path(obj)) {
    cur += "/" + part;
    if (H5Lexists(h_.get(), cur.c_str(), H5P_DEFAULT) <= 0) return false;
  }
  return true;
}

// A failed write: the reason from errno when the OS gave one (ENOSPC, EIO), or the injected
// failure of fault.hpp.
[[noreturn]] static void write_failed(const File& f, const std::string& obj,
                                      const std::string& what, bool injected) {
  const int err = injected ? ENOSPC : errno;
  f.fail(obj, what + (err ? std::string(": ") + std::strerror(err) : std::string()) +
                  (injected ? " (injected)" : ""));
}

void File::flush() {
  const bool inj = fault::write_fails();
  errno = 0;
  if (inj || H5Fflush(h_.get(), H5F_SCOPE_GLOBAL) < 0)
    write_failed(*this, "", "cannot write the file to disk", inj);
}

void File::close() {
  if (!h_.valid()) return;
  flush();
  const bool inj = fault::write_fails();
  errno = 0;
  const hid_t id = h_.release();  // closed below whatever happens
  if (inj) {
    H5Fclose(id);
    write_failed(*this, "", "cannot close the file", true);
  }
  if (H5Fclose(id) < 0) write_failed(*this, "", "cannot close the file", false);
}

Handle File::open_dataset(const std::string& dset) const {
  if (!exists(dset)) fail(dset, "dataset missing");
  Handle d(H5Dopen2(h_.get(), dset.c_str(), H5P_DEFAULT));
  if (!d.valid()) fail(dset, "cannot open dataset");
  return d;
}

Handle File::open_object(const std::string& obj) const {
  std::string o = obj.empty() ? "/" : obj;
  if (!exists(o)) fail(o, "object missing");
  Handle h(H5Oopen(h_.get(), o.c_str(), H5P_DEFAULT));
  if (!h.valid()) fail(o, "cannot open object");
  return h;
}

Shape File::shape(const std::string& dset) const {
  Handle d = open_dataset(dset);
  Handle sp(H5Dget_space(d.get()));
  int rank = H5Sget_simple_extent_ndims(sp.get());
  if (rank < 0) fail(dset, "cannot read shape");
  Shape s(rank);
  H5Sget_simple_extent_dims(sp.get(), s.data(), nullptr);
  return s;
}

void File::ensure_parents(const std::string& obj) {
  auto parts = split_path(obj);
  std::string cur;
  for (size_t k = 0; k + 1 < parts.size(); ++k) {
    cur += "/" + parts[k];
    if (H5Lexists(h_.get(), cur.c_str(), H5P_DEFAULT) <= 0) {
      Handle g(H5Gcreate2(h_.get(), cur.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
      if (!g.valid()) fail(cur, "cannot create group");
    }
  }
}

void File::write_raw(const std::string& dset, hid_t type, const void* data, const Shape& shape) {
  create_raw(dset, type, shape, false, 0);
  Handle d = open_dataset(dset);
  const bool inj = fault::write_fails();
  errno = 0;
  if (inj || (element_count(shape) > 0 &&
              H5Dwrite(d.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0))
    write_failed(*this, dset, "cannot write dataset", inj);
}

void File::read_raw(const std::string& dset, hid_t type, void* data, size_t count) const {
  Handle d = open_dataset(dset);
  Handle ft(H5Dget_type(d.get()));
  if (!numeric_convertible(ft.get(), type)) fail(dset, "unexpected element type");
  if (count > 0 && H5Dread(d.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    fail(dset, "cannot read dataset (corrupt?)");
}

void File::create_raw(const std::string& dset, hid_t type, Shape shape, bool extendable,
                      hsize_t chunk_rows) {
  if (shape.empty()) fail(dset, "dataset needs at least one dimension");
  if (exists(dset)) {
    if (H5Ldelete(h_.get(), dset.c_str(), H5P_DEFAULT) < 0) fail(dset, "cannot replace dataset");
  }
  ensure_parents(dset);
  Shape maxdims = shape;
  Handle plist(H5Pcreate(H5P_DATASET_CREATE));
  if (extendable) {
    maxdims[0] = H5S_UNLIMITED;
    Shape chunk = shape;
    size_t row = 1;
    for (size_t k = 1; k < shape.size(); ++k) row *= shape[k];
    // Aim at ~1 MiB chunks when the caller does not say.
    if (chunk_rows == 0) chunk_rows = std::max<hsize_t>(1, (1u << 17) / std::max<size_t>(row, 1));
    chunk[0] = chunk_rows;
    for (auto& c : chunk) c = std::max<hsize_t>(c, 1);
    H5Pset_chunk(plist.get(), static_cast<int>(chunk.size()), chunk.data());
  }
  Handle sp(H5Screate_simple(static_cast<int>(shape.size()), shape.data(), maxdims.data()));
  Handle d(
      H5Dcreate2(h_.get(), dset.c_str(), type, sp.get(), H5P_DEFAULT, plist.get(), H5P_DEFAULT));
  if (!d.valid()) fail(dset, "cannot create dataset");
  describe(d.get(), dset);
}

void File::write_view(const std::string& view, const std::string& source, hsize_t row) {
  const Shape s = shape(source);
  if (s.size() < 2 || row >= s[0]) fail(source, "no row " + std::to_string(row) + " to view");
  Handle src(open_dataset(source));
  Handle type(H5Dget_type(src.get()));
  Handle src_space(H5Dget_space(src.get()));
  Shape start(s.size(), 0), count = s;
  start[0] = row;
  count[0] = 1;
  H5Sselect_hyperslab(src_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(),
                      nullptr);
  const Shape vs(s.begin() + 1, s.end());
  Handle view_space(H5Screate_simple(static_cast<int>(vs.size()), vs.data(), nullptr));
  Handle plist(H5Pcreate(H5P_DATASET_CREATE));
  // "." : the source lies in the file that holds the view, whatever the file is called
  const bool inj = fault::write_fails();
  if (inj ||
      H5Pset_virtual(plist.get(), view_space.get(), ".", source.c_str(), src_space.get()) < 0)
    fail(view, std::string("cannot create view: ") +
                   (inj ? "No space left on device (injected)" : "HDF5 error"));
  ensure_parents(view);
  Handle d(H5Dcreate2(h_.get(), view.c_str(), type.get(), view_space.get(), H5P_DEFAULT,
                      plist.get(), H5P_DEFAULT));
  if (!d.valid()) fail(view, "cannot create view");
  describe(d.get(), view);
}

void File::write_rows_raw(const std::string& dset, hid_t type, hsize_t first, hsize_t nrows,
                          const void* data) {
  Handle d = open_dataset(dset);
  Shape s = shape(dset);
  if (first + nrows > s[0]) {
    Shape ns = s;
    ns[0] = first + nrows;
    if (H5Dset_extent(d.get(), ns.data()) < 0) fail(dset, "rows beyond the end of a fixed dataset");
    s = ns;
  }
  if (nrows == 0) return;
  auto [fs, ms] = row_spaces(d.get(), s, first, nrows);
  const bool inj = fault::write_fails();
  errno = 0;
  if (inj || H5Dwrite(d.get(), type, ms.get(), fs.get(), H5P_DEFAULT, data) < 0)
    write_failed(*this, dset, "cannot write rows", inj);
}

void File::read_rows_raw(const std::string& dset, hid_t type, hsize_t first, hsize_t nrows,
                         void* data) const {
  Handle d = open_dataset(dset);
  Shape s = shape(dset);
  if (first + nrows > s[0]) fail(dset, "rows requested beyond the end of the dataset");
  {
    Handle ft(H5Dget_type(d.get()));
    if (!numeric_convertible(ft.get(), type)) fail(dset, "unexpected element type");
  }
  if (nrows == 0) return;
  auto [fs, ms] = row_spaces(d.get(), s, first, nrows);
  if (H5Dread(d.get(), type, ms.get(), fs.get(), H5P_DEFAULT, data) < 0)
    fail(dset, "cannot read rows (corrupt?)");
}

void File::write_strings(const std::string& dset, const std::vector<std::string>& v) {
  if (exists(dset)) H5Ldelete(h_.get(), dset.c_str(), H5P_DEFAULT);
  ensure_parents(dset);
  Handle t(H5Tcopy(H5T_C_S1));
  H5Tset_size(t.get(), H5T_VARIABLE);
  hsize_t n = v.size();
  Handle sp(H5Screate_simple(1, &n, nullptr));
  Handle d(
      H5Dcreate2(h_.get(), dset.c_str(), t.get(), sp.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  if (!d.valid()) fail(dset, "cannot create dataset");
  describe(d.get(), dset);
  std::vector<const char*> ptrs;
  for (const auto& s : v) ptrs.push_back(s.c_str());
  const bool inj = fault::write_fails();
  errno = 0;
  if (inj || (n > 0 && H5Dwrite(d.get(), t.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()) < 0))
    write_failed(*this, dset, "cannot write strings", inj);
}

std::vector<std::string> File::read_strings(const std::string& dset) const {
  Handle d = open_dataset(dset);
  Handle ft(H5Dget_type(d.get()));
  if (H5Tget_class(ft.get()) != H5T_STRING) fail(dset, "expected strings");
  Handle sp(H5Dget_space(d.get()));
  const hssize_t n = H5Sget_simple_extent_npoints(sp.get());
  std::vector<std::string> out;
  const bool ok = read_string_elements(
      ft.get(), n > 0 ? static_cast<size_t>(n) : 0, out,
      [&](hid_t mt, void* buf) { return H5Dread(d.get(), mt, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf); },
      [&](hid_t mt, void* buf) { H5Dvlen_reclaim(mt, sp.get(), H5P_DEFAULT, buf); });
  if (!ok) fail(dset, "cannot read strings");
  return out;
}

namespace {
void write_attr(const File& f, hid_t obj, const std::string& objname, const std::string& name,
                hid_t type, hid_t space, const void* data) {
  if (H5Aexists(obj, name.c_str()) > 0) H5Adelete(obj, name.c_str());
  Handle a(H5Acreate2(obj, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT));
  if (fault::write_fails())
    f.fail(objname, "cannot write attribute '" + name + "': No space left on device (injected)");
  if (!a.valid() || H5Awrite(a.get(), type, data) < 0)
    f.fail(objname, "cannot write attribute '" + name + "'");
}
}  // namespace

void File::set_attr(const std::string& obj, const std::string& name, double v) {
  Handle o = open_object(obj);
  Handle sp(H5Screate(H5S_SCALAR));
  write_attr(*this, o.get(), obj, name, H5T_NATIVE_DOUBLE, sp.get(), &v);
}
void File::set_attr(const std::string& obj, const std::string& name, int64_t v) {
  Handle o = open_object(obj);
  Handle sp(H5Screate(H5S_SCALAR));
  write_attr(*this, o.get(), obj, name, H5T_NATIVE_INT64, sp.get(), &v);
}
void File::set_attr(const std::string& obj, const std::string& name, const std::string& v) {
  Handle o = open_object(obj);
  Handle t(H5Tcopy(H5T_C_S1));
  H5Tset_size(t.get(), H5T_VARIABLE);
  Handle sp(H5Screate(H5S_SCALAR));
  const char* p = v.c_str();
  write_attr(*this, o.get(), obj, name, t.get(), sp.get(), &p);
}
void File::set_attr(const std::string& obj, const std::string& name, const std::vector<double>& v) {
  Handle o = open_object(obj);
  hsize_t n = v.size();
  Handle sp(H5Screate_simple(1, &n, nullptr));
  write_attr(*this, o.get(), obj, name, H5T_NATIVE_DOUBLE, sp.get(), v.data());
}

void File::describe(hid_t dataset, const std::string& dset) {
  if (doc_schema_.empty()) return;
  docs::DatasetDoc doc;
  if (!docs::lookup(doc_schema_, dset, doc))
    fail(dset, "internal: no units and description for this dataset in common/dataset_docs.cpp");
  Handle t(H5Tcopy(H5T_C_S1));
  H5Tset_size(t.get(), H5T_VARIABLE);
  Handle sp(H5Screate(H5S_SCALAR));
  for (const auto& [name, text] :
       {std::pair<const char*, const std::string&>{docs::attr_units, doc.units},
        {docs::attr_description, doc.description}}) {
    const char* p = text.c_str();
    write_attr(*this, dataset, dset, name, t.get(), sp.get(), &p);
  }
}

bool File::has_attr(const std::string& obj, const std::string& name) const {
  if (!exists(obj.empty() ? "/" : obj)) return false;
  Handle o = open_object(obj);
  return H5Aexists(o.get(), name.c_str()) > 0;
}

namespace {
Handle open_attr(const File& f, hid_t obj, const std::string& objname, const std::string& name) {
  if (H5Aexists(obj, name.c_str()) <= 0) f.fail(objname, "attribute '" + name + "' missing");
  Handle a(H5Aopen(obj, name.c_str(), H5P_DEFAULT));
  if (!a.valid()) f.fail(objname, "cannot open attribute '" + name + "'");
  return a;
}
// A scalar read (one double, integer or string) of an attribute holding several values would
// write past the variable it reads into (found by the sanitized fuzz corpus): refused.
Handle open_scalar_attr(const File& f, hid_t obj, const std::string& objname,
                        const std::string& name) {
  Handle a = open_attr(f, obj, objname, name);
  Handle sp(H5Aget_space(a.get()));
  if (H5Sget_simple_extent_npoints(sp.get()) != 1)
    f.fail(objname, "attribute '" + name + "' holds " +
                        std::to_string(H5Sget_simple_extent_npoints(sp.get())) +
                        " values, expected one");
  return a;
}
}  // namespace

namespace {
// Attributes are scalars or one-element arrays alike (h5py and numpy write either).
size_t attr_points(hid_t a) {
  Handle sp(H5Aget_space(a));
  const hssize_t n = H5Sget_simple_extent_npoints(sp.get());
  return n > 0 ? static_cast<size_t>(n) : 0;
}
}  // namespace

double File::attr_double(const std::string& obj, const std::string& name) const {
  Handle o = open_object(obj);
  Handle a = open_scalar_attr(*this, o.get(), obj, name);
  Handle t(H5Aget_type(a.get()));
  if (!numeric_convertible(t.get(), H5T_NATIVE_DOUBLE))
    fail(obj, "attribute '" + name + "' is not a number");
  if (attr_points(a.get()) != 1) fail(obj, "attribute '" + name + "' is not a single number");
  double v = 0;
  if (H5Aread(a.get(), H5T_NATIVE_DOUBLE, &v) < 0)
    fail(obj, "cannot read attribute '" + name + "'");
  return v;
}
int64_t File::attr_int(const std::string& obj, const std::string& name) const {
  Handle o = open_object(obj);
  Handle a = open_scalar_attr(*this, o.get(), obj, name);
  Handle t(H5Aget_type(a.get()));
  if (attr_points(a.get()) != 1) fail(obj, "attribute '" + name + "' is not a single integer");
  if (H5Tget_class(t.get()) == H5T_FLOAT) {
    // a whole number stored as a float (numpy arithmetic makes 2.0 of 2) is accepted
    double v = 0;
    if (H5Aread(a.get(), H5T_NATIVE_DOUBLE, &v) < 0)
      fail(obj, "cannot read attribute '" + name + "'");
    if (!(std::fabs(v) < 9.0e15) || v != std::floor(v))
      fail(obj, "attribute '" + name + "' is not an integer");
    return static_cast<int64_t>(v);
  }
  if (H5Tget_class(t.get()) != H5T_INTEGER) fail(obj, "attribute '" + name + "' is not an integer");
  int64_t v = 0;
  if (H5Aread(a.get(), H5T_NATIVE_INT64, &v) < 0) fail(obj, "cannot read attribute '" + name + "'");
  return v;
}
std::string File::attr_string(const std::string& obj, const std::string& name) const {
  Handle o = open_object(obj);
  Handle a = open_scalar_attr(*this, o.get(), obj, name);
  Handle ft(H5Aget_type(a.get()));
  if (H5Tget_class(ft.get()) != H5T_STRING) fail(obj, "attribute '" + name + "' is not a string");
  const size_t n = attr_points(a.get());
  if (n != 1) fail(obj, "attribute '" + name + "' is not a single string");
  std::vector<std::string> out;
  Handle sp(H5Aget_space(a.get()));
  const bool ok = read_string_elements(
      ft.get(), n, out, [&](hid_t mt, void* buf) { return H5Aread(a.get(), mt, buf); },
      [&](hid_t mt, void* buf) { H5Dvlen_reclaim(mt, sp.get(), H5P_DEFAULT, buf); });
  if (!ok) fail(obj, "cannot read attribute '" + name + "'");
  return out.at(0);
}
std::vector<double> File::attr_doubles(const std::string& obj, const std::string& name) const {
  Handle o = open_object(obj);
  Handle a = open_attr(*this, o.get(), obj, name);
  Handle t(H5Aget_type(a.get()));
  if (!numeric_convertible(t.get(), H5T_NATIVE_DOUBLE))
    fail(obj, "attribute '" + name + "' is not numeric");
  const size_t n = attr_points(a.get());
  std::vector<double> v(n);
  if (n > 0 && H5Aread(a.get(), H5T_NATIVE_DOUBLE, v.data()) < 0)
    fail(obj, "cannot read attribute '" + name + "'");
  return v;
}

std::vector<std::string> File::attr_names(const std::string& obj) const {
  Handle o = open_object(obj);
  H5O_info_t info;
  H5Oget_info2(o.get(), &info, H5O_INFO_NUM_ATTRS);
  std::vector<std::string> names;
  for (hsize_t k = 0; k < info.num_attrs; ++k) {
    char buf[256];
    ssize_t len = H5Aget_name_by_idx(o.get(), ".", H5_INDEX_NAME, H5_ITER_INC, k, buf, sizeof buf,
                                     H5P_DEFAULT);
    if (len > 0) names.emplace_back(buf);
  }
  return names;
}

std::vector<std::string> File::children(const std::string& group) const {
  Handle g = open_object(group);
  H5G_info_t info;
  if (H5Gget_info(g.get(), &info) < 0) fail(group, "is not a group");
  std::vector<std::string> names;
  for (hsize_t k = 0; k < info.nlinks; ++k) {
    char buf[256];
    const ssize_t len = H5Lget_name_by_idx(g.get(), ".", H5_INDEX_NAME, H5_ITER_INC, k, buf,
                                           sizeof buf, H5P_DEFAULT);
    if (len > 0) names.emplace_back(buf);
  }
  return names;
}

}  // namespace vc::h5
