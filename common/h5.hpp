// The one HDF5 wrapper of the project: RAII handles, errors as vc::Error naming file and
// dataset, whole-dataset and row-slab (streaming) access, attributes. No other file talks to
// the HDF5 C API.
#pragma once
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

#include "error.hpp"

namespace vc::h5 {

/// Owns one HDF5 identifier and closes it with the matching H5*close.
class Handle {
 public:
  Handle() = default;
  explicit Handle(hid_t id) : id_(id) {}
  ~Handle() { reset(); }
  Handle(Handle&& o) noexcept : id_(o.id_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = o.id_;
      o.id_ = -1;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  void reset();
  /// Gives up ownership without closing (the caller closes and checks the result).
  hid_t release() {
    const hid_t id = id_;
    id_ = -1;
    return id;
  }

 private:
  hid_t id_ = -1;
};

/// Element types the project stores.
template <class T>
hid_t native_type() {
  if constexpr (std::is_same_v<T, double>)
    return H5T_NATIVE_DOUBLE;
  else if constexpr (std::is_same_v<T, float>)
    return H5T_NATIVE_FLOAT;
  else if constexpr (std::is_same_v<T, int64_t>)
    return H5T_NATIVE_INT64;
  else if constexpr (std::is_same_v<T, uint64_t>)
    return H5T_NATIVE_UINT64;
  else if constexpr (std::is_same_v<T, int32_t>)
    return H5T_NATIVE_INT32;
  else if constexpr (std::is_same_v<T, uint8_t>)
    return H5T_NATIVE_UINT8;
  else
    static_assert(sizeof(T) == 0, "an element type the project stores");
}

using Shape = std::vector<hsize_t>;

class File {
 public:
  /// Creates (truncates) a file for writing.
  static File create(const std::string& path);
  /// Opens an existing file; a missing or non-HDF5 file is a vc::Error naming it.
  static File open(const std::string& path, bool writable = false);

  const std::string& path() const { return path_; }
  /// True if the group or dataset exists (every parent is checked, no error stack printed).
  bool exists(const std::string& obj) const;
  Shape shape(const std::string& dset) const;
  /// Flushes everything written so far to disk (used by checkpoints); a failed write (full
  /// disk, I/O error) is a vc::Error naming the file.
  void flush();
  /// Flushes and closes the file, throwing a vc::Error naming it if that fails (a writer calls
  /// this before renaming its temporary file: a failure must not leave a finished-looking file).
  void close();

  // --- whole datasets (parent groups are created as needed) ---
  template <class T>
  void write(const std::string& dset, const std::vector<T>& data, Shape shape = {});
  template <class T>
  std::vector<T> read(const std::string& dset) const;
  /// Reads a dataset and checks its shape; a mismatch is an error naming the dataset.
  template <class T>
  std::vector<T> read(const std::string& dset, const Shape& expected) const;
  void write_strings(const std::string& dset, const std::vector<std::string>& v);
  std::vector<std::string> read_strings(const std::string& dset) const;

  // --- streaming by rows of the first dimension ---
  /// Creates a dataset; rows = 0 with extendable = true makes an appendable table.
  template <class T>
  void create_dataset(const std::string& dset, Shape shape, bool extendable = false,
                      hsize_t chunk_rows = 0);
  /// Writes nrows rows starting at row first (extends an extendable dataset as needed).
  template <class T>
  void write_rows(const std::string& dset, hsize_t first, hsize_t nrows, const T* data);
  template <class T>
  std::vector<T> read_rows(const std::string& dset, hsize_t first, hsize_t nrows) const;
  /// Creates `view`, a virtual dataset (HDF5 1.10) of row `row` of `source` in this file: the
  /// source's shape without its first dimension, its type, no data of its own. For readers
  /// that cannot select a slab themselves (ParaView's Xdmf3 readers).
  void write_view(const std::string& view, const std::string& source, hsize_t row);

