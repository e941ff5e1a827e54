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
    // IMREAD_GRAYSCALE, as the reference (cv2.imread(path, 0)) and the LSD references read
    // images: for JPEG the decoder's own luma differs from cvtColor(BGR2GRAY) by up to 15 levels.
    // 16-bit files are reduced to 8 bits by OpenCV (value / 256).
    m = cv::imread(path, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    fail(ErrorKind::Input, "cannot decode image " + path + ": " + e.what());
  }
  if (m.empty()) fail(ErrorKind::Input, "cannot decode image (corrupt or unsupported format): " + path);
  if (m.type() != CV_8UC1) fail(ErrorKind::Input, "unsupported pixel format in " + path);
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
