#include "dlsd/fields/orientation.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>

#include "dlsd/error.hpp"

namespace dlsd::fields {
namespace {

constexpr double kPi = std::numbers::pi;

// min(|d|, 2 pi - |d|) for d in (-2 pi, 2 pi): the circular distance used by preprocess_angle.
double circ(double d) {
  d = std::fabs(d);
  return std::min(d, 2 * kPi - d);
}

// Python's modulo for a positive period (result in [0, m)).
double pymod(double a, double m) {
  double r = std::fmod(a, m);
  if (r < 0) r += m;
  return r >= m ? 0.0 : r;
}

}  // namespace

Image<float> image_gradient_angle(ImageView<const std::uint8_t> gray) {
  if (gray.empty()) fail(ErrorKind::Input, "image_gradient_angle: empty image");
  const cv::Mat src(gray.height, gray.width, CV_8UC1, const_cast<std::uint8_t*>(gray.data),
                    std::size_t(gray.stride));
  cv::Mat blur;
  cv::GaussianBlur(src, blur, cv::Size(7, 7), 1.0, 1.0, cv::BORDER_REFLECT_101);
  Image<float> out(gray.width, gray.height);
  for (int r = 0; r < gray.height; ++r) {
    const std::uint8_t* b = blur.ptr<std::uint8_t>(r);
    const std::uint8_t* bu = r > 0 ? blur.ptr<std::uint8_t>(r - 1) : nullptr;
    for (int c = 0; c < gray.width; ++c) {
      float dx = 0, dy = 0;
      if (c > 0) dx = float(b[c] - b[c - 1]);
      if (c > 0 && bu) dx += float(bu[c] - bu[c - 1]);
      if (bu) dy = float(b[c] - bu[c]);
      if (bu && c > 0) dy += float(b[c - 1] - bu[c - 1]);
      out(c, r) = std::atan2(dy * 0.5f, dx * 0.5f);
    }
  }
  return out;
}

Image<float> orient_angle(ImageView<const float> grad_dir, ImageView<const float> img_angle, bool mask,
                          float notdef) {
  if (grad_dir.width != img_angle.width || grad_dir.height != img_angle.height)
    fail(ErrorKind::Internal, "orient_angle: field and image sizes differ");
  Image<float> out(grad_dir.width, grad_dir.height);
  for (int y = 0; y < grad_dir.height; ++y)
    for (int x = 0; x < grad_dir.width; ++x) {
      const double g = pymod(grad_dir(x, y), kPi);
      const double t = img_angle(x, y);
      // Keep g when it is strictly closer to the image gradient than g - pi (ties -> g - pi).
      const double theta = circ(t - g) < circ(t - g + kPi) ? g : g - kPi;
      // Values just below 2 pi round up to 2 pi in float: fold them onto 0 to keep [0, 2 pi).
      const float v = float(pymod(theta - kPi / 2, 2 * kPi));
      out(x, y) = v >= float(2 * kPi) ? 0.0f : v;
    }
  if (mask) {
    for (int x = 0; x < out.width(); ++x) out(x, 0) = notdef;
    for (int y = 0; y < out.height(); ++y) out(0, y) = notdef;
  }
  return out;
}

Image<float> oriented_level_angle(ImageView<const float> af, ImageView<const std::uint8_t> gray, bool mask) {
  const Image<float> ia = image_gradient_angle(gray);
  Image<float> dir(af.width, af.height);
  for (int y = 0; y < af.height; ++y)
    for (int x = 0; x < af.width; ++x) dir(x, y) = float(af(x, y) - kPi / 2);
  return orient_angle(dir.view(), ia.view(), mask);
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
