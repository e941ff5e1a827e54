// Per-format halves of dlsd/io/codec.hpp (codec.cpp dispatches by signature and extension).
#pragma once
#include <cstdint>

#include "dlsd/io/codec.hpp"

namespace dlsd::io::codec {
// BT.601 luma in Q14 with rounding, as OpenCV's imgcodecs (utils.cpp icvCvt_*2Gray) computes it.
inline std::uint8_t luma_q14(int r, int g, int b) {
  return std::uint8_t((r * 4899 + g * 9617 + b * 1868 + (1 << 13)) >> 14);
}

cv::Mat decode_jpeg(const std::string& bytes, Read mode, const std::string& name, std::string* warning);
std::vector<unsigned char> encode_jpeg(const cv::Mat& m, int quality);
cv::Mat decode_png(const std::string& bytes, Read mode, const std::string& name);
std::vector<unsigned char> encode_png(const cv::Mat& m);
}  // namespace dlsd::io::codec
