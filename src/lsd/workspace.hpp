// Reusable buffers of one detection (shared by both implementations, see internal.hpp).
#pragma once

#include <cstdint>
#include <vector>

#include "dlsd/lsd/lsd.hpp"

namespace dlsd::lsd {

namespace detail {
struct Pt {
  int x, y;
};
}  // namespace detail

struct Workspace {
  std::vector<double> img, aux, scaled;  // input as double, x-filtered, sub-sampled
  std::vector<double> ang, mag;          // field used for growing (and for NFA by default)
  std::vector<double> nang, nmag;        // real-image field for grad_nfa
  std::vector<std::uint16_t> bins;
  std::vector<std::uint32_t> counts, list;
  std::vector<std::uint8_t> used;
  std::vector<detail::Pt> reg;
};

}  // namespace dlsd::lsd
