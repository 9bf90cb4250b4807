// Shared helpers of the extremes suite (tests/extremes): running a tool from VANECELL_BIN_DIR
// and capturing its stderr, unique temp paths, file checks, and the checks every extreme case
// ends with (finite numbers, a one-line error, no half-written file).
#pragma once
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/tool_run.hpp"

// Measured numbers of docs/LIMITS.md: printed when VANECELL_EXTREMES_VERBOSE is set.
#define VERBOSE(...)                                                        \
  do {                                                                      \
    if (std::getenv("VANECELL_EXTREMES_VERBOSE")) std::printf(__VA_ARGS__); \
  } while (0)

namespace vc::extremes {

using vc::testing::count_lines;
using vc::testing::exists;
using vc::testing::lines_with;
using vc::testing::Result;
using vc::testing::run_tool;
using vc::testing::slurp;

inline std::string tmp(const std::string& name) { return vc::testing::tmp_path("ext", name); }
inline std::string write_file(const std::string& name, const std::string& text) {
  return vc::testing::write_file(tmp(name), text);
}

inline bool all_finite(const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

}  // namespace vc::extremes
