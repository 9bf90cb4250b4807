#include "fault.hpp"

#include <atomic>
#include <cstdlib>

namespace vc::fault {

bool write_fails() {
  static const long target = [] {
    const char* v = std::getenv("VANECELL_FAIL_WRITE");
    return v ? std::atol(v) : 0L;
  }();
  static std::atomic<long> count{0};
  if (target <= 0) return false;
  return ++count == target;
}

}  // namespace vc::fault
