#include "fields_file.hpp"

#include <cmath>

#include "error.hpp"
#include "layout.hpp"
#include "provenance.hpp"

namespace vc {

namespace L = vc::layout;

FieldsFile FieldsFile::open(const std::string& path) {
  h5::File f = h5::File::open(path);
  const bool v1 =
      f.has_attr("/", L::attr_schema) && f.attr_string("/", L::attr_schema) == L::fields::schema_v1;
  if (!v1) require_schema(f, L::fields::schema);
  FieldsFile ff(std::move(f));
  ff.v1_ = v1;
  return ff;
}

bool FieldsFile::has_attr(const char* name) const { return f_.has_attr("/", name); }

double FieldsFile::attr(const char* name) const {
  if (!has_attr(name)) throw Error(path() + ": /: missing attribute '" + name + "'");
  const double v = f_.attr_double("/", name);
  if (!std::isfinite(v)) throw Error(path() + ": /: attribute '" + name + "' is not finite");
  return v;
}

bool FieldsFile::has_scene() const { return has_attr(L::attr_scene); }

std::string FieldsFile::scene_toml() const {
  if (!has_scene()) throw Error(path() + ": /: missing attribute '" + L::attr_scene + "'");
  return f_.attr_string("/", L::attr_scene);
}

void FieldsFile::read_grid() const {
  if (grid_read_) return;
  r_ = f_.read<double>(L::fields::grid_r);
  z_ = f_.read<double>(L::fields::grid_z);
  if (r_.empty() || z_.empty())
    throw Error(path() + ": /grid: empty grid (" + L::fields::grid_r + " or " + L::fields::grid_z +
                ")");
  grid_read_ = true;
}

const std::vector<double>& FieldsFile::r() const {
  read_grid();
  return r_;
}

const std::vector<double>& FieldsFile::z() const {
  read_grid();
  return z_;
}

h5::Shape FieldsFile::bins() const { return {hsize_t(nr()), hsize_t(nz())}; }

bool FieldsFile::has_scalar(const char* name) const {
  return f_.exists(std::string(L::fields::fields_group) + name);
}

bool FieldsFile::has_stderr(const char* name) const {
  return f_.exists(std::string(L::fields::stderr_group) + name);
}

void FieldsFile::require(const char* dset, const char* why) const {
  if (!f_.exists(dset))
    throw Error(path() + ": " + dset + ": missing dataset (needed " + why + ")");
}

void FieldsFile::require_scalar(const char* name, const char* why) const {
  require((std::string(L::fields::fields_group) + name).c_str(), why);
}

std::vector<double> FieldsFile::scalar(const char* name) const {
  return f_.read<double>(std::string(L::fields::fields_group) + name, bins());
}

std::vector<double> FieldsFile::scalar_stderr(const char* name) const {
  return f_.read<double>(std::string(L::fields::stderr_group) + name, bins());
}

std::vector<uint8_t> FieldsFile::valid() const {
  return f_.read<uint8_t>(L::fields::valid, bins());
}

std::vector<uint8_t> FieldsFile::valid(std::initializer_list<const char*> groups) const {
  if (v1_ || groups.size() == 0) return valid();
  std::vector<uint8_t> m(nr() * nz(), 1);
  for (const char* g : groups) {
    const std::string ds = std::string(L::fields::valid_group) + g;
    if (!f_.exists(ds))
      throw Error(path() + ": " + ds + ": missing dataset (validity of the '" + g + "' fields)");
    const auto v = f_.read<uint8_t>(ds, bins());
    for (size_t q = 0; q < m.size(); ++q) m[q] = m[q] && v[q];
  }
  return m;
}

}  // namespace vc
