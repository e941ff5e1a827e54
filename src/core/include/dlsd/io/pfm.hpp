// Portable Float Map (PFM), single channel ("Pf"): the standard format stores rows bottom to
// top; a negative scale means little-endian. We always write little-endian, top row last in
// the file as the standard requires, so any PFM reader shows the image upright.
#pragma once

#include <cstddef>
#include <string>

#include "dlsd/image.hpp"

namespace dlsd::io {

void write_pfm(const std::string& path, ImageView<const float> img);
// Reads a "Pf" (1-channel) file, plain or gzip-compressed (".gz"). Throws Error(Input).
Image<float> read_pfm(const std::string& path);
// The same from a file's bytes; `name` is used in messages.
Image<float> decode_pfm(const char* data, std::size_t size, const std::string& name);

}  // namespace dlsd::io
