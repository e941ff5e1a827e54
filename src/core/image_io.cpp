// Image reading: the encoded bytes are checked (JPEG damage), decoded by OpenCV and reduced to
// 8-bit gray by the rules of dlsd/io/image_io.hpp.
#include "dlsd/io/image_io.hpp"

#include <jpeglib.h>

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <vector>

#include "dlsd/error.hpp"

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

bool is_jpeg(const std::string& b) {
  return b.size() >= 3 && static_cast<unsigned char>(b[0]) == 0xFF &&
         static_cast<unsigned char>(b[1]) == 0xD8 && static_cast<unsigned char>(b[2]) == 0xFF;
}

// libjpeg reports damaged data (a truncated file: "Premature end of JPEG file"; "Corrupt JPEG
// data: ...") as warnings on stderr, without a file name, and fills the missing part; OpenCV
// passes the image on as if it were whole. So the bytes are decoded once more here, at 1/8
// scale (the entropy decoding still reads every block), and the first warning is kept.
struct JpegErrors {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
  bool warned;
};

void jpeg_error_exit(j_common_ptr c) {
  auto* e = reinterpret_cast<JpegErrors*>(c->err);
  c->err->format_message(c, e->message);
  std::longjmp(e->jump, 1);
}

void jpeg_emit(j_common_ptr c, int level) {
  auto* e = reinterpret_cast<JpegErrors*>(c->err);
  if (level >= 0 || e->warned) return;  // trace messages; only the first warning is kept
  c->err->format_message(c, e->message);
  e->warned = true;
}

// Empty when libjpeg decodes the bytes without a warning or an error, else its message.
std::string jpeg_damage(const std::string& bytes) {
  jpeg_decompress_struct cinfo{};
  JpegErrors err{};
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = jpeg_error_exit;
  err.mgr.emit_message = jpeg_emit;
  std::vector<JSAMPLE> row;
  if (setjmp(err.jump)) {
    jpeg_destroy_decompress(&cinfo);
    return err.message;
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, reinterpret_cast<const unsigned char*>(bytes.data()),
               static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&cinfo, TRUE);
  cinfo.scale_num = 1;
  cinfo.scale_denom = 8;
  cinfo.dct_method = JDCT_IFAST;
  cinfo.do_fancy_upsampling = FALSE;
  if (cinfo.jpeg_color_space == JCS_YCbCr || cinfo.jpeg_color_space == JCS_GRAYSCALE)
    cinfo.out_color_space = JCS_GRAYSCALE;
  jpeg_start_decompress(&cinfo);
  row.resize(std::size_t(cinfo.output_width) * std::size_t(cinfo.output_components));
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW p = row.data();
    jpeg_read_scanlines(&cinfo, &p, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return err.warned ? err.message : "";
}

cv::Mat decode(const std::string& bytes, int flags, const std::string& name) {
  const cv::Mat buf(1, int(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
  try {
    return cv::imdecode(buf, flags);
  } catch (const cv::Exception& e) {
    fail(ErrorKind::Input, "cannot decode image " + name + ": " + e.what());
  }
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
  if (is_jpeg(bytes)) {
    if (const std::string why = jpeg_damage(bytes); !why.empty()) {
      const std::string msg = "damaged JPEG " + name + ": " + why;
      if (!opt.on_damaged) fail(ErrorKind::Input, msg);
      opt.on_damaged(msg + " (decoded anyway)");
    }
    // IMREAD_GRAYSCALE, as the reference (cv2.imread(path, 0)) and the LSD references read
    // images: for JPEG the decoder's own luma differs from cvtColor(BGR2GRAY) by up to 15 levels.
    m = decode(bytes, cv::IMREAD_GRAYSCALE, name);
  } else {
    m = decode(bytes, cv::IMREAD_UNCHANGED, name);
    const bool plain8 = !m.empty() && m.depth() == CV_8U && (m.channels() == 1 || m.channels() == 3) &&
                        opt.range != PixelRange::MinMax;
    if (plain8 && m.channels() == 3) m = decode(bytes, cv::IMREAD_GRAYSCALE, name);  // as cv2.imread(path, 0)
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
