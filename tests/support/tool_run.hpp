// Black-box helpers shared by every test area: run a tool of VANECELL_BIN_DIR as a user would
// (or start it in the background, to signal or kill it mid-run), capture what it says, and make
// unique temporary paths (one prefix per test file, the pid keeps concurrent test binaries
// apart).
#pragma once
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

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

/// Starts a shell command in the background (prefix it with exec for its pid to be the tool's):
/// the child's pid, or -1 where fork fails.
inline pid_t spawn(const std::string& command) {
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

/// Polls ready() every `poll` until it holds or `limit` has passed since the call.
template <class Ready>
void wait_until(Ready ready, std::chrono::seconds limit, std::chrono::milliseconds poll) {
  const auto t0 = std::chrono::steady_clock::now();
  while (!ready() && std::chrono::steady_clock::now() - t0 < limit)
    std::this_thread::sleep_for(poll);
}

/// Sends sig to the child pid and reaps it: its wait status.
inline int end_child(pid_t pid, int sig) {
  kill(pid, sig);
  int status = 0;
  waitpid(pid, &status, 0);
  return status;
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
