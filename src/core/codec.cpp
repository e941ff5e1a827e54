// Format dispatch of dlsd/io/codec.hpp, binary PNM and PFM; PNG and JPEG live in codec_png.cpp
// and codec_jpeg.cpp.
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/imgproc.hpp>

#include "codec_internal.hpp"
#include "dlsd/error.hpp"
#include "dlsd/io/pfm.hpp"

namespace dlsd::io::codec {
namespace {

bool starts(const std::string& b, const char* sig, std::size_t n) {
  return b.size() >= n && std::memcmp(b.data(), sig, n) == 0;
}

// Formats OpenCV read that we do not: named in the error so the user knows what to convert.
const char* known_unsupported(const std::string& b) {
  if (starts(b, "II*\0", 4) || starts(b, "MM\0*", 4)) return "TIFF";
  if (starts(b, "RIFF", 4) && b.size() >= 12 && b.compare(8, 4, "WEBP") == 0) return "WebP";
  if (starts(b, "\x76\x2f\x31\x01", 4)) return "OpenEXR";
  if (starts(b, "BM", 2)) return "BMP";
  if (starts(b, "GIF8", 4)) return "GIF";
  if (starts(b, "\0\0\0\x0cjP  ", 8) || starts(b, "\xff\x4f\xff\x51", 4)) return "JPEG 2000";
  if (starts(b, "#?RADIANCE", 10) || starts(b, "#?RGBE", 6)) return "Radiance HDR";
  if (starts(b, "\x59\xa6\x6a\x95", 4)) return "Sun raster";
  if (b.size() >= 2 && b[0] == 'P' && std::strchr("12347", b[1]) && b[1] != '\0')
    return "ASCII or PAM Netpbm";
  if (starts(b, "PF", 2)) return "colour PFM";
  return nullptr;
}

// Binary PGM (P5) / PPM (P6): maxval up to 255 -> 8-bit, else 16-bit big-endian samples; the
// values are kept as stored (as OpenCV's PxM decoder), colour in BGR order.
cv::Mat decode_pnm(const std::string& b, Read mode, const std::string& name) {
  std::size_t pos = 2;
  auto number = [&]() {
    while (pos < b.size() && (std::isspace(static_cast<unsigned char>(b[pos])) || b[pos] == '#')) {
      if (b[pos] == '#')
        while (pos < b.size() && b[pos] != '\n') ++pos;
      else
        ++pos;
    }
    long v = 0;
    const std::size_t start = pos;
    while (pos < b.size() && std::isdigit(static_cast<unsigned char>(b[pos])) && v < (1L << 24))
      v = v * 10 + (b[pos++] - '0');
    if (pos == start) fail(ErrorKind::Input, "cannot decode image " + name + ": malformed PNM header");
    return v;
  };
  const long w = number(), h = number(), maxval = number();
  ++pos;  // exactly one whitespace byte ends the header
  if (w <= 0 || h <= 0 || w > (1L << 20) || h > (1L << 20) || maxval <= 0 || maxval > 65535)
    fail(ErrorKind::Input, "cannot decode image " + name + ": bad PNM size or maximum value");
  const int cn = b[1] == '6' ? 3 : 1, bytes = maxval > 255 ? 2 : 1;
  const std::size_t need = std::size_t(w) * std::size_t(h) * std::size_t(cn * bytes);
  if (pos > b.size() || b.size() - pos < need)
    fail(ErrorKind::Input, "cannot decode image " + name + ": truncated PNM");
  cv::Mat m(int(h), int(w), CV_MAKETYPE(bytes == 2 ? CV_16U : CV_8U, cn));
  const auto* src = reinterpret_cast<const std::uint8_t*>(b.data() + pos);
  for (int y = 0; y < m.rows; ++y) {
    const std::size_t row = std::size_t(w) * std::size_t(cn * bytes);
    if (bytes == 1) {
      std::memcpy(m.ptr(y), src + std::size_t(y) * row, row);
    } else {
      auto* d = m.ptr<std::uint16_t>(y);
      for (std::size_t i = 0; i < std::size_t(w) * cn; ++i)
        d[i] = std::uint16_t(src[std::size_t(y) * row + 2 * i] << 8 | src[std::size_t(y) * row + 2 * i + 1]);
    }
  }
  if (mode == Read::Gray) {
    if (m.depth() == CV_16U) m.convertTo(m, CV_8U, 1.0 / 256);
    if (cn == 3) {  // OpenCV's PxM decoder uses its own Q14 luma, not cvtColor (which rounds differently)
      cv::Mat g(m.rows, m.cols, CV_8UC1);
      for (int y = 0; y < m.rows; ++y)
        for (int x = 0; x < m.cols; ++x) {
          const auto& p = m.at<cv::Vec3b>(y, x);
          g.at<std::uint8_t>(y, x) = luma_q14(p[0], p[1], p[2]);
        }
      return g;
    }
    return m;
  }
  if (cn == 3) cv::cvtColor(m, m, cv::COLOR_RGB2BGR);
  return m;
}

std::vector<unsigned char> encode_pnm(const cv::Mat& m, const std::string& ext) {
  const int cn = m.channels();
  const bool ok_cn = ext == ".pnm" ? (cn == 1 || cn == 3) : cn == (ext == ".ppm" ? 3 : 1);
  if (!ok_cn || (m.depth() != CV_8U && m.depth() != CV_16U))
    fail(ErrorKind::Input,
         ext + " holds 8- or 16-bit " + (ext == ".ppm" ? "colour" : "gray") + " images only");
  cv::Mat rgb;  // a new buffer: cvtColor into a header sharing m's data would change the caller's image
  if (cn == 3)
    cv::cvtColor(m, rgb, cv::COLOR_BGR2RGB);
  else
    rgb = m;
  const std::string head = std::string(cn == 3 ? "P6\n" : "P5\n") + std::to_string(m.cols) + " " +
                           std::to_string(m.rows) + "\n" + (m.depth() == CV_16U ? "65535\n" : "255\n");
  std::vector<unsigned char> out(head.begin(), head.end());
  for (int y = 0; y < rgb.rows; ++y) {
    if (rgb.depth() == CV_8U) {
      out.insert(out.end(), rgb.ptr(y), rgb.ptr(y) + std::size_t(rgb.cols) * cn);
    } else {
      const auto* s = rgb.ptr<std::uint16_t>(y);
      for (int i = 0; i < rgb.cols * cn; ++i)
        out.push_back(std::uint8_t(s[i] >> 8)), out.push_back(std::uint8_t(s[i]));
    }
  }
  return out;
}

std::string lower_ext(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

}  // namespace

bool is_jpeg(const std::string& b) {
  return starts(b, "\xff\xd8\xff", 3);
}

cv::Mat decode(const std::string& bytes, Read mode, const std::string& name, std::string* jpeg_warning) {
  if (is_jpeg(bytes)) return decode_jpeg(bytes, mode, name, jpeg_warning);
  if (starts(bytes, "\x89PNG\r\n\x1a\n", 8)) return decode_png(bytes, mode, name);
  if (starts(bytes, "P5", 2) || starts(bytes, "P6", 2)) return decode_pnm(bytes, mode, name);
  if (starts(bytes, "Pf", 2)) {
    const Image<float> f = decode_pfm(bytes.data(), bytes.size(), name);
    cv::Mat m(f.height(), f.width(), CV_32FC1);
    std::memcpy(m.data, f.data(), f.vec().size() * sizeof(float));
    if (mode == Read::Gray) m.convertTo(m, CV_8U);
    return m;
  }
  if (const char* what = known_unsupported(bytes))
    fail(ErrorKind::Input,
         std::string(what) + " images are not supported: " + name + " (supported formats: " + kFormats + ")");
  fail(ErrorKind::Input, "cannot decode image (corrupt or unsupported format): " + name +
                             " (supported formats: " + kFormats + ")");
}

cv::Mat read(const std::string& path, Read mode) {
  std::ifstream f(path, std::ios::binary);
  if (!f) fail(ErrorKind::Input, "cannot read image " + path);
  const std::string b((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  return decode(b, mode, path);
}

std::vector<unsigned char> encode(const std::string& ext_in, const cv::Mat& m, int jpeg_quality) {
  const std::string ext = lower_ext("x" + ext_in);
  if (m.empty()) fail(ErrorKind::Input, "cannot encode an empty image");
  if (ext == ".png") return encode_png(m);
  if (ext == ".jpg" || ext == ".jpeg") return encode_jpeg(m, jpeg_quality);
  if (ext == ".pgm" || ext == ".ppm" || ext == ".pnm") return encode_pnm(m, ext);
  fail(ErrorKind::Input, "cannot write images of type '" + ext_in + "' (use .png, .jpg, .pgm or .ppm)");
}

bool can_write(const std::string& path) {
  const std::string e = lower_ext(path);
  return e == ".png" || e == ".jpg" || e == ".jpeg" || e == ".pgm" || e == ".ppm" || e == ".pnm";
}

void write(const std::string& path, const cv::Mat& m, int jpeg_quality) {
  if (!can_write(path))
    fail(ErrorKind::Input,
         "cannot write image " + path + " (unknown extension; use .png, .jpg, .pgm or .ppm)");
  std::vector<unsigned char> bytes;
  try {
    bytes = encode(lower_ext(path), m, jpeg_quality);
  } catch (const Error& e) {
    fail(ErrorKind::Input, "cannot write image " + path + ": " + e.what());
  }
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  if (!f) fail(ErrorKind::Input, "cannot write image " + path + " (unwritable folder?)");
}

cv::Mat jpeg_roundtrip(const cv::Mat& gray8, int quality) {
  const std::vector<unsigned char> enc = encode_jpeg(gray8, quality);
  return decode_jpeg(std::string(enc.begin(), enc.end()), Read::Gray, "<JPEG in memory>", nullptr);
}

}  // namespace dlsd::io::codec
