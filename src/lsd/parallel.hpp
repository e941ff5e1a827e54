// Minimal fork-join over row bands (threads are spawned per call: the stages it serves take
// milliseconds, so the ~50 us start cost does not matter and no pool state is kept).
#pragma once

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

namespace dlsd::lsd::detail {

// Calls fn(begin, end) on [0, n) split into `threads` contiguous bands.
template <class Fn>
void parallel_bands(int n, int threads, Fn&& fn) {
  threads = std::clamp(threads, 1, std::max(1, n / 16));
  if (threads <= 1) {
    fn(0, n);
    return;
  }
  std::vector<std::jthread> pool;
  pool.reserve(std::size_t(threads - 1));
  const int step = (n + threads - 1) / threads;
  for (int t = 1; t < threads; ++t) {
    const int b = t * step, e = std::min(n, b + step);
    if (b < e) pool.emplace_back([&fn, b, e] { fn(b, e); });
  }
  fn(0, std::min(n, step));
}

// Calls fn(i) for i in [0, n) on `threads` threads taking chunks of `chunk` items in turn
// (work items of very different cost).
template <class Fn>
void parallel_dynamic(int n, int threads, int chunk, Fn&& fn) {
  threads = std::clamp(threads, 1, std::max(1, n / chunk));
  if (threads <= 1) {
    for (int i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<int> next{0};
  auto worker = [&] {
    for (int b; (b = next.fetch_add(chunk)) < n;)
      for (int i = b, e = std::min(n, b + chunk); i < e; ++i) fn(i);
  };
  std::vector<std::jthread> pool;
  pool.reserve(std::size_t(threads - 1));
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
}

}  // namespace dlsd::lsd::detail
