// Checks of an XDMF sidecar's text for the tests: well-formed XML, and every HDF DataItem
// naming a dataset that exists in the HDF5 file with as many values as its Dimensions say
// (ParaView itself: make check-paraview).
#pragma once
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "h5.hpp"

namespace vc::testing {

// A crude XML check: balanced tags, properly nested, one root, attributes quoted.
inline bool well_formed(const std::string& s, std::string* why) {
  std::vector<std::string> stack;
  int roots = 0;
  for (size_t k = 0; k < s.size();) {
    if (s[k] != '<') {
      ++k;
      continue;
    }
    const size_t e = s.find('>', k);
    if (e == std::string::npos) {
      *why = "unterminated tag";
      return false;
    }
    const std::string tag = s.substr(k + 1, e - k - 1);
    k = e + 1;
    if (tag.empty()) {
      *why = "empty tag";
      return false;
    }
    if (tag[0] == '?' || tag[0] == '!') continue;  // declaration, comment
    if (tag[0] == '/') {
      if (stack.empty() || stack.back() != tag.substr(1)) {
        *why = "mismatched </" + tag.substr(1) + ">";
        return false;
      }
      stack.pop_back();
      continue;
    }
    const bool self = tag.back() == '/';
    const std::string name = tag.substr(0, tag.find_first_of(" /"));
    size_t quotes = 0;
    for (char c : tag) quotes += c == '"';
    if (quotes % 2) {
      *why = "unbalanced quotes in <" + name + ">";
      return false;
    }
    if (stack.empty()) ++roots;
    if (!self) stack.push_back(name);
  }
  if (!stack.empty()) {
    *why = "unclosed <" + stack.back() + ">";
    return false;
  }
  if (roots != 1) {
    *why = "not exactly one root element";
    return false;
  }
  return true;
}
/// What is wrong with the HDF DataItems of a sidecar (empty: nothing): each must name
/// h5_name:/dataset of the file at h5_path, with Dimensions whose product is the dataset's size.
/// items (if given) gets the number of HDF DataItems.
inline std::vector<std::string> hdf_item_problems(const std::string& xdmf,
                                                  const std::string& h5_name,
                                                  const std::string& h5_path,
                                                  size_t* items = nullptr) {
  std::vector<std::string> bad;
  const std::regex item(
      R"re(<DataItem Dimensions="([0-9 ]+)"[^>]*Format="HDF">([^<:]+):([^<]+)</DataItem>)re");
  auto f = vc::h5::File::open(h5_path);
  size_t n = 0;
  for (auto it = std::sregex_iterator(xdmf.begin(), xdmf.end(), item); it != std::sregex_iterator();
       ++it, ++n) {
    const std::string dims = (*it)[1], file = (*it)[2], dset = (*it)[3];
    if (file != h5_name) bad.push_back(dset + ": names file " + file);
    if (!f.exists(dset)) {
      bad.push_back(dset + ": no such dataset");
      continue;
    }
    size_t want = 1, have = 1;
    std::istringstream in(dims);
    for (size_t d; in >> d;) want *= d;
    for (auto d : f.shape(dset)) have *= d;
    if (want != have)
      bad.push_back(dset + ": Dimensions \"" + dims + "\" for " + std::to_string(have) + " values");
  }
  if (items) *items = n;
  return bad;
}

}  // namespace vc::testing
