#include "dlsd/io/codec.hpp"
#include "dlsd/detector/viz.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>

#include "dlsd/error.hpp"

namespace dlsd::viz {
namespace {

void write(const std::string& path, const cv::Mat& img) { io::codec::write(path, img); }

cv::Scalar hue_colour(double angle) {
  const double h = std::fmod(angle + std::numbers::pi, std::numbers::pi) / std::numbers::pi * 180.0;
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(std::min(h, 179.0), 255, 255)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const auto c = bgr.at<cv::Vec3b>(0, 0);
  return {double(c[0]), double(c[1]), double(c[2])};
}

}  // namespace

void save_overlay(const std::string& path, ImageView<const std::uint8_t> gray, const Segments& lines,
                  bool corner_origin) {
  const cv::Mat g(gray.height, gray.width, CV_8UC1, const_cast<std::uint8_t*>(gray.data), std::size_t(gray.stride));
  cv::Mat canvas;
  // Dim the photo so the lines stand out.
  cv::Mat dim = g * 0.6;
  cv::cvtColor(dim, canvas, cv::COLOR_GRAY2BGR);
  const int thick = std::max(1, int(std::lround(std::max(gray.width, gray.height) / 800.0)));
  constexpr int kShift = 4;  // sub-pixel drawing, 1/16 px
  const double off = corner_origin ? -0.5 : 0.0;
  auto pt = [&](double x, double y) {
    return cv::Point(int(std::lround((x + off) * (1 << kShift))), int(std::lround((y + off) * (1 << kShift))));
  };
  for (const auto& s : lines) {
    const cv::Scalar c = hue_colour(s.angle());
    cv::line(canvas, pt(s.x1, s.y1), pt(s.x2, s.y2), c, thick, cv::LINE_AA, kShift);
    cv::circle(canvas, pt(s.x1, s.y1), (thick + 1) << kShift, c, -1, cv::LINE_AA, kShift);
    cv::circle(canvas, pt(s.x2, s.y2), (thick + 1) << kShift, c, -1, cv::LINE_AA, kShift);
  }
  write(path, canvas);
}

void save_fields(const std::string& path, ImageView<const float> df, ImageView<const float> af, float r) {
  if (df.empty() || df.width != af.width || df.height != af.height)
    fail(ErrorKind::Internal, "save_fields: DF/AF sizes differ");
  cv::Mat heat(df.height, df.width, CV_8UC1), hsv(df.height, df.width, CV_8UC3);
  for (int y = 0; y < df.height; ++y)
    for (int x = 0; x < df.width; ++x) {
      const double closeness = std::clamp(1.0 - double(df(x, y)) / r, 0.0, 1.0);
      heat.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(255 * closeness);
      const double h = std::clamp(double(af(x, y)) / std::numbers::pi, 0.0, 1.0) * 179.0;
      hsv.at<cv::Vec3b>(y, x) = {cv::saturate_cast<std::uint8_t>(h), 255, cv::saturate_cast<std::uint8_t>(255 * closeness)};
    }
  cv::Mat left, right, both;
  cv::applyColorMap(heat, left, cv::COLORMAP_INFERNO);
  cv::cvtColor(hsv, right, cv::COLOR_HSV2BGR);
  cv::hconcat(left, right, both);
  write(path, both);
}

}  // namespace dlsd::viz
