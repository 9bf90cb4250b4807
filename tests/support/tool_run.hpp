// Black-box helpers shared by every test area: run a tool of VANECELL_BIN_DIR as a user would,
// capture what it says, and make unique temporary paths (one prefix per test file, the pid
// keeps concurrent test binaries apart).
#pragma once
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace vc::testing {

/// /tmp/vanecell_<tag>_<pid>_<name>
inline std::string tmp_path(const std::string& tag, const std::string& name) {
  return "/tmp/vanecell_" + tag + "_" + std::to_string(getpid()) + "_" + name;
}
inline bool exists(const std::string& p) { return std::ifstream(p).good(); }
inline std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
inline std::string write_file(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
  return path;
}

struct Result {
  int code = -1;         // exit status (-1: did not exit normally)
  std::string err, out;  // what it wrote on stderr and stdout
};

/// Runs a shell command (one simple command; parenthesise a compound one); stdout and stderr
/// captured separately.
inline Result run_command(const std::string& command) {
  static int k = 0;
  const std::string ef = tmp_path("run", "cmd" + std::to_string(++k) + ".err");
  const std::string of = tmp_path("run", "cmd" + std::to_string(k) + ".out");
  const std::string cmd = command + " 2>" + ef + " >" + of;
  const int st = std::system(cmd.c_str());
  Result r;
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  r.err = slurp(ef);
  r.out = slurp(of);
  std::remove(ef.c_str());
  std::remove(of.c_str());
  return r;
}

/// Runs bin/<tool> with args; stdout and stderr captured separately.
inline Result run_tool(const std::string& tool, const std::string& args) {
  return run_command(std::string(VANECELL_BIN_DIR) + "/" + tool + " " + args);
}

inline long count_lines(const std::string& s) {
  long n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

/// Lines of s that contain `what` (e.g. "error:" or "warning:").
inline long lines_with(const std::string& s, const std::string& what) {
  long n = 0;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) n += l.find(what) != std::string::npos;
  return n;
}

}  // namespace vc::testing
