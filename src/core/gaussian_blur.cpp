#include "dlsd/gaussian_blur.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace dlsd {
namespace {

// The taps exp(-i^2 / (2 sigma^2)), |i| <= max(1, ceil(3 sigma)), normalized to sum 1 (sigma > 0).
std::vector<float> kernel(double sigma) {
  const int R = std::max(1, int(std::ceil(3 * sigma)));
  std::vector<float> k(std::size_t(2 * R + 1));
  double sum = 0;
  for (int i = -R; i <= R; ++i)
    sum += k[std::size_t(i + R)] = float(std::exp(-0.5 * i * i / (sigma * sigma)));
  for (float& v : k) v = float(v / sum);
  return k;
}

}  // namespace

double gaussian_step_gain(double sigma) {
  if (!(sigma > 0)) return 1.0;
  const std::vector<float> k = kernel(sigma);
  return double(k[k.size() / 2]);
}

// target_clones: GCC and Clang build the function for AVX2 (8 floats a register) and for the
// baseline and pick one when the program loads. No FMA is enabled, so products and sums round
// as in the baseline build.
[[gnu::target_clones("avx2", "default")]] Image<float> gaussian_blur(ImageView<const std::uint8_t> gray,
                                                                     double sigma) {
  const int W = gray.width, H = gray.height;
  Image<float> out(W, H);
  if (!(sigma > 0)) {
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) out(x, y) = float(gray(x, y));
    return out;
  }
  const std::vector<float> k = kernel(sigma);
  const int n = int(k.size()), R = n / 2;
  std::vector<float> pad(std::size_t(W + 2 * R)), ring(std::size_t(n) * W);
  std::vector<int> held(std::size_t(n), -1);  // the source row in each ring slot
  // Row sy filtered along x, in slot sy mod n (the rows one output row reads are distinct mod n).
  auto xrow = [&](int sy) {
    float* o = ring.data() + std::size_t(sy % n) * W;
    if (held[std::size_t(sy % n)] == sy) return o;
    held[std::size_t(sy % n)] = sy;
    const std::uint8_t* g = gray.row(sy);
    // The row with R replicated border pixels on each side.
    std::fill(pad.begin(), pad.begin() + R, float(g[0]));
    for (int x = 0; x < W; ++x) pad[std::size_t(R + x)] = float(g[x]);
    std::fill(pad.begin() + R + W, pad.end(), float(g[W - 1]));
    std::fill(o, o + W, 0.0f);
    for (int i = 0; i < n; ++i) {
      const float ki = k[std::size_t(i)], *p = pad.data() + i;
      for (int x = 0; x < W; ++x) o[x] += ki * p[x];
    }
    return o;
  };
  for (int y = 0; y < H; ++y) {
    float* o = &out(0, y);
    for (int i = 0; i < n; ++i) {
      const float ki = k[std::size_t(i)], *t = xrow(std::clamp(y + i - R, 0, H - 1));
      for (int x = 0; x < W; ++x) o[x] += ki * t[x];
    }
  }
  return out;
}

}  // namespace dlsd
