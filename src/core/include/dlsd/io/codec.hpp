// The project's image codecs, on the small C libraries (libpng, libjpeg) instead of OpenCV's
// imgcodecs, which links GDAL, GDCM, OpenEXR, poppler, HDF5... and costs ~0.4 s of start-up in
// every process (issue 19). Pixels are handed over as cv::Mat (opencv_core is cheap) in the
// layout cv::imdecode/cv::imwrite use: channels in BGR(A) order, 8- or 16-bit, rows top down.
// Every image read or write of the project goes through here.
#pragma once
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace dlsd::io::codec {

// The formats read and written, for messages, --help and the README.
inline constexpr const char* kFormats = "PNG, JPEG, binary PGM/PPM (P5/P6, 8/16-bit), PFM (Pf)";

enum class Read {
  Unchanged,  // as cv::IMREAD_UNCHANGED: the file's depth and channels (gray+alpha -> BGRA)
  Gray,       // as cv::IMREAD_GRAYSCALE: 8-bit gray (the decoder's own luma for JPEG)
};

// Decodes PNG, JPEG, PNM or PFM bytes; throws Error(Input) naming `name` for a corrupt file or an
// unsupported format. For JPEG, the first libjpeg warning (damaged data that libjpeg fills in) is
// stored in `*jpeg_warning` when given; a fatal libjpeg error is thrown with the prefix "JPEG: ".
cv::Mat decode(const std::string& bytes, Read mode, const std::string& name,
               std::string* jpeg_warning = nullptr);
bool is_jpeg(const std::string& bytes);

// Reads a file (as cv::imread; no standard input).
cv::Mat read(const std::string& path, Read mode);

// Encodes 8-bit gray/BGR/BGRA or 16-bit gray/BGR/BGRA `m`: ext ".png", ".jpg"/".jpeg" (8-bit gray
// or BGR; libjpeg's encoder with OpenCV's settings, so the bytes equal cv::imencode's), ".pgm"/".ppm"/
// ".pnm". Throws Error(Input) for an unsupported extension or pixel type.
std::vector<unsigned char> encode(const std::string& ext, const cv::Mat& m, int jpeg_quality = 95);

// True when the extension of `path` is one encode() writes.
bool can_write(const std::string& path);

// Writes `m` to `path`, format by extension; throws Error(Input) naming the file.
void write(const std::string& path, const cv::Mat& m, int jpeg_quality = 95);

// An 8-bit gray image after JPEG compression at `quality` (degradation for training and eval).
cv::Mat jpeg_roundtrip(const cv::Mat& gray8, int quality);

}  // namespace dlsd::io::codec
