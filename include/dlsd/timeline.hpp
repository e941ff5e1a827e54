// Timelines of batch work (`deeplsd bench`): named intervals on the host's steady clock, so that
// host stages and device work (GPU timestamps mapped to that clock) can be compared.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace dlsd {

// [begin_ns, end_ns) in nanoseconds of std::chrono::steady_clock (CLOCK_MONOTONIC on Linux).
struct TimeSpan {
  std::string name;
  std::int64_t begin_ns = 0, end_ns = 0;
  double ms() const { return double(end_ns - begin_ns) * 1e-6; }
};

inline std::int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace dlsd
