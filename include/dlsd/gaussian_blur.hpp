// Separable Gaussian blur of an 8-bit image to float, shared by the detection (the image
// gradient that validates segments) and the gradient fit of refinement. No dependencies.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "dlsd/image.hpp"

namespace dlsd {

// Kernel exp(-i^2 / (2 sigma^2)) on |i| <= max(1, ceil(3 sigma)), normalized to sum 1; borders
// replicated. sigma <= 0 returns the image converted to float, unchanged.
inline Image<float> gaussian_blur(ImageView<const std::uint8_t> gray, double sigma) {
  const int W = gray.width, H = gray.height;
  Image<float> src(W, H);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) src(x, y) = float(gray(x, y));
  if (!(sigma > 0)) return src;
  const int R = std::max(1, int(std::ceil(3 * sigma)));
  std::vector<float> k(std::size_t(2 * R + 1));
  double sum = 0;
  for (int i = -R; i <= R; ++i)
    sum += k[std::size_t(i + R)] = float(std::exp(-0.5 * i * i / (sigma * sigma)));
  for (float& v : k) v = float(v / sum);
  Image<float> tmp(W, H), out(W, H);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      float s = 0;
      for (int i = -R; i <= R; ++i) s += k[std::size_t(i + R)] * src(std::clamp(x + i, 0, W - 1), y);
      tmp(x, y) = s;
    }
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      float s = 0;
      for (int i = -R; i <= R; ++i) s += k[std::size_t(i + R)] * tmp(x, std::clamp(y + i, 0, H - 1));
      out(x, y) = s;
    }
  return out;
}

}  // namespace dlsd