  // --- attributes on "/" or any group or dataset ---
  void set_attr(const std::string& obj, const std::string& name, double v);
  void set_attr(const std::string& obj, const std::string& name, int64_t v);
  void set_attr(const std::string& obj, const std::string& name, const std::string& v);
  void set_attr(const std::string& obj, const std::string& name, const char* v) {
    set_attr(obj, name, std::string(v));
  }
  void set_attr(const std::string& obj, const std::string& name, const std::vector<double>& v);
  bool has_attr(const std::string& obj, const std::string& name) const;
  double attr_double(const std::string& obj, const std::string& name) const;
  int64_t attr_int(const std::string& obj, const std::string& name) const;
  std::string attr_string(const std::string& obj, const std::string& name) const;
  std::vector<double> attr_doubles(const std::string& obj, const std::string& name) const;
  std::vector<std::string> attr_names(const std::string& obj) const;
  /// Names of the members (datasets and groups) of a group, in name order.
  std::vector<std::string> children(const std::string& group) const;

  [[noreturn]] void fail(const std::string& obj, const std::string& what) const;

  /// From now on every dataset created gets the attributes `units` and `description` of
  /// common/dataset_docs for this schema; creating one without an entry there is an error.
  /// write_provenance calls it for the pipeline's schemas.
  void document_datasets(const std::string& schema) { doc_schema_ = schema; }

 private:
  File(Handle h, std::string path) : h_(std::move(h)), path_(std::move(path)) {}
  Handle open_dataset(const std::string& dset) const;
  Handle open_object(const std::string& obj) const;
  void ensure_parents(const std::string& obj);
  void write_raw(const std::string& dset, hid_t type, const void* data, const Shape& shape);
  void read_raw(const std::string& dset, hid_t type, void* data, size_t count) const;
  void create_raw(const std::string& dset, hid_t type, Shape shape, bool extendable,
                  hsize_t chunk_rows);
  void write_rows_raw(const std::string& dset, hid_t type, hsize_t first, hsize_t nrows,
                      const void* data);
  void read_rows_raw(const std::string& dset, hid_t type, hsize_t first, hsize_t nrows,
                     void* data) const;
  void describe(hid_t dataset, const std::string& dset);
  Handle h_;
  std::string path_;
  std::string doc_schema_;  // non-empty: datasets are documented (document_datasets)
};

size_t element_count(const Shape& s);

template <class T>
void File::write(const std::string& dset, const std::vector<T>& data, Shape shape) {
  if (shape.empty()) shape = {static_cast<hsize_t>(data.size())};
  if (element_count(shape) != data.size()) fail(dset, "data size does not match its shape");
  write_raw(dset, native_type<T>(), data.data(), shape);
}
template <class T>
std::vector<T> File::read(const std::string& dset) const {
  std::vector<T> out(element_count(shape(dset)));
  read_raw(dset, native_type<T>(), out.data(), out.size());
  return out;
}
template <class T>
std::vector<T> File::read(const std::string& dset, const Shape& expected) const {
  Shape s = shape(dset);
  if (s != expected) fail(dset, "unexpected shape");
  return read<T>(dset);
}
template <class T>
void File::create_dataset(const std::string& dset, Shape shape, bool extendable,
                          hsize_t chunk_rows) {
  create_raw(dset, native_type<T>(), std::move(shape), extendable, chunk_rows);
}
template <class T>
void File::write_rows(const std::string& dset, hsize_t first, hsize_t nrows, const T* data) {
  write_rows_raw(dset, native_type<T>(), first, nrows, data);
}
template <class T>
std::vector<T> File::read_rows(const std::string& dset, hsize_t first, hsize_t nrows) const {
  Shape s = shape(dset);
  size_t row = 1;
  for (size_t k = 1; k < s.size(); ++k) row *= s[k];
  std::vector<T> out(row * nrows);
  read_rows_raw(dset, native_type<T>(), first, nrows, out.data());
  return out;
}

}  // namespace vc::h5
