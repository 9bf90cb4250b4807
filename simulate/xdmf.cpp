#include "xdmf.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "error.hpp"
#include "h5.hpp"
#include "layout.hpp"
#include "provenance.hpp"

namespace vc::sim {

namespace L = vc::layout::samples;

std::string xdmf_path(const std::string& h5_path) {
  const std::string ext = ".h5";
  if (h5_path.size() > ext.size() &&
      h5_path.compare(h5_path.size() - ext.size(), ext.size(), ext) == 0)
    return h5_path.substr(0, h5_path.size() - ext.size()) + ".xdmf";
  return h5_path + ".xdmf";
}

namespace {
// Snapshot s of a [S,N,3] dataset: start (s,0,0), stride 1, count (1,N,3).
void slab(std::ostream& o, const std::string& file, const char* dset, size_t s, size_t S,
          size_t N) {
  o << "        <DataItem ItemType=\"HyperSlab\" Dimensions=\"1 " << N
    << " 3\" Type=\"HyperSlab\">\n"
    << "          <DataItem Dimensions=\"3 3\" NumberType=\"UInt\" Format=\"XML\">" << s
    << " 0 0 1 1 1 1 " << N << " 3</DataItem>\n"
    << "          <DataItem Dimensions=\"" << S << " " << N
    << " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << file << ":" << dset
    << "</DataItem>\n"
    << "        </DataItem>\n";
}
// XML-escape a file name (it sits in element text).
std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '&')
      o += "&amp;";
    else if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else
      o += c;
  }
  return o;
}
}  // namespace

std::string xdmf_text(const std::string& h5_name, size_t S, size_t N,
                      const std::vector<double>& times) {
  const std::string f = esc(h5_name);
  std::ostringstream o;
  o.precision(17);
  o << "<?xml version=\"1.0\" ?>\n"
    << "<!-- vanecell particle snapshots: open in ParaView (Xdmf3 reader); data in " << f
    << " -->\n"
    << "<Xdmf Version=\"3.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n"
    << "  <Domain>\n"
    << "    <Grid Name=\"snapshots\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (size_t s = 0; s < S; ++s) {
    o << "      <Grid Name=\"snapshot_" << s << "\" GridType=\"Uniform\">\n"
      << "        <Time Value=\"" << times[s] << "\"/>\n"
      << "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << N
      << "\" NodesPerElement=\"1\"/>\n"
      << "        <Geometry GeometryType=\"XYZ\">\n";
    slab(o, f, L::position, s, S, N);
    o << "        </Geometry>\n";
    for (const char* a : {"velocity", "angular_velocity"}) {
      o << "        <Attribute Name=\"" << a << "\" AttributeType=\"Vector\" Center=\"Node\">\n";
      slab(o, f, a[0] == 'v' ? L::velocity : L::angular_velocity, s, S, N);
      o << "        </Attribute>\n";
    }
    o << "        <Attribute Name=\"radius\" AttributeType=\"Scalar\" Center=\"Node\">\n"
      << "          <DataItem Dimensions=\"" << N
      << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << f << ":" << L::radius
      << "</DataItem>\n"
      << "        </Attribute>\n"
      << "        <Attribute Name=\"id\" AttributeType=\"Scalar\" Center=\"Node\">\n"
      << "          <DataItem Dimensions=\"" << N
      << "\" NumberType=\"UInt\" Precision=\"8\" Format=\"HDF\">" << f << ":" << L::id
      << "</DataItem>\n"
      << "        </Attribute>\n"
      << "      </Grid>\n";
  }
  o << "    </Grid>\n  </Domain>\n</Xdmf>\n";
  return o.str();
}

std::string write_xdmf(const std::string& h5_path) {
  size_t S, N;
  std::vector<double> t;
  {
    h5::File f = h5::File::open(h5_path);
    require_schema(f, L::schema);
    const auto sh = f.shape(L::position);
    if (sh.size() != 3 || sh[2] != 3) f.fail(L::position, "unexpected shape");
    S = sh[0];
    N = sh[1];
    t = f.read<double>(L::time, {S});
  }
  const auto slash = h5_path.rfind('/');
  const std::string name = slash == std::string::npos ? h5_path : h5_path.substr(slash + 1);
  const std::string path = xdmf_path(h5_path), tmp = path + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) throw Error("cannot write " + tmp);
    out << xdmf_text(name, S, N, t);
    out.close();
    if (!out) throw Error("cannot write " + tmp);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw Error("cannot rename " + tmp + " to " + path + ": " + std::strerror(errno));
  return path;
}

}  // namespace vc::sim
