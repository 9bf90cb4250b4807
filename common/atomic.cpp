#include "atomic.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "error.hpp"
#include "signals.hpp"

namespace vc {

AtomicOutput::AtomicOutput(std::string final_path)
    : final_(std::move(final_path)), tmp_(final_ + ".tmp") {
  if (final_.empty()) throw Error("empty output path");
  std::remove(tmp_.c_str());
  signals::track(tmp_);  // a signal that ends the process removes it
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) std::remove(tmp_.c_str());
  signals::untrack(tmp_);
}

void AtomicOutput::commit() {
  if (std::rename(tmp_.c_str(), final_.c_str()) != 0)
    throw Error("cannot rename " + tmp_ + " to " + final_ + ": " + std::strerror(errno));
  committed_ = true;
}

}  // namespace vc
