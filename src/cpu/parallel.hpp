// Minimal fork-join helper for the CPU engine. Spawning a thread per call costs tens of
// microseconds, negligible next to the loops it splits, so no persistent pool (and no mutable
// static) is kept. The thread count is always passed by the caller.
#pragma once

#include <algorithm>
#include <cstddef>
#include <thread>
#include <vector>

namespace dlsd::cpu {

// Calls fn(begin, end, thread_index) on disjoint chunks of [0, n) on up to `threads` threads;
// runs inline when the work is small (n * cost_per_item < ~64k operations).
template <class Fn>
void parallel_for_t(int threads, std::size_t n, std::size_t cost_per_item, Fn&& fn) {
  std::size_t nt = std::size_t(std::max(1, threads));
  if (n * cost_per_item < (std::size_t(1) << 16)) nt = 1;
  nt = std::min(nt, n);
  if (nt <= 1) {
    if (n > 0) fn(std::size_t(0), n, 0);
    return;
  }
  std::vector<std::thread> pool;
  pool.reserve(nt - 1);
  const std::size_t chunk = (n + nt - 1) / nt;
  for (std::size_t t = 1; t < nt; ++t) {
    const std::size_t b = t * chunk, e = std::min(n, b + chunk);
    if (b < e) pool.emplace_back([&fn, b, e, t] { fn(b, e, int(t)); });
  }
  fn(std::size_t(0), std::min(n, chunk), 0);
  for (auto& th : pool) th.join();
}

template <class Fn>
void parallel_for(int threads, std::size_t n, std::size_t cost_per_item, Fn&& fn) {
  parallel_for_t(threads, n, cost_per_item, [&fn](std::size_t b, std::size_t e, int) { fn(b, e); });
}

}  // namespace dlsd::cpu
