// Minimal fork-join helper for the elementwise loops of the CPU engine (GEMMs thread inside
// OpenBLAS). Spawning a thread per call costs tens of microseconds, negligible next to the
// megapixel loops it splits, so no persistent pool is kept (no mutable statics either).
#pragma once

#include <algorithm>
#include <cstddef>
#include <thread>
#include <vector>

namespace dlsd::cpu {

int num_threads();

// Calls fn(begin, end) on disjoint chunks of [0, n) on up to num_threads() threads; runs inline
// when the work is small (n * cost_per_item < ~64k operations).
template <class Fn>
void parallel_for(std::size_t n, std::size_t cost_per_item, Fn&& fn) {
  std::size_t nt = std::size_t(std::max(1, num_threads()));
  if (n * cost_per_item < (std::size_t(1) << 16)) nt = 1;
  nt = std::min(nt, n);
  if (nt <= 1) {
    if (n > 0) fn(std::size_t(0), n);
    return;
  }
  std::vector<std::thread> pool;
  pool.reserve(nt - 1);
  const std::size_t chunk = (n + nt - 1) / nt;
  for (std::size_t t = 1; t < nt; ++t) {
    const std::size_t b = t * chunk, e = std::min(n, b + chunk);
    if (b < e) pool.emplace_back([&fn, b, e] { fn(b, e); });
  }
  fn(std::size_t(0), std::min(n, chunk));
  for (auto& th : pool) th.join();
}

}  // namespace dlsd::cpu
