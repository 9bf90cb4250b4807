#include "simulate/run/xdmf.hpp"

#include <sstream>

#include "h5.hpp"
#include "layout.hpp"
#include "provenance.hpp"
#include "simulate/run/io.hpp"
#include "xdmf_sidecar.hpp"

namespace vc::sim {

namespace L = vc::layout::samples;

std::string xdmf_path(const std::string& h5_path) { return xdmf::sidecar_path(h5_path); }

namespace {
// Snapshot s of a [S,N,3] set as a slab (the XDMF reader only): start (s,0,0), count (1,N,3).
std::string slab(const std::string& file, const char* dset, size_t s, size_t S, size_t N) {
  std::ostringstream o;
  o << "          <DataItem ItemType=\"HyperSlab\" Dimensions=\"1 " << N
    << " 3\" Type=\"HyperSlab\">\n"
    << "            <DataItem Dimensions=\"3 3\" NumberType=\"UInt\" Format=\"XML\">" << s
    << " 0 0 1 1 1 1 " << N << " 3</DataItem>\n"
    << xdmf::hdf_item(file, dset, {S, N, 3}, "Float", 8, 12) << "          </DataItem>\n";
  return o.str();
}
}  // namespace

std::string xdmf_text(const std::string& h5_name, size_t S, size_t N,
                      const std::vector<double>& times, bool views) {
  const std::string& f = h5_name;
  auto snapshot_set = [&](size_t s, const char* set) {
    return views
               ? xdmf::hdf_item(f, snapshot_view(static_cast<long>(s), set), {N, 3}, "Float", 8, 10)
               : slab(f, set, s, S, N);
  };
  std::ostringstream o;
  o.precision(17);
  o << "<?xml version=\"1.0\" ?>\n"
    << "<!-- vanecell particle snapshots of " << xdmf::escape(f)
    << ": open in ParaView (any of its XDMF readers) -->\n"
    << "<Xdmf Version=\"3.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n"
    << "  <Domain>\n"
    << "    <Grid Name=\"snapshots\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (size_t s = 0; s < S; ++s) {
    // (the rows are in id order, so /particles/id is 0..N-1: the vertex of each row)
    o << "      <Grid Name=\"snapshot_" << s << "\" GridType=\"Uniform\">\n"
      << "        <Time Value=\"" << times[s] << "\"/>\n"
      << "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << N
      << "\" NodesPerElement=\"1\">\n"
      << xdmf::hdf_item(f, L::id, {N}, "Int", 8, 10) << "        </Topology>\n"
      << "        <Geometry GeometryType=\"XYZ\">\n"
      << snapshot_set(s, L::position) << "        </Geometry>\n";
    for (const char* set : {L::velocity, L::angular_velocity})
      o << "        <Attribute Name=\"" << (set == L::velocity ? "velocity" : "angular_velocity")
        << "\" AttributeType=\"Vector\" Center=\"Node\">\n"
        << snapshot_set(s, set) << "        </Attribute>\n";
    o << "        <Attribute Name=\"radius\" AttributeType=\"Scalar\" Center=\"Node\">\n"
      << xdmf::hdf_item(f, L::radius, {N}, "Float", 8, 10) << "        </Attribute>\n"
      << "        <Attribute Name=\"id\" AttributeType=\"Scalar\" Center=\"Node\">\n"
      << xdmf::hdf_item(f, L::id, {N}, "Int", 8, 10) << "        </Attribute>\n"
      << "      </Grid>\n";
  }
  o << "    </Grid>\n  </Domain>\n</Xdmf>\n";
  return o.str();
}

std::string write_xdmf(const std::string& h5_path) {
  size_t S, N;
  std::vector<double> t;
  bool views;
  {
    h5::File f = h5::File::open(h5_path);
    require_schema(f, L::schema);
    const auto sh = f.shape(L::position);
    if (sh.size() != 3 || sh[2] != 3) f.fail(L::position, "unexpected shape");
    S = sh[0];
    N = sh[1];
    t = f.read<double>(L::time, {S});
    views = f.exists(L::snapshot_views);
  }
  const std::string path = xdmf_path(h5_path);
  xdmf::write_atomic(path, xdmf_text(xdmf::base_name(h5_path), S, N, t, views));
  return path;
}

}  // namespace vc::sim
