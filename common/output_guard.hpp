// Outputs claimed before any computation (docs/DESIGN.md §10 "Errors and robustness"):
// every file a tool will write is checked for writability (its folder exists and accepts a
// new file: "<out>.tmp" is created and removed) and locked against a second process writing
// the same output (flock on "<out>.lock", which holds the pid and command line of its
// holder). The lock is released and its file removed when the claim ends, also when a
// signal ends the process (signals.hpp); a lock file left by a killed process is not locked
// and is taken over.
#pragma once
#include <initializer_list>
#include <string>
#include <vector>

namespace vc {

class OutputClaim {
 public:
  OutputClaim() = default;
  /// Claims every non-empty path (throws vc::Error naming the first that cannot be claimed).
  OutputClaim(std::initializer_list<std::string> paths);
  ~OutputClaim();
  OutputClaim(const OutputClaim&) = delete;
  OutputClaim& operator=(const OutputClaim&) = delete;

  /// Claims one more output; an empty path is ignored.
  void add(const std::string& path);
  /// Releases every lock now (and removes the lock files).
  void release();

 private:
  struct Held {
    std::string path, lock;
    int fd;
  };
  std::vector<Held> held_;
};

/// Name of the lock file of an output.
inline std::string lock_path(const std::string& out) { return out + ".lock"; }

}  // namespace vc
