// JPEG through libjpeg, with the settings of OpenCV 4.6's JPEG codec (grfmt_jpeg.cpp), so that
// pixels (and encoded bytes) equal what cv::imdecode / cv::imencode gave before issue 19.
#include <cstddef>
#include <cstdio>
#include <cstdlib>
// jpeglib.h needs size_t and FILE declared first.
#include <jpeglib.h>

#include <csetjmp>
#include <cstring>

#include "codec_internal.hpp"
#include "dlsd/error.hpp"

namespace dlsd::io::codec {
namespace {

struct JpegErrors {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
  char warning[JMSG_LENGTH_MAX];
  bool warned;
};

void error_exit(j_common_ptr c) {
  auto* e = reinterpret_cast<JpegErrors*>(c->err);
  c->err->format_message(c, e->message);
  std::longjmp(e->jump, 1);
}

// libjpeg reports damaged data ("Premature end of JPEG file", "Corrupt JPEG data: ...") as
// warnings and fills in the missing part; the first one is kept, nothing goes to stderr.
void emit_message(j_common_ptr c, int level) {
  auto* e = reinterpret_cast<JpegErrors*>(c->err);
  if (level >= 0 || e->warned) return;  // trace messages; only the first warning is kept
  c->err->format_message(c, e->warning);
  e->warned = true;
}

// OpenCV's icvCvt_CMYK2Gray_8u_C4C1R / icvCvt_CMYK2BGR_8u_C4C3R: inverted (Adobe) CMYK.
void cmyk_row(const JSAMPLE* src, std::uint8_t* dst, int width, bool gray) {
  for (int x = 0; x < width; ++x, src += 4) {
    const int k = src[3];
    const int c = k - ((255 - src[0]) * k >> 8), m = k - ((255 - src[1]) * k >> 8),
              y = k - ((255 - src[2]) * k >> 8);
    if (gray) {
      dst[x] = luma_q14(c, m, y);
    } else {
      dst[3 * x] = std::uint8_t(y), dst[3 * x + 1] = std::uint8_t(m), dst[3 * x + 2] = std::uint8_t(c);
    }
  }
}

// The EXIF orientation (tag 0x0112 of IFD0) of an APP1 "Exif" marker, 1 when there is none.
int exif_orientation(const jpeg_decompress_struct& cinfo) {
  for (jpeg_saved_marker_ptr m = cinfo.marker_list; m; m = m->next) {
    if (m->marker != JPEG_APP0 + 1 || m->data_length < 14 || std::memcmp(m->data, "Exif\0\0", 6) != 0)
      continue;
    const std::uint8_t* t = m->data + 6;
    const std::size_t n = m->data_length - 6;
    const bool le = t[0] == 'I' && t[1] == 'I';
    if (!le && !(t[0] == 'M' && t[1] == 'M')) return 1;
    auto u16 = [&](std::size_t o) { return le ? t[o] | t[o + 1] << 8 : t[o] << 8 | t[o + 1]; };
    auto u32 = [&](std::size_t o) {
      return std::size_t(u16(le ? o + 2 : o)) << 16 | std::size_t(u16(le ? o : o + 2));
    };
    const std::size_t ifd = u32(4);
    if (ifd + 2 > n) return 1;
    const std::size_t count = std::size_t(u16(ifd));
    for (std::size_t i = 0; i < count && ifd + 2 + 12 * (i + 1) <= n; ++i) {
      const std::size_t e = ifd + 2 + 12 * i;
      if (u16(e) == 0x0112) return u16(e + 8);
    }
    return 1;
  }
  return 1;
}

// As OpenCV's ApplyExifOrientation (loadsave.cpp), which cv::imdecode runs unless UNCHANGED.
void apply_orientation(cv::Mat& m, int o) {
  if (o >= 5 && o <= 8) cv::transpose(m, m);
  if (o == 2 || o == 6) cv::flip(m, m, 1);
  if (o == 3 || o == 7) cv::flip(m, m, -1);
  if (o == 4 || o == 8) cv::flip(m, m, 0);
}

// Fills `out`; returns false after a fatal libjpeg error (message in e.message). Only C objects
// live across setjmp; `out` is allocated before any longjmp can skip its destructor.
bool decode_raw(const std::string& bytes, Read mode, JpegErrors& e, cv::Mat& out, int& orientation) {
  jpeg_decompress_struct cinfo{};
  cinfo.err = jpeg_std_error(&e.mgr);
  e.mgr.error_exit = error_exit;
  e.mgr.emit_message = emit_message;
  cv::Mat cmyk_buf;
  if (setjmp(e.jump)) {
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, reinterpret_cast<const unsigned char*>(bytes.data()),
               static_cast<unsigned long>(bytes.size()));
  jpeg_save_markers(&cinfo, JPEG_APP0 + 1, 0xffff);
  jpeg_read_header(&cinfo, TRUE);
  const bool cmyk = cinfo.num_components == 4;
  const bool gray = mode == Read::Gray || cinfo.num_components == 1;
  cinfo.out_color_space = cmyk ? JCS_CMYK : gray ? JCS_GRAYSCALE : JCS_EXT_BGR;
  jpeg_start_decompress(&cinfo);
  out.create(int(cinfo.output_height), int(cinfo.output_width), gray ? CV_8UC1 : CV_8UC3);
  if (cmyk) cmyk_buf.create(1, int(cinfo.output_width) * 4, CV_8UC1);
  while (cinfo.output_scanline < cinfo.output_height) {
    std::uint8_t* row = out.ptr<std::uint8_t>(int(cinfo.output_scanline));
    JSAMPROW p = cmyk ? cmyk_buf.ptr<std::uint8_t>() : row;
    jpeg_read_scanlines(&cinfo, &p, 1);
    if (cmyk) cmyk_row(p, row, out.cols, gray);
  }
  orientation = exif_orientation(cinfo);
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return true;
}

}  // namespace

cv::Mat decode_jpeg(const std::string& bytes, Read mode, const std::string& name, std::string* warning) {
  JpegErrors e{};
  cv::Mat out;
  int orientation = 1;
  if (!decode_raw(bytes, mode, e, out, orientation)) {
    if (!warning) fail(ErrorKind::Input, "cannot decode image " + name + ": JPEG: " + e.message);
    *warning = e.message;
    return {};
  }
  if (warning) *warning = e.warned ? e.warning : "";
  if (mode != Read::Unchanged) apply_orientation(out, orientation);
  return out;
}

namespace {
bool encode_raw(const cv::Mat& m, int quality, JpegErrors& e, unsigned char*& buf, unsigned long& size) {
  jpeg_compress_struct cinfo{};
  cinfo.err = jpeg_std_error(&e.mgr);
  e.mgr.error_exit = error_exit;
  e.mgr.emit_message = emit_message;
  if (setjmp(e.jump)) {
    jpeg_destroy_compress(&cinfo);
    return false;
  }
  jpeg_create_compress(&cinfo);
  jpeg_mem_dest(&cinfo, &buf, &size);
  cinfo.image_width = JDIMENSION(m.cols);
  cinfo.image_height = JDIMENSION(m.rows);
  cinfo.input_components = m.channels();
  cinfo.in_color_space = m.channels() == 1 ? JCS_GRAYSCALE : JCS_EXT_BGR;
  jpeg_set_defaults(&cinfo);
  jpeg_set_quality(&cinfo, quality, TRUE);  // limited to baseline values, as OpenCV
  jpeg_start_compress(&cinfo, TRUE);
  while (cinfo.next_scanline < cinfo.image_height) {
    JSAMPROW p = const_cast<JSAMPROW>(m.ptr<std::uint8_t>(int(cinfo.next_scanline)));
    jpeg_write_scanlines(&cinfo, &p, 1);
  }
  jpeg_finish_compress(&cinfo);
  jpeg_destroy_compress(&cinfo);
  return true;
}
}  // namespace

std::vector<unsigned char> encode_jpeg(const cv::Mat& m, int quality) {
  if (m.depth() != CV_8U || (m.channels() != 1 && m.channels() != 3))
    fail(ErrorKind::Input, "JPEG holds 8-bit gray or colour images only");
  const cv::Mat c = m.isContinuous() ? m : m.clone();
  JpegErrors e{};
  unsigned char* buf = nullptr;
  unsigned long size = 0;
  const bool ok = encode_raw(c, quality, e, buf, size);
  std::vector<unsigned char> out;
  if (ok) out.assign(buf, buf + size);
  std::free(buf);
  if (!ok) fail(ErrorKind::Input, std::string("JPEG encoding failed: ") + e.message);
  return out;
}

}  // namespace dlsd::io::codec
