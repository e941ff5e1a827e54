// The network's two output fields (deeplsd-facts.md section 1), in the dependency-free core so
// that the detector facade can hand them out without exposing the network engines.
#pragma once

#include "dlsd/image.hpp"

namespace dlsd {

// DF in pixels (0, r], AF in radians (0, pi) (direction of the nearest line, atan2(dy, dx) with
// y down, modulo pi), both at the resolution the network ran at.
struct Fields {
  Image<float> df;
  Image<float> af;
};

}  // namespace dlsd
