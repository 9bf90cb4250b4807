// A scratch array of doubles on anonymous pages of its own (mmap), for a large buffer that is
// rewritten in full before every use: release() hands its pages back to the kernel between
// uses, which a std::vector on the C heap cannot do reliably (freed heap memory stays resident
// until the allocator trims it, and glibc's mmap threshold moves with what was freed before).
// The engine's per-row records (Engine::hot_, 96 bytes per row) are released while a
// snapshot is written, the moment the run's resident set peaks (docs/DESIGN.md §5).
#pragma once
#include <sys/mman.h>

#include <cstddef>
#include <new>
#include <utility>

namespace vc::sim {

class PageArray {
 public:
  PageArray() = default;
  ~PageArray() { unmap(); }
  PageArray(const PageArray&) = delete;
  PageArray& operator=(const PageArray&) = delete;
  PageArray(PageArray&& o) noexcept
      : p_(std::exchange(o.p_, nullptr)),
        n_(std::exchange(o.n_, 0)),
        bytes_(std::exchange(o.bytes_, 0)) {}
  PageArray& operator=(PageArray&& o) noexcept {
    if (this != &o) {
      unmap();
      p_ = std::exchange(o.p_, nullptr);
      n_ = std::exchange(o.n_, 0);
      bytes_ = std::exchange(o.bytes_, 0);
    }
    return *this;
  }

  /// Page-aligned (so 64-byte aligned); nullptr while empty.
  double* data() const { return p_; }
  /// At least n doubles; the contents are lost when it grows, kept otherwise.
  void reserve(size_t n) {
    if (n <= n_) return;
    unmap();
    const size_t bytes = n * sizeof(double);
    void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    p_ = static_cast<double*>(p);
    n_ = n;
    bytes_ = bytes;
  }
  /// The pages go back to the kernel; the size stays, and the next write to a page gets a
  /// fresh zero page (Linux MADV_DONTNEED on a private anonymous mapping).
  void release() {
    if (p_) madvise(p_, bytes_, MADV_DONTNEED);
  }

 private:
  void unmap() {
    if (p_) munmap(p_, bytes_);
    p_ = nullptr;
    n_ = bytes_ = 0;
  }
  double* p_ = nullptr;
  size_t n_ = 0, bytes_ = 0;
};

}  // namespace vc::sim
