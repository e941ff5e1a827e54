// One block of host memory, obtained from the kernel once and reused (the planned activations,
// the direct kernel's padded input): anonymous mmap (pages arrive zeroed, so nothing is
// zero-filled by hand) advised for transparent huge pages, which cuts the page faults of first
// touch by 512x and the TLB misses of strided reads where the kernel allows it. It only grows; a
// larger request replaces it.
#pragma once

#include <cstddef>
#include <utility>

namespace dlsd::cpu {

class HostArena {
 public:
  HostArena() = default;
  ~HostArena();
  HostArena(const HostArena&) = delete;
  HostArena& operator=(const HostArena&) = delete;
  HostArena(HostArena&& o) noexcept
      : base_(std::exchange(o.base_, nullptr)), bytes_(std::exchange(o.bytes_, 0)) {}
  HostArena& operator=(HostArena&& o) noexcept {
    if (this != &o) {
      release();
      base_ = std::exchange(o.base_, nullptr);
      bytes_ = std::exchange(o.bytes_, 0);
    }
    return *this;
  }

  // At least `bytes`, 2 MiB aligned; the contents are unspecified after a growth.
  float* reserve(std::size_t bytes);
  std::size_t capacity() const { return bytes_; }
  void release();

 private:
  void* base_ = nullptr;
  std::size_t bytes_ = 0;
};

}  // namespace dlsd::cpu
