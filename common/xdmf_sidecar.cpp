#include "xdmf_sidecar.hpp"

#include <fstream>
#include <sstream>

#include "atomic.hpp"
#include "error.hpp"

namespace vc::xdmf {

std::string sidecar_path(const std::string& h5_path) {
  const std::string ext = ".h5";
  if (h5_path.size() > ext.size() &&
      h5_path.compare(h5_path.size() - ext.size(), ext.size(), ext) == 0)
    return h5_path.substr(0, h5_path.size() - ext.size()) + ".xdmf";
  return h5_path + ".xdmf";
}

std::string base_name(const std::string& path) {
  const auto slash = path.rfind('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

std::string escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '&')
      o += "&amp;";
    else if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '"')
      o += "&quot;";
    else
      o += c;
  }
  return o;
}

std::string hdf_item(const std::string& file, const std::string& dset,
                     const std::vector<size_t>& dims, const char* number_type, int precision,
                     int indent) {
  std::ostringstream o;
  o << std::string(static_cast<size_t>(indent), ' ') << "<DataItem Dimensions=\"";
  for (size_t k = 0; k < dims.size(); ++k) o << (k ? " " : "") << dims[k];
  o << "\" NumberType=\"" << number_type << "\" Precision=\"" << precision << "\" Format=\"HDF\">"
    << escape(file) << ":" << escape(dset) << "</DataItem>\n";
  return o.str();
}

void write_atomic(const std::string& path, const std::string& text) {
  AtomicOutput out(path);
  {
    std::ofstream f(out.tmp_path());
    f << text;
    f.close();
    if (!f) throw Error("cannot write " + out.tmp_path());
  }
  out.commit();
}

}  // namespace vc::xdmf
