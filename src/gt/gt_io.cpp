#include "dlsd/io/codec.hpp"
#include "dlsd/gt/gt_io.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <system_error>
#include <vector>

#include "dlsd/error.hpp"

namespace dlsd::gt {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDfScale = 65535.0 / kGtFileMaxDist;
constexpr double kAfScale = 65536.0 / kPi;

}  // namespace

void save_gt(const std::string& path, const GtFields& f) {
  const int w = f.df.width(), h = f.df.height();
  if (w == 0 || f.af.width() != w || f.count.width() != w || f.hits.width() != w || f.af.height() != h ||
      f.count.height() != h || f.hits.height() != h)
    fail(ErrorKind::Usage, "gt::save_gt: fields are empty or of different sizes (" + path + ")");
  cv::Mat m(h, w, CV_16UC4);
  for (int y = 0; y < h; ++y) {
    auto* row = m.ptr<cv::Vec<std::uint16_t, 4>>(y);
    for (int x = 0; x < w; ++x) {
      const double df = std::clamp(double(f.df(x, y)), 0.0, double(kGtFileMaxDist));
      const long af = std::lround(double(f.af(x, y)) * kAfScale) % 65536;
      row[x] = {std::uint16_t(std::lround(df * kDfScale)), std::uint16_t(af < 0 ? af + 65536 : af),
                std::uint16_t(f.count(x, y)), std::uint16_t(f.hits(x, y))};
    }
  }
  const std::string tmp = path + ".part.png";
  try {
    io::codec::write(tmp, m);
  } catch (const Error& e) {
    fail(ErrorKind::Input, std::string("gt::save_gt: ") + e.what());
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) fail(ErrorKind::Input, "gt::save_gt: cannot rename " + tmp + " to " + path + ": " + ec.message());
}

GtFields load_gt(const std::string& path) {
  if (!std::filesystem::exists(path)) fail(ErrorKind::Input, "gt::load_gt: no such file: " + path);
  cv::Mat m;
  try {
    m = io::codec::read(path, io::codec::Read::Unchanged);
  } catch (const Error& e) {
    fail(ErrorKind::Input, std::string("gt::load_gt: ") + e.what());
  }
  if (m.type() != CV_16UC4)
    fail(ErrorKind::Input, "gt::load_gt: " + path + " is not a 16-bit 4-channel GT file (see docs/gt.md)");
  const int w = m.cols, h = m.rows;
  GtFields f{Image<float>(w, h), Image<float>(w, h), Image<std::uint8_t>(w, h), Image<std::uint8_t>(w, h),
             kGtFileMaxDist};
  for (int y = 0; y < h; ++y) {
    const auto* row = m.ptr<cv::Vec<std::uint16_t, 4>>(y);
    for (int x = 0; x < w; ++x) {
      f.df(x, y) = float(row[x][0] / kDfScale);
      f.af(x, y) = std::min(float(row[x][1] / kAfScale), std::nextafter(float(kPi), 0.0f));
      f.count(x, y) = std::uint8_t(std::min<int>(row[x][2], 255));
      f.hits(x, y) = std::uint8_t(std::min<int>(row[x][3], 255));
    }
  }
  return f;
}

std::string gt_relative_path(const std::string& image_relative_path) {
  std::filesystem::path p(image_relative_path);
  p.replace_extension(".gt.png");
  return p.string();
}

void save_visualization(const std::string& path, ImageView<const std::uint8_t> image, const GtFields& f,
                        float r) {
  const int w = f.df.width(), h = f.df.height();
  if (image.width != w || image.height != h)
    fail(ErrorKind::Usage, "gt::save_visualization: image and fields differ in size");
  cv::Mat out(h, 4 * w, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::Mat dfq(h, w, CV_8UC1), hsv(h, w, CV_8UC3), cnt(h, w, CV_8UC1);
  int maxc = 1;
  for (std::uint8_t c : f.count.vec()) maxc = std::max<int>(maxc, c);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float d = f.df(x, y);
      const bool near = d < r;
      dfq.at<std::uint8_t>(y, x) = std::uint8_t(std::lround(255.0 * std::min(d, r) / r));
      hsv.at<cv::Vec3b>(y, x) = {std::uint8_t(std::lround(f.af(x, y) / kPi * 179.0)), 255,
                                 std::uint8_t(near ? 255 : 0)};
      cnt.at<std::uint8_t>(y, x) = std::uint8_t(255 * f.count(x, y) / maxc);
    }
  const cv::Mat gray(h, w, CV_8UC1, const_cast<std::uint8_t*>(image.data), std::size_t(image.stride));
  cv::Mat tile;
  cv::cvtColor(gray, tile, cv::COLOR_GRAY2BGR);
  tile.copyTo(out(cv::Rect(0, 0, w, h)));
  cv::Mat inv = 255 - dfq;
  cv::applyColorMap(inv, tile, cv::COLORMAP_TURBO);
  tile.setTo(cv::Scalar(255, 255, 255), dfq == 255);
  tile.copyTo(out(cv::Rect(w, 0, w, h)));
  cv::cvtColor(hsv, tile, cv::COLOR_HSV2BGR);
  tile.copyTo(out(cv::Rect(2 * w, 0, w, h)));
  cv::cvtColor(cnt, tile, cv::COLOR_GRAY2BGR);
  tile.copyTo(out(cv::Rect(3 * w, 0, w, h)));
  try {
    io::codec::write(path, out);
  } catch (const Error& e) {
    fail(ErrorKind::Input, std::string("gt::save_visualization: ") + e.what());
  }
}

}  // namespace dlsd::gt
