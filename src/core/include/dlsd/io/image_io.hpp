// Image file reading with clear errors (never a crash or an empty image handed on).
#pragma once

#include <cstdint>
#include <string>

#include "dlsd/image.hpp"

namespace dlsd::io {

// Reads any format OpenCV decodes, as 8-bit grayscale with cv::IMREAD_GRAYSCALE (what the
// reference's cv2.imread(path, 0) and the LSD reference outputs use). Throws Error(Input) for a missing, unreadable, corrupt or 0x0 image.
Image<std::uint8_t> load_gray(const std::string& path);

// Writes an 8-bit grayscale or 3-channel (BGR, interleaved) image; format by extension.
// Throws Error(Input) if the file cannot be written.
void save_image(const std::string& path, const std::uint8_t* data, int width, int height, int channels);

}  // namespace dlsd::io
