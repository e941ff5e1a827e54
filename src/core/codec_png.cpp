// PNG through libpng, with the transformations of OpenCV 4.6's PNG decoder (grfmt_png.cpp), so
// that pixels equal what cv::imdecode gave before issue 19 (gray reads of colour PNGs use
// libpng's own rgb_to_gray with OpenCV's weights, not cvtColor).
#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <cstring>

#include "codec_internal.hpp"
#include "dlsd/error.hpp"

namespace dlsd::io::codec {
namespace {

struct PngIo {
  const std::string* in = nullptr;
  std::size_t pos = 0;
  std::vector<unsigned char>* out = nullptr;
  char message[256] = {};
};

void on_error(png_structp p, png_const_charp msg) {
  auto* io = static_cast<PngIo*>(png_get_error_ptr(p));
  std::snprintf(io->message, sizeof io->message, "%s", msg);
  png_longjmp(p, 1);
}
void on_warning(png_structp, png_const_charp) {}  // benign (e.g. a bad ancillary chunk)

void read_fn(png_structp p, png_bytep data, png_size_t n) {
  auto* io = static_cast<PngIo*>(png_get_io_ptr(p));
  if (io->pos + n > io->in->size()) png_error(p, "truncated PNG data");
  std::memcpy(data, io->in->data() + io->pos, n);
  io->pos += n;
}

void write_fn(png_structp p, png_bytep data, png_size_t n) {
  auto* io = static_cast<PngIo*>(png_get_io_ptr(p));
  io->out->insert(io->out->end(), data, data + n);
}
void flush_fn(png_structp) {}

// The cv::Mat type OpenCV's readHeader gives (palette and tRNS -> 4 channels, gray+alpha -> 4).
int mat_type(int color_type, int bit_depth, bool trns, Read mode) {
  int cn = 1;
  if (color_type == PNG_COLOR_TYPE_RGB || color_type == PNG_COLOR_TYPE_PALETTE) cn = trns ? 4 : 3;
  if (color_type == PNG_COLOR_TYPE_GRAY_ALPHA || color_type == PNG_COLOR_TYPE_RGB_ALPHA) cn = 4;
  if (mode == Read::Gray) return CV_8UC1;
  return CV_MAKETYPE(bit_depth == 16 ? CV_16U : CV_8U, cn);
}

bool decode_raw(PngIo& io, Read mode, cv::Mat& out, std::vector<png_bytep>& rows) {
  png_structp p = png_create_read_struct(PNG_LIBPNG_VER_STRING, &io, on_error, on_warning);
  if (!p) return std::snprintf(io.message, sizeof io.message, "out of memory"), false;
  png_infop info = png_create_info_struct(p);
  if (!info || setjmp(png_jmpbuf(p))) {
    png_destroy_read_struct(&p, &info, nullptr);
    return false;
  }
  png_set_read_fn(p, &io, read_fn);
  png_read_info(p, info);
  png_uint_32 w = 0, h = 0;
  int depth = 0, color = 0;
  png_get_IHDR(p, info, &w, &h, &depth, &color, nullptr, nullptr, nullptr);
  if (w == 0 || h == 0 || w > (1u << 20) || h > (1u << 20) || double(w) * h > double(1u << 30))
    png_error(p, "image too large");
  const bool trns = png_get_valid(p, info, PNG_INFO_tRNS) != 0 && color != PNG_COLOR_TYPE_GRAY;
  const int type = mat_type(color, depth, trns, mode);
  out.create(int(h), int(w), type);
  const bool colour_out = CV_MAT_CN(type) > 1;
  if (depth == 16 && out.depth() == CV_8U) png_set_strip_16(p);
  if (depth == 16) png_set_swap(p);  // to little endian (the only hosts built for)
  if (CV_MAT_CN(type) < 4)
    png_set_strip_alpha(p);
  else
    png_set_tRNS_to_alpha(p);
  if (color == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(p);
  if ((color & PNG_COLOR_MASK_COLOR) == 0 && depth < 8) png_set_expand_gray_1_2_4_to_8(p);
  if ((color & PNG_COLOR_MASK_COLOR) && colour_out)
    png_set_bgr(p);
  else if (colour_out)
    png_set_gray_to_rgb(p);
  else
    png_set_rgb_to_gray(p, 1, 0.299, 0.587);
  png_set_interlace_handling(p);
  png_read_update_info(p, info);
  if (png_get_rowbytes(p, info) != out.cols * out.elemSize()) png_error(p, "unexpected PNG row layout");
  rows.resize(h);
  for (png_uint_32 y = 0; y < h; ++y) rows[y] = out.ptr<png_byte>(int(y));
  png_read_image(p, rows.data());
  png_read_end(p, nullptr);
  png_destroy_read_struct(&p, &info, nullptr);
  return true;
}

bool encode_raw(PngIo& io, const cv::Mat& m, std::vector<png_bytep>& rows) {
  png_structp p = png_create_write_struct(PNG_LIBPNG_VER_STRING, &io, on_error, on_warning);
  if (!p) return std::snprintf(io.message, sizeof io.message, "out of memory"), false;
  png_infop info = png_create_info_struct(p);
  if (!info || setjmp(png_jmpbuf(p))) {
    png_destroy_write_struct(&p, &info);
    return false;
  }
  png_set_write_fn(p, &io, write_fn, flush_fn);
  // OpenCV's defaults when no compression is asked for: speed over size.
  png_set_filter(p, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
  png_set_compression_level(p, 1);     // Z_BEST_SPEED
  png_set_compression_strategy(p, 3);  // Z_RLE
  const int cn = m.channels();
  const int color = cn == 1   ? PNG_COLOR_TYPE_GRAY
                    : cn == 2 ? PNG_COLOR_TYPE_GRAY_ALPHA
                    : cn == 3 ? PNG_COLOR_TYPE_RGB
                              : PNG_COLOR_TYPE_RGB_ALPHA;
  png_set_IHDR(p, info, png_uint_32(m.cols), png_uint_32(m.rows), m.depth() == CV_16U ? 16 : 8, color,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(p, info);
  if (cn >= 3) png_set_bgr(p);
  if (m.depth() == CV_16U) png_set_swap(p);
  rows.resize(std::size_t(m.rows));
  for (int y = 0; y < m.rows; ++y) rows[std::size_t(y)] = const_cast<png_bytep>(m.ptr<png_byte>(y));
  png_write_image(p, rows.data());
  png_write_end(p, info);
  png_destroy_write_struct(&p, &info);
  return true;
}

}  // namespace

cv::Mat decode_png(const std::string& bytes, Read mode, const std::string& name) {
  PngIo io;
  io.in = &bytes;
  cv::Mat out;
  std::vector<png_bytep> rows;
  if (!decode_raw(io, mode, out, rows))
    fail(ErrorKind::Input, "cannot decode image " + name + ": PNG: " + io.message);
  return out;
}

std::vector<unsigned char> encode_png(const cv::Mat& m) {
  if ((m.depth() != CV_8U && m.depth() != CV_16U) || m.channels() > 4)
    fail(ErrorKind::Input, "PNG holds 8- or 16-bit images with 1-4 channels only");
  std::vector<unsigned char> out;
  PngIo io;
  io.out = &out;
  std::vector<png_bytep> rows;
  if (!encode_raw(io, m, rows)) fail(ErrorKind::Input, std::string("PNG encoding failed: ") + io.message);
  return out;
}

}  // namespace dlsd::io::codec
