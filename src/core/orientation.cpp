#include "dlsd/fields/orientation.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "dlsd/error.hpp"

namespace dlsd::fields {
namespace {

constexpr double kPi = std::numbers::pi;

// min(|d|, 2 pi - |d|) for d in (-2 pi, 2 pi): the circular distance used by preprocess_angle.
double circ(double d) {
  d = std::fabs(d);
  return std::min(d, 2 * kPi - d);
}

// Python's modulo for a positive period (result in [0, m)). For |a| < m, fmod(a, m) is a
// itself, so the common case needs no division (same result, bit for bit).
double pymod(double a, double m) {
  double r = a >= 0 && a < m ? a : a < 0 && a > -m ? a : std::fmod(a, m);
  if (r < 0) r += m;
  return r >= m ? 0.0 : r;
}

// The image gradient at column c of row b (bu: the row above, or null): backward 2x2
// differences of the blurred image, doubled (facts 3.2: row 0 uses the first term only, column
// 0 has dx = 0; dy symmetric). Halving them is exact, so their angle is the reference's.
void gradient_at(const std::uint8_t* b, const std::uint8_t* bu, int c, float& dx, float& dy) {
  dx = 0, dy = 0;
  if (c > 0) dx = float(b[c] - b[c - 1]);
  if (c > 0 && bu) dx += float(bu[c] - bu[c - 1]);
  if (bu) dy = float(b[c] - bu[c]);
  if (bu && c > 0) dy += float(b[c - 1] - bu[c - 1]);
}

// preprocess_angle of one pixel: the gradient direction g (modulo pi, in [0, pi)) oriented to
// the image gradient angle t (theta = g or g - pi), then as the level-line angle
// mod(theta - pi/2, 2 pi) in [0, 2 pi).
double keep_or_flip(double g, double t) {
  // Keep g when it is strictly closer to the image gradient than g - pi (ties -> g - pi).
  return circ(t - g) < circ(t - g + kPi) ? g : g - kPi;
}
float level_line(double theta) {
  // Values just below 2 pi round up to 2 pi in float: fold them onto 0 to keep [0, 2 pi).
  const float v = float(pymod(theta - kPi / 2, 2 * kPi));
  return v >= float(2 * kPi) ? 0.0f : v;
}

// sin and cos of h in [-pi/2, pi/2] by their Taylor polynomials to h^13 and h^14 (truncation
// error below 1e-9; rounding adds about 1e-15), evaluated by Estrin's scheme in y = h^2: a
// dependency chain of four multiply-add steps instead of Horner's seven, which bound the
// vectorised loop below. T is double or a vector of doubles (the same operations per lane).
template <class T>
[[gnu::always_inline]] inline void sincos_poly(const T& h, T& s, T& c) {
  const T y = h * h, y2 = y * y, y4 = y2 * y2;
  // sin h / h = 1 - y/3! + y^2/5! - y^3/7! + y^4/9! - y^5/11! + y^6/13!
  const T s01 = 1.0 - y * (1 / 6.0), s23 = 1 / 120.0 - y * (1 / 5040.0);
  const T s45 = 1 / 362880.0 - y * (1 / 39916800.0);
  s = h * ((s01 + y2 * s23) + y4 * (s45 + y2 * (1 / 6227020800.0)));
  // cos h = 1 - y/2! + y^2/4! - y^3/6! + y^4/8! - y^5/10! + y^6/12! - y^7/14!
  const T c01 = 1.0 - y * 0.5, c23 = 1 / 24.0 - y * (1 / 720.0);
  const T c45 = 1 / 40320.0 - y * (1 / 3628800.0), c67 = 1 / 479001600.0 - y * (1 / 87178291200.0);
  c = (c01 + y2 * c23) + y4 * (c45 + y2 * c67);
}

// keep_or_flip(g, atan2(dy, dx)) without the atan2 where the answer is clear. g is kept when
// the angle between it and the gradient (dx, dy) is below pi/2, i.e. when
// n = dx cos g + dy sin g > 0. The float atan2 is within 2 ulp (5e-7 rad) of the true angle and
// the polynomial within 1e-9, so where |n| > 4e-6 (|dx| + |dy|) the sign of n is the answer of
// the reference's comparison; closer to the tie (and for a zero gradient, whose atan2 is 0) the
// comparison itself decides. Same result, bit for bit, as atan2 everywhere (test_orientation).
double dot_with_direction(double g, float dx, float dy) {
  double s, c;
  sincos_poly(g - kPi / 2, s, c);  // cos g = -sin(g - pi/2), sin g = cos(g - pi/2)
  return -double(dx) * s + double(dy) * c;
}
double orient(double g, float dx, float dy, double n) {
  if (dx == 0 && dy == 0) return keep_or_flip(g, 0.0);
  if (std::fabs(n) > 4e-6 * (std::fabs(dx) + std::fabs(dy))) return n > 0 ? g : g - kPi;
  return keep_or_flip(g, std::atan2(dy * 0.5f, dx * 0.5f));
}

// One row, four pixels at a time with GCC vector extensions: the same IEEE operations in the
// same order as the scalar functions above (the file is compiled without contraction, C++20
// without GNU extensions, so no multiply-add is fused), hence the same bits. A group whose
// pixels leave the common case (an AF outside [0, pi), a near-tie that needs the atan2) goes
// through the scalar functions. Compiled twice: AVX2 (4 doubles a register) and the baseline.
// The helpers taking and returning V4 are always inlined, in this file only: the ABI note of
// -Wpsabi (AVX vectors returned without AVX enabled) does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"
typedef double V4 __attribute__((vector_size(32)));
typedef float F4 __attribute__((vector_size(16)));
typedef long long M4 __attribute__((vector_size(32)));  // lane masks: -1 or 0

[[gnu::always_inline]] inline V4 vabs(const V4& v) {
  return v < 0.0 ? -v : v;
}
[[gnu::always_inline]] inline V4 vmin(const V4& a, const V4& b) {
  return b < a ? b : a;  // std::min(a, b)
}
[[gnu::always_inline]] inline V4 vcirc(const V4& d) {
  const V4 a = vabs(d);
  return vmin(a, 2 * kPi - a);
}
[[gnu::always_inline]] inline V4 vselect(const M4& m, const V4& a, const V4& b) {
  return m ? a : b;
}

// The scalar path of one pixel (the reference decision of the functions above).
[[gnu::always_inline]] inline float orient_pixel(float a, float dx, float dy) {
  const double g = pymod(float(a - kPi / 2), kPi);
  return level_line(orient(g, dx, dy, dot_with_direction(g, dx, dy)));
}

[[gnu::always_inline]] inline void orient_row_body(const float* dx, const float* dy, const float* a, float* o,
                                                   int W) {
  int c = 0;
  for (; c + 4 <= W; c += 4) {
    F4 af, fx, fy;
    std::memcpy(&af, a + c, sizeof af);
    std::memcpy(&fx, dx + c, sizeof fx);
    std::memcpy(&fy, dy + c, sizeof fy);
    // g = pymod(float(a - pi/2), pi) where -pi < float(a - pi/2) < pi (the common case).
    const V4 x =
        __builtin_convertvector(__builtin_convertvector(__builtin_convertvector(af, V4) - kPi / 2, F4), V4);
    M4 slow = !((x >= 0.0 && x < kPi) || (x < 0.0 && x > -kPi));
    V4 g = x < 0.0 ? x + kPi : x;
    g = g >= kPi ? V4{} : g;
    // n = dot_with_direction(g, dx, dy), the same operations.
    V4 sn, cs;
    sincos_poly(V4(g - kPi / 2), sn, cs);
    const V4 vx = __builtin_convertvector(fx, V4), vy = __builtin_convertvector(fy, V4);
    const V4 n = -vx * sn + vy * cs;
    // orient(): a zero gradient compares with t = 0; else the sign of n, unless near the tie.
    const M4 zero = vx == 0.0 && vy == 0.0;
    const V4 t0 = 0.0 - g;
    const V4 keep0 = vselect(vcirc(t0) < vcirc(t0 + kPi), g, g - kPi);
    const V4 bound = 4e-6 * __builtin_convertvector(__builtin_convertvector(vabs(vx) + vabs(vy), F4), V4);
    slow |= !zero && !(vabs(n) > bound);
    const V4 theta = vselect(zero, keep0, vselect(n > 0.0, g, g - kPi));
    // level_line(): theta - pi/2 lies in (-2 pi, 2 pi) here, so pymod is the conditional add.
    const V4 y = theta - kPi / 2;
    V4 r = y < 0.0 ? y + 2 * kPi : y;
    r = r >= 2 * kPi ? V4{} : r;
    F4 v = __builtin_convertvector(r, F4);
    v = v >= float(2 * kPi) ? F4{} : v;
    std::memcpy(o + c, &v, sizeof v);
    for (int j = 0; j < 4; ++j)
      if (slow[j]) o[c + j] = orient_pixel(a[c + j], dx[c + j], dy[c + j]);
  }
  for (; c < W; ++c) o[c] = orient_pixel(a[c], dx[c], dy[c]);
}

[[gnu::target("avx2")]] void orient_row_avx2(const float* dx, const float* dy, const float* a, float* o,
                                             int W) {
  orient_row_body(dx, dy, a, o, W);
}
void orient_row_base(const float* dx, const float* dy, const float* a, float* o, int W) {
  orient_row_body(dx, dy, a, o, W);
}

}  // namespace

Image<float> oriented_level_angle(ImageView<const float> af, ImageView<const std::uint8_t> gray, bool mask) {
  return oriented_level_angle(af, gray, mask, __builtin_cpu_supports("avx2"));
}

Image<float> oriented_level_angle(ImageView<const float> af, ImageView<const std::uint8_t> gray, bool mask,
                                  bool avx2) {
  if (gray.empty()) fail(ErrorKind::Input, "oriented_level_angle: empty image");
  if (af.width != gray.width || af.height != gray.height)
    fail(ErrorKind::Internal, "oriented_level_angle: field and image sizes differ");
  const cv::Mat src(gray.height, gray.width, CV_8UC1, const_cast<std::uint8_t*>(gray.data),
                    std::size_t(gray.stride));
  cv::Mat blur;  // the reference's compute_image_grad: 7x7, sigma 1, kept uint8 as OpenCV rounds it
  cv::GaussianBlur(src, blur, cv::Size(7, 7), 1.0, 1.0, cv::BORDER_REFLECT_101);
  Image<float> out(gray.width, gray.height);
  // Row by row: the image gradient, then the vectorized decision (orient_row_body).
  const std::size_t W = std::size_t(gray.width);
  std::vector<float> dx(W), dy(W);
  const auto orient_row = avx2 ? orient_row_avx2 : orient_row_base;
  for (int r = 0; r < gray.height; ++r) {
    const std::uint8_t* b = blur.ptr<std::uint8_t>(r);
    const std::uint8_t* bu = r > 0 ? blur.ptr<std::uint8_t>(r - 1) : nullptr;
    gradient_at(b, bu, 0, dx[0], dy[0]);
    if (bu) {  // the general case without branches (vectorized): the terms of gradient_at
      for (std::size_t c = 1; c < W; ++c) {
        dx[c] = float(b[c] - b[c - 1]) + float(bu[c] - bu[c - 1]);
        dy[c] = float(b[c] - bu[c]) + float(b[c - 1] - bu[c - 1]);
      }
    } else {
      for (std::size_t c = 1; c < W; ++c) gradient_at(b, bu, int(c), dx[c], dy[c]);
    }
    // The network AF is the line direction in [0, pi): the gradient direction is AF - pi/2.
    orient_row(dx.data(), dy.data(), af.row(r), &out(0, r), gray.width);
  }
  if (mask) {
    for (int x = 0; x < out.width(); ++x) out(x, 0) = -1024.0f;
    for (int y = 0; y < out.height(); ++y) out(0, y) = -1024.0f;
  }
  return out;
}

float read_nearest(ImageView<const float> img, double x, double y) {
  // std::nearbyint rounds half to even in the default rounding mode, like np.round.
  const int xi = std::clamp(int(std::nearbyint(x)), 0, img.width - 1);
  const int yi = std::clamp(int(std::nearbyint(y)), 0, img.height - 1);
  return img(xi, yi);
}

double line_orientation(const Segment& s, ImageView<const float> oriented) {
  double ss = 0, cs = 0;
  for (int i = 0; i < 10; ++i) {
    const double t = i / 9.0;
    const float o = read_nearest(oriented, s.x1 + t * (s.x2 - s.x1), s.y1 + t * (s.y2 - s.y1));
    ss += std::sin(o);
    cs += std::cos(o);
  }
  const double mean = std::atan2(ss, cs);
  const double phi = pymod(std::atan2(s.y2 - s.y1, s.x2 - s.x1), kPi);
  auto dist = [&](double a) { return circ(pymod(a - mean + kPi, 2 * kPi) - kPi); };
  return dist(phi) <= dist(phi - kPi) ? phi : phi - kPi;
}

}  // namespace dlsd::fields
