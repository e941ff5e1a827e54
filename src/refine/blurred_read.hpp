// The central differences of a blurred image, computed where they are read (internal to
// dlsd_refine: the gradient fit and the end extension read the detector's blurred image so, and
// make no gradient plane).
#pragma once

#include <algorithm>

#include "dlsd/image.hpp"

namespace dlsd::refine {

struct BlurredRead {
  ImageView<const float> I;
  int width() const { return I.width; }
  int height() const { return I.height; }
  // Inside the image the difference is halved by a multiply: d / 2 and d * 0.5 are the same
  // exact value, so they round alike (no division in the fit's inner loop).
  float gx(int x, int y) const {
    if (x > 0 && x < I.width - 1) return (I(x + 1, y) - I(x - 1, y)) * 0.5f;
    const int xl = std::max(x - 1, 0), xr = std::min(x + 1, I.width - 1);
    return xr > xl ? (I(xr, y) - I(xl, y)) / float(xr - xl) : 0.0f;
  }
  float gy(int x, int y) const {
    if (y > 0 && y < I.height - 1) return (I(x, y + 1) - I(x, y - 1)) * 0.5f;
    const int yu = std::max(y - 1, 0), yd = std::min(y + 1, I.height - 1);
    return yd > yu ? (I(x, yd) - I(x, yu)) / float(yd - yu) : 0.0f;
  }
};

}  // namespace dlsd::refine
