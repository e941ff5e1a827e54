#include "dlsd/cpu/host_arena.hpp"

#include <sys/mman.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "dlsd/error.hpp"

namespace dlsd::cpu {

namespace {
constexpr std::size_t kHugePage = std::size_t(2) << 20;
}

HostArena::~HostArena() {
  release();
}

void HostArena::release() {
  if (base_) munmap(base_, bytes_);
  base_ = nullptr;
  bytes_ = 0;
}

float* HostArena::reserve(std::size_t bytes) {
  if (bytes <= bytes_) return static_cast<float*>(base_);
  release();
  const std::size_t size = (bytes + kHugePage - 1) / kHugePage * kHugePage;
  void* p = mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED)
    fail(ErrorKind::Device, "cpu engine: cannot map " + std::to_string(size >> 20) +
                                " MiB for activations: " + std::strerror(errno));
#ifdef MADV_HUGEPAGE
  madvise(p, size, MADV_HUGEPAGE);  // advice only: without THP the pages stay 4 KiB
#endif
  base_ = p;
  bytes_ = size;
  return static_cast<float*>(base_);
}

}  // namespace dlsd::cpu
