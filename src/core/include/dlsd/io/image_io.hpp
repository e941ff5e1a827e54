// Image file reading with clear errors (never a crash or an empty image handed on).
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "dlsd/image.hpp"

namespace dlsd::io {

// How pixel values of 16-bit and floating-point images map to 0..255 (8-bit images are kept as
// they are, except with MinMax).
enum class PixelRange {
  // 16-bit: v * 255 / (2^b - 1), where b >= 8 is the fewest bits that hold the largest value,
  // so 8-, 10-, 12-, 14- and 16-bit data stored in 16-bit files all fill 0..255. Float: [0, 1]
  // when every value lies in it, else [0, 255] when every value lies in that, else min..max.
  Auto,
  Full,    // the container's range: 16-bit 0..65535, float 0..1 (values outside are clamped)
  MinMax,  // the image's own min..max, any depth (a flat image becomes 0)
};
PixelRange parse_pixel_range(const std::string& s);  // "auto" | "full" | "minmax"; Error(Usage)

struct LoadOptions {
  PixelRange range = PixelRange::Auto;
  // Pixels with an alpha channel are composited over this gray level (0..255):
  // gray = a * value + (1 - a) * background, a = alpha / alpha's maximum.
  double background = 255;
  // A damaged file (a JPEG that libjpeg decodes with a warning: truncated, corrupt data) is an
  // Error(Input) naming the file, unless this is set: then the decoded image (the missing part
  // filled by the decoder) is returned and this receives a message naming the file.
  std::function<void(const std::string&)> on_damaged;
};

// Reads PNG, JPEG, binary PGM/PPM or PFM (dlsd/io/codec.hpp) as 8-bit grayscale; other formats
// are an Error(Input) naming the supported ones. 8-bit files without alpha are read as
// cv::IMREAD_GRAYSCALE (what the reference's cv2.imread(path, 0) and the LSD reference outputs
// use); 16-bit and float files are scaled by `opt.range`; alpha is composited over
// `opt.background`. "-" reads the encoded file from standard input. Throws Error(Input) for a
// missing, unreadable, corrupt, truncated or 0x0 image.
Image<std::uint8_t> load_gray(const std::string& path, const LoadOptions& opt = {});

// The same from the bytes of an encoded file; `name` is used in messages.
Image<std::uint8_t> decode_gray(const std::string& bytes, const std::string& name,
                                const LoadOptions& opt = {});

// Writes an 8-bit grayscale or 3-channel (BGR, interleaved) image; format by extension.
// Throws Error(Input) if the file cannot be written.
void save_image(const std::string& path, const std::uint8_t* data, int width, int height, int channels);

}  // namespace dlsd::io
