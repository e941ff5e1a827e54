// Fork-join loops shared by every module (CPU engine, LSD, pseudo ground truth, refinement).
// Threads are spawned per call: the loops they split take at least tens of microseconds, the
// start costs ~50 us, so no pool and no mutable static state is kept. The caller's thread runs
// one share itself. The first exception a task throws is rethrown on the calling thread after
// every thread has joined (remaining dynamic items are skipped).
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace dlsd {

// threads > 0 as given; 0 (or less) = the hardware threads.
inline int resolve_threads(int threads) {
  if (threads > 0) return threads;
  const unsigned hc = std::thread::hardware_concurrency();
  return hc == 0 ? 1 : int(hc);
}

namespace detail {

// Runs work(t) for t in [0, nt) on nt threads (t = 0 on the caller's) and rethrows the first
// exception; on_error is called once per thrown exception (e.g. to stop a shared counter).
template <class Work, class OnError>
void fork_join(std::size_t nt, Work&& work, OnError&& on_error) {
  std::exception_ptr err;
  std::mutex m;
  auto guarded = [&](std::size_t t) {
    try {
      work(t);
    } catch (...) {
      std::lock_guard<std::mutex> lock(m);
      if (!err) err = std::current_exception();
      on_error();
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(nt > 0 ? nt - 1 : 0);
  for (std::size_t t = 1; t < nt; ++t) pool.emplace_back(guarded, t);
  guarded(0);
  for (auto& th : pool) th.join();
  if (err) std::rethrow_exception(err);
}

}  // namespace detail

// Static split: fn(begin, end, t) on min(threads, n) contiguous chunks of ceil(n / nt) items of
// [0, n), chunk t on thread t (per-thread scratch can be indexed by t). Runs inline for nt <= 1.
template <class Fn>
void parallel_chunks(int threads, std::size_t n, Fn&& fn) {
  const std::size_t nt = std::min(std::size_t(std::max(1, threads)), n);
  if (nt <= 1) {
    if (n > 0) fn(std::size_t(0), n, 0);
    return;
  }
  const std::size_t chunk = (n + nt - 1) / nt;
  detail::fork_join(
      nt,
      [&](std::size_t t) {
        const std::size_t b = t * chunk, e = std::min(n, b + chunk);
        if (b < e) fn(b, e, int(t));
      },
      [] {});
}

// Dynamic schedule: fn(i) for every i in [0, n), each thread taking `grain` consecutive items at
// a time from a shared counter (items of very different cost), on at most n / grain threads.
// Runs inline for one thread.
template <class Fn>
void parallel_dynamic(int n, int threads, int grain, Fn&& fn) {
  grain = std::max(1, grain);
  const int nt = std::clamp(threads, 1, std::max(1, n / grain));
  if (nt <= 1) {
    for (int i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<int> next{0};
  detail::fork_join(
      std::size_t(nt),
      [&](std::size_t) {
        for (int b; (b = next.fetch_add(grain)) < n;)
          for (int i = b, e = std::min(n, b + grain); i < e; ++i) fn(i);
      },
      [&] { next = n; });
}

// The CPU engine's kernels: chunks as parallel_chunks, inline when the work is small
// (n * cost_per_item < ~64k operations).
template <class Fn>
void parallel_for_t(int threads, std::size_t n, std::size_t cost_per_item, Fn&& fn) {
  parallel_chunks(n * cost_per_item < (std::size_t(1) << 16) ? 1 : threads, n, fn);
}
template <class Fn>
void parallel_for(int threads, std::size_t n, std::size_t cost_per_item, Fn&& fn) {
  parallel_for_t(threads, n, cost_per_item, [&fn](std::size_t b, std::size_t e, int) { fn(b, e); });
}

// Row bands of an image of n rows: fn(begin, end) on contiguous bands of at least 16 rows.
template <class Fn>
void parallel_bands(int n, int threads, Fn&& fn) {
  if (n <= 0) return;
  parallel_chunks(std::clamp(threads, 1, std::max(1, n / 16)), std::size_t(n),
                  [&fn](std::size_t b, std::size_t e, int) { fn(int(b), int(e)); });
}

}  // namespace dlsd
