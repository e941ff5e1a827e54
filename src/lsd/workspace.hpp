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
struct OrderBuffers {  // pseudo-ordering scratch
  std::vector<std::uint32_t> col_start, bin_start, by_col;
  std::vector<std::uint16_t> bin;
};
}  // namespace detail

struct Workspace {
  std::vector<double> img, aux, scaled;  // input as double, x-filtered, sub-sampled
  std::vector<double> ang, mag;          // field used for growing (and for NFA by default)
  std::vector<double> unit;              // its level-line unit vectors (cos, sin)
  std::vector<double> nang, nmag;        // real-image field for grad_nfa
  detail::OrderBuffers order;
  std::vector<std::uint32_t> list;
  std::vector<std::uint8_t> used;
  std::vector<detail::Pt> reg;
};

}  // namespace dlsd::lsd
