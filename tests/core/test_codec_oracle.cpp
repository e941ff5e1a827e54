// The project's codecs (dlsd/io/codec.hpp) against OpenCV's imgcodecs as an independent oracle:
// every pixel of every decoded image must equal cv::imdecode's (IMREAD_UNCHANGED and
// IMREAD_GRAYSCALE), and our JPEG bytes cv::imencode's, on the shared sample images and on
// generated PNGs (every colour type and bit depth, tRNS, interlace), PGM/PPM and JPEGs (EXIF
// orientation, CMYK). Production code no longer links imgcodecs; only this test does.
#include <png.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
// jpeglib.h needs size_t and FILE declared first.
#include <jpeglib.h>

#include "dlsd/error.hpp"
#include "dlsd/io/codec.hpp"
#include "support/test_paths.hpp"

namespace codec = dlsd::io::codec;
namespace {

std::string as_string(const std::vector<unsigned char>& v) {
  return {v.begin(), v.end()};
}

cv::Mat cv_decode(const std::string& b, int flags) {
  return cv::imdecode(cv::Mat(1, int(b.size()), CV_8UC1, const_cast<char*>(b.data())), flags);
}

// Equal type, size and every byte.
::testing::AssertionResult same(const cv::Mat& ours, const cv::Mat& ref) {
  if (ref.empty()) return ::testing::AssertionFailure() << "OpenCV did not decode it";
  if (ours.type() != ref.type() || ours.size() != ref.size())
    return ::testing::AssertionFailure()
           << "type/size " << ours.type() << " " << ours.size() << " vs " << ref.type() << " " << ref.size();
  cv::Mat diff;
  cv::absdiff(ours.reshape(1), ref.reshape(1), diff);
  double mx = 0;
  cv::minMaxLoc(diff, nullptr, &mx);
  if (mx != 0) return ::testing::AssertionFailure() << "pixels differ by up to " << mx;
  return ::testing::AssertionSuccess();
}

void check_both_modes(const std::string& bytes, const std::string& what) {
  EXPECT_TRUE(
      same(codec::decode(bytes, codec::Read::Unchanged, what), cv_decode(bytes, cv::IMREAD_UNCHANGED)))
      << what << " (unchanged)";
  EXPECT_TRUE(same(codec::decode(bytes, codec::Read::Gray, what), cv_decode(bytes, cv::IMREAD_GRAYSCALE)))
      << what << " (gray)";
}

// A PNG written by libpng directly (OpenCV's encoder cannot make palette, gray+alpha, 1-4 bit
// or tRNS files). Samples are pseudo-random so that every channel matters.
std::string make_png(int color, int depth, bool trns, bool interlace, unsigned seed) {
  const int w = 23, h = 17;
  std::mt19937 rng(seed);
  const int cn = color == PNG_COLOR_TYPE_GRAY || color == PNG_COLOR_TYPE_PALETTE ? 1
                 : color == PNG_COLOR_TYPE_GRAY_ALPHA                            ? 2
                 : color == PNG_COLOR_TYPE_RGB                                   ? 3
                                                                                 : 4;
  const int maxv = (1 << depth) - 1;
  const std::size_t row_bytes = (std::size_t(w) * cn * depth + 7) / 8;
  std::vector<std::vector<png_byte>> rows(h, std::vector<png_byte>(row_bytes));
  for (auto& r : rows) {
    std::fill(r.begin(), r.end(), 0);
    for (int i = 0; i < w * cn; ++i) {
      const unsigned v = rng() % unsigned(maxv + 1);
      if (depth == 16) {
        r[2 * i] = png_byte(v >> 8), r[2 * i + 1] = png_byte(v);
      } else if (depth == 8) {
        r[i] = png_byte(v);
      } else {
        const int bit = i * depth;
        r[bit / 8] |= png_byte(v << (8 - depth - bit % 8));
      }
    }
  }
  std::string out;
  png_structp p = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(p);
  png_set_write_fn(
      p, &out,
      [](png_structp s, png_bytep d, png_size_t n) {
        static_cast<std::string*>(png_get_io_ptr(s))->append(reinterpret_cast<char*>(d), n);
      },
      nullptr);
  png_set_IHDR(p, info, w, h, depth, color, interlace ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  std::vector<png_color> pal(std::size_t(1) << (color == PNG_COLOR_TYPE_PALETTE ? depth : 0));
  if (color == PNG_COLOR_TYPE_PALETTE) {
    for (auto& c : pal) c = {png_byte(rng()), png_byte(rng()), png_byte(rng())};
    png_set_PLTE(p, info, pal.data(), int(pal.size()));
  }
  std::vector<png_byte> alpha(pal.size());
  for (auto& a : alpha) a = png_byte(rng());
  png_color_16 key{};
  key.gray = key.red = key.green = key.blue = png_uint_16(maxv / 2);
  if (trns)
    png_set_tRNS(p, info, alpha.data(), color == PNG_COLOR_TYPE_PALETTE ? int(alpha.size()) : 0, &key);
  png_write_info(p, info);
  std::vector<png_bytep> ptrs;
  for (auto& r : rows) ptrs.push_back(r.data());
  png_write_image(p, ptrs.data());
  png_write_end(p, info);
  png_destroy_write_struct(&p, &info);
  return out;
}

// A binary PGM/PPM with a comment in its header.
std::string make_pnm(int cn, int maxval, unsigned seed) {
  const int w = 19, h = 11;
  std::mt19937 rng(seed);
  std::string s = std::string(cn == 3 ? "P6" : "P5") + "\n# made by a test\n" + std::to_string(w) + " " +
                  std::to_string(h) + "\n" + std::to_string(maxval) + "\n";
  for (int i = 0; i < w * h * cn; ++i) {
    const unsigned v = rng() % unsigned(maxval + 1);
    if (maxval > 255) s += char(v >> 8);
    s += char(v & 255);
  }
  return s;
}

cv::Mat pattern(int type, unsigned seed) {
  cv::Mat m(29, 37, type);
  cv::RNG(seed).fill(m, cv::RNG::UNIFORM, 0, m.depth() == CV_16U ? 65536 : 256);
  cv::GaussianBlur(m, m, {5, 5}, 2);  // smooth, so JPEG sees an image rather than noise
  return m;
}

// A JPEG with an APP1 EXIF segment holding only the orientation tag, little- or big-endian.
std::string with_orientation(const std::string& jpeg, int orientation, bool little) {
  auto u16 = [&](int v) {
    return little ? std::string{char(v & 255), char(v >> 8)} : std::string{char(v >> 8), char(v & 255)};
  };
  auto u32 = [&](int v) { return little ? u16(v & 0xffff) + u16(v >> 16) : u16(v >> 16) + u16(v & 0xffff); };
  std::string tiff = std::string(little ? "II" : "MM") + u16(42) + u32(8) + u16(1) + u16(0x0112) + u16(3) +
                     u32(1) + u16(orientation) + u16(0) + u32(0);
  const std::string body = std::string("Exif\0\0", 6) + tiff;
  const int len = int(body.size()) + 2;
  const std::string app1 = std::string("\xff\xe1", 2) + char(len >> 8) + char(len & 255) + body;
  return jpeg.substr(0, 2) + app1 + jpeg.substr(2);
}

std::string make_cmyk_jpeg() {
  jpeg_compress_struct c{};
  jpeg_error_mgr e{};
  c.err = jpeg_std_error(&e);
  jpeg_create_compress(&c);
  unsigned char* buf = nullptr;
  unsigned long size = 0;
  jpeg_mem_dest(&c, &buf, &size);
  c.image_width = 24, c.image_height = 16, c.input_components = 4, c.in_color_space = JCS_CMYK;
  jpeg_set_defaults(&c);
  jpeg_start_compress(&c, TRUE);
  std::vector<JSAMPLE> row(24 * 4);
  for (int y = 0; y < 16; ++y) {
    for (int i = 0; i < 24 * 4; ++i) row[std::size_t(i)] = JSAMPLE((i * 37 + y * 11) % 256);
    JSAMPROW p = row.data();
    jpeg_write_scanlines(&c, &p, 1);
  }
  jpeg_finish_compress(&c);
  jpeg_destroy_compress(&c);
  std::string s(reinterpret_cast<char*>(buf), size);
  std::free(buf);
  return s;
}

}  // namespace

TEST(CodecOracle, SharedSampleImagesDecodeAsOpenCV) {
  DLSD_REQUIRE_SHARED_DATA();
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dlsd::test::shared_data() + "/samples")) {
    const std::string ext = e.path().extension().string();
    if (ext != ".png" && ext != ".jpg") continue;
    std::ifstream f(e.path(), std::ios::binary);
    const std::string b((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    check_both_modes(b, e.path().filename().string());
    EXPECT_TRUE(same(codec::read(e.path().string(), codec::Read::Gray),
                     cv::imread(e.path().string(), cv::IMREAD_GRAYSCALE)));
    ++n;
  }
  EXPECT_GE(n, 20);
}

TEST(CodecOracle, EveryPngKindDecodesAsOpenCV) {
  const std::vector<std::pair<int, std::vector<int>>> kinds = {{PNG_COLOR_TYPE_GRAY, {1, 2, 4, 8, 16}},
                                                               {PNG_COLOR_TYPE_GRAY_ALPHA, {8, 16}},
                                                               {PNG_COLOR_TYPE_RGB, {8, 16}},
                                                               {PNG_COLOR_TYPE_RGB_ALPHA, {8, 16}},
                                                               {PNG_COLOR_TYPE_PALETTE, {1, 2, 4, 8}}};
  unsigned seed = 1;
  for (const auto& [color, depths] : kinds)
    for (int depth : depths)
      for (bool trns : {false, true})
        for (bool interlace : {false, true}) {
          if (trns && (color & PNG_COLOR_MASK_ALPHA)) continue;
          check_both_modes(make_png(color, depth, trns, interlace, seed++),
                           "PNG colour " + std::to_string(color) + " depth " + std::to_string(depth) +
                               (trns ? " tRNS" : "") + (interlace ? " interlaced" : ""));
        }
}

TEST(CodecOracle, PgmAndPpmDecodeAsOpenCV) {
  unsigned seed = 1;
  for (int cn : {1, 3})
    for (int maxval : {255, 100, 4095, 65535}) {
      const std::string b = make_pnm(cn, maxval, seed++);
      const std::string what = "PNM " + std::to_string(cn) + " channels, maxval " + std::to_string(maxval);
      EXPECT_TRUE(same(codec::decode(b, codec::Read::Unchanged, what), cv_decode(b, cv::IMREAD_UNCHANGED)))
          << what;
      if (maxval <= 255) {  // 8-bit gray reads (what image_io uses); 16-bit go through Unchanged
        EXPECT_TRUE(same(codec::decode(b, codec::Read::Gray, what), cv_decode(b, cv::IMREAD_GRAYSCALE)))
            << what;
      }
    }
}

TEST(CodecOracle, JpegDecodeAndEncodeAsOpenCV) {
  for (int type : {CV_8UC1, CV_8UC3})
    for (int q : {20, 60, 95}) {
      const cv::Mat m = pattern(type, unsigned(q));
      std::vector<unsigned char> ref;
      ASSERT_TRUE(cv::imencode(".jpg", m, ref, {cv::IMWRITE_JPEG_QUALITY, q}));
      EXPECT_EQ(codec::encode(".jpg", m, q), ref) << "type " << type << " quality " << q;
      check_both_modes(as_string(ref), "JPEG q" + std::to_string(q));
      if (type == CV_8UC1) {
        EXPECT_TRUE(same(codec::jpeg_roundtrip(m, q), cv_decode(as_string(ref), cv::IMREAD_GRAYSCALE)));
      }
    }
  const cv::Mat m = pattern(CV_8UC3, 7);
  std::vector<unsigned char> enc;
  cv::imencode(".jpg", m.colRange(0, 30), enc);  // not square, so a transpose shows
  for (int o = 1; o <= 8; ++o)
    for (bool little : {true, false})
      check_both_modes(with_orientation(as_string(enc), o, little), "EXIF " + std::to_string(o));
  // Not vacuous: orientation 6 (rotate 90 degrees) turns the 29 x 30 image into 30 x 29.
  EXPECT_EQ(codec::decode(with_orientation(as_string(enc), 6, true), codec::Read::Gray, "o6").rows, 30);
  check_both_modes(make_cmyk_jpeg(), "CMYK JPEG");
}

TEST(CodecOracle, OurPngAndPnmFilesDecodeInOpenCV) {
  unsigned seed = 1;
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_16UC3, CV_16UC4}) {
    const cv::Mat m = pattern(type, seed++);
    EXPECT_TRUE(same(cv_decode(as_string(codec::encode(".png", m)), cv::IMREAD_UNCHANGED), m)) << type;
    if (m.channels() != 4) {
      const std::string ext = m.channels() == 1 ? ".pgm" : ".ppm";
      EXPECT_TRUE(same(cv_decode(as_string(codec::encode(ext, m)), cv::IMREAD_UNCHANGED), m)) << type << ext;
    }
  }
}

TEST(CodecOracle, DroppedFormatsAreNamedInTheError) {
  const cv::Mat m = pattern(CV_8UC1, 3);
  for (const auto& [ext, name] :
       std::vector<std::pair<std::string, std::string>>{{".tiff", "TIFF"}, {".bmp", "BMP"}}) {
    std::vector<unsigned char> b;
    ASSERT_TRUE(cv::imencode(ext, m, b));
    try {
      codec::decode(as_string(b), codec::Read::Gray, "x" + ext);
      ADD_FAILURE() << ext << " decoded";
    } catch (const dlsd::Error& e) {
      EXPECT_EQ(e.kind(), dlsd::ErrorKind::Input);
      const std::string msg = e.what();
      EXPECT_NE(msg.find(name), std::string::npos) << msg;
      EXPECT_NE(msg.find("x" + ext), std::string::npos) << msg;
      EXPECT_NE(msg.find("supported formats: PNG, JPEG"), std::string::npos) << msg;
    }
  }
  EXPECT_THROW(codec::encode(".tif", m), dlsd::Error);
  EXPECT_FALSE(codec::can_write("a.webp"));
  EXPECT_TRUE(codec::can_write("a.PNG"));
}
