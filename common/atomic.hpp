// Atomic outputs: a stage writes "out.h5.tmp" and renames it at the end, so an interrupted
// stage never leaves a file that looks finished (docs/DESIGN.md §2).
#pragma once
#include <string>

namespace vc {

class AtomicOutput {
 public:
  explicit AtomicOutput(std::string final_path);
  ~AtomicOutput();  // removes the temporary file unless commit() was called
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  const std::string& tmp_path() const { return tmp_; }
  const std::string& final_path() const { return final_; }
  /// Renames the temporary file onto the final path (atomic on one file system).
  void commit();

 private:
  std::string final_, tmp_;
  bool committed_ = false;
};

}  // namespace vc
