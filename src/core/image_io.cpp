// Image reading: the encoded bytes are decoded by the project's codecs (dlsd/io/codec.hpp, which
// also tells a damaged JPEG) and reduced to 8-bit gray by the rules of dlsd/io/image_io.hpp.
#include "dlsd/io/image_io.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <vector>

#include "dlsd/error.hpp"
#include "dlsd/io/codec.hpp"

namespace dlsd::io {
namespace {

std::string read_bytes(const std::string& path) {
  if (path == "-") {
    std::ostringstream ss;
    ss << std::cin.rdbuf();
    if (ss.str().empty()) fail(ErrorKind::Input, "no image data on standard input");
    return ss.str();
  }
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(ErrorKind::Input, "image not found: " + path);
  if (fs::is_directory(path, ec)) fail(ErrorKind::Input, "expected an image file, got a directory: " + path);
  std::ifstream f(path, std::ios::binary);
  if (!f) fail(ErrorKind::Input, "cannot read image " + path);
  std::string b((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (f.bad()) fail(ErrorKind::Input, "cannot read image " + path);
  return b;
}

// A hard libjpeg error, or the first warning (damaged data that libjpeg fills in: a truncated
// file, "Corrupt JPEG data: ..."), is an Error(Input) naming the file unless opt.on_damaged
// takes it; then the decoded image is used (or, after a hard error, the file is undecodable).
cv::Mat decode_jpeg_checked(const std::string& bytes, const std::string& name, const LoadOptions& opt) {
  std::string why;
  // Read::Gray, as the reference (cv2.imread(path, 0)) and the LSD references read images: for
  // JPEG the decoder's own luma differs from cvtColor(BGR2GRAY) by up to 15 levels.
  cv::Mat m = codec::decode(bytes, codec::Read::Gray, name, &why);
  if (!why.empty()) {
    const std::string msg = "damaged JPEG " + name + ": " + why;
    if (!opt.on_damaged) fail(ErrorKind::Input, msg);
    opt.on_damaged(msg + " (decoded anyway)");
  }
  return m;
}

Image<std::uint8_t> to_image(const cv::Mat& m) {
  Image<std::uint8_t> out(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y)
    std::copy_n(m.ptr<std::uint8_t>(y), m.cols, out.data() + std::size_t(y) * m.cols);
  return out;
}

// Scale and offset that map the colour data `c` (CV_32F, any channels) to 0..255.
std::pair<double, double> value_map(const cv::Mat& c, int depth, PixelRange range) {
  double lo = 0, hi = 0;
  cv::minMaxLoc(c.reshape(1), &lo, &hi);
  if (range == PixelRange::MinMax) return {hi > lo ? 255.0 / (hi - lo) : 0.0, -lo};
  if (depth == CV_8U) return {1.0, 0.0};
  if (depth == CV_16U) {
    if (range == PixelRange::Full) return {255.0 / 65535.0, 0.0};
    int bits = 8;
    while (bits < 16 && hi > double((1 << bits) - 1)) ++bits;
    return {255.0 / double((1 << bits) - 1), 0.0};
  }
  if (depth == CV_32F || depth == CV_64F) {
    if (range == PixelRange::Full || (lo >= 0 && hi <= 1)) return {255.0, 0.0};
    if (lo >= 0 && hi <= 255) return {1.0, 0.0};
    return {hi > lo ? 255.0 / (hi - lo) : 0.0, -lo};
  }
  // 8-bit signed, 16-bit signed, 32-bit integers (TIFF): their own min..max.
  return {hi > lo ? 255.0 / (hi - lo) : 0.0, -lo};
}

double alpha_max(int depth) {
  return depth == CV_8U ? 255.0 : depth == CV_16U ? 65535.0 : depth == CV_32F || depth == CV_64F ? 1.0 : 0.0;
}

// Any depth, 1-4 channels (BGR order, alpha last) -> 8-bit gray by the rules of the header.
Image<std::uint8_t> reduce(const cv::Mat& m, const LoadOptions& opt, const std::string& name) {
  const int cn = m.channels(), depth = m.depth();
  const bool alpha = cn == 2 || cn == 4;
  if (alpha && alpha_max(depth) == 0) fail(ErrorKind::Input, "unsupported alpha channel format in " + name);
  std::vector<cv::Mat> planes;
  cv::split(m, planes);
  cv::Mat a;
  if (alpha) {
    planes.back().convertTo(a, CV_32F, 1.0 / alpha_max(depth));
    planes.pop_back();
  }
  cv::Mat colour, gray;
  cv::merge(planes, colour);
  colour.convertTo(colour, CV_32F);
  const auto [scale, offset] = value_map(colour, depth, opt.range);
  if (colour.channels() == 3) {
    cv::cvtColor(colour, gray, cv::COLOR_BGR2GRAY);
  } else {
    gray = colour;
  }
  gray = (gray + offset) * scale;
  if (alpha) {
    cv::Mat bg(gray.size(), CV_32F, cv::Scalar(opt.background));
    gray = gray.mul(a) + bg.mul(1.0 - a);
  }
  cv::Mat u8;
  gray.convertTo(u8, CV_8U);  // rounds to nearest and saturates to 0..255
  return to_image(u8);
}

}  // namespace

PixelRange parse_pixel_range(const std::string& s) {
  if (s == "auto") return PixelRange::Auto;
  if (s == "full") return PixelRange::Full;
  if (s == "minmax") return PixelRange::MinMax;
  fail(ErrorKind::Usage, "pixel range must be auto, full or minmax (got '" + s + "')");
}

Image<std::uint8_t> decode_gray(const std::string& bytes, const std::string& name, const LoadOptions& opt) {
  if (!std::isfinite(opt.background) || opt.background < 0 || opt.background > 255)
    fail(ErrorKind::Usage, "background must be in [0, 255]");
  cv::Mat m;
  if (codec::is_jpeg(bytes)) {
    m = decode_jpeg_checked(bytes, name, opt);
  } else {
    m = codec::decode(bytes, codec::Read::Unchanged, name);
    const bool plain8 = !m.empty() && m.depth() == CV_8U && (m.channels() == 1 || m.channels() == 3) &&
                        opt.range != PixelRange::MinMax;
    if (plain8 && m.channels() == 3) m = codec::decode(bytes, codec::Read::Gray, name);  // as cv2.imread(path, 0)
    if (!m.empty() && !plain8) {
      if (m.cols <= 0 || m.rows <= 0) fail(ErrorKind::Input, "image has no pixels: " + name);
      return reduce(m, opt, name);
    }
  }
  if (m.empty()) fail(ErrorKind::Input, "cannot decode image (corrupt or unsupported format): " + name);
  if (m.type() != CV_8UC1) fail(ErrorKind::Input, "unsupported pixel format in " + name);
  if (m.cols <= 0 || m.rows <= 0) fail(ErrorKind::Input, "image has no pixels: " + name);
  return to_image(m);
}

Image<std::uint8_t> load_gray(const std::string& path, const LoadOptions& opt) {
  return decode_gray(read_bytes(path), path == "-" ? "<stdin>" : path, opt);
}

void save_image(const std::string& path, const std::uint8_t* data, int width, int height, int channels) {
  if (width <= 0 || height <= 0 || (channels != 1 && channels != 3))
    fail(ErrorKind::Internal, "save_image: bad image shape");
  codec::write(path, cv::Mat(height, width, CV_8UC(channels), const_cast<std::uint8_t*>(data)));
}

}  // namespace dlsd::io
