#include "dlsd/io/image_io.hpp"

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dlsd/error.hpp"

namespace dlsd::io {

Image<std::uint8_t> load_gray(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(ErrorKind::Input, "image not found: " + path);
  if (fs::is_directory(path, ec)) fail(ErrorKind::Input, "expected an image file, got a directory: " + path);
  cv::Mat m;
  try {
    m = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    fail(ErrorKind::Input, "cannot decode image " + path + ": " + e.what());
  }
  if (m.empty()) fail(ErrorKind::Input, "cannot decode image (corrupt or unsupported format): " + path);
  if (m.depth() != CV_8U) {
    // 16-bit or float images: scale to 8 bits so that the [0, 1] input range is kept.
    double lo = 0, hi = 0;
    cv::minMaxLoc(m.reshape(1), &lo, &hi);
    const double scale = m.depth() == CV_16U ? 1.0 / 257.0 : (hi > 1.0 ? 1.0 : 255.0);
    m.convertTo(m, CV_MAKETYPE(CV_8U, m.channels()), scale);
  }
  if (m.channels() == 3) cv::cvtColor(m, m, cv::COLOR_BGR2GRAY);
  else if (m.channels() == 4) cv::cvtColor(m, m, cv::COLOR_BGRA2GRAY);
  else if (m.channels() != 1) fail(ErrorKind::Input, "unsupported channel count in " + path);
  if (m.cols <= 0 || m.rows <= 0) fail(ErrorKind::Input, "image has no pixels: " + path);
  Image<std::uint8_t> out(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y) {
    const auto* src = m.ptr<std::uint8_t>(y);
    std::copy(src, src + m.cols, out.data() + std::size_t(y) * m.cols);
  }
  return out;
}

void save_image(const std::string& path, const std::uint8_t* data, int width, int height, int channels) {
  if (width <= 0 || height <= 0 || (channels != 1 && channels != 3))
    fail(ErrorKind::Internal, "save_image: bad image shape");
  cv::Mat m(height, width, CV_8UC(channels), const_cast<std::uint8_t*>(data));
  bool ok = false;
  try {
    ok = cv::imwrite(path, m);
  } catch (const cv::Exception& e) {
    fail(ErrorKind::Input, "cannot write image " + path + ": " + e.what());
  }
  if (!ok) fail(ErrorKind::Input, "cannot write image " + path + " (unknown extension or unwritable folder)");
}

}  // namespace dlsd::io
