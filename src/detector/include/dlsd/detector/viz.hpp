// Pictures a person would rather look at than read: segments over the image, and the DF/AF.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dlsd/image.hpp"
#include "dlsd/segment.hpp"

namespace dlsd::viz {

// The grayscale image with the segments drawn in colour (hue by orientation), endpoints marked.
// `corner_origin`: coordinates have their origin at the top-left pixel corner (detect's
// convention); otherwise integer coordinates are pixel centres.
void save_overlay(const std::string& path, ImageView<const std::uint8_t> gray, const Segments& lines,
                  bool corner_origin = true);

// DF as a heat map (near lines bright) beside AF as hue (brightness fading with DF), one PNG.
void save_fields(const std::string& path, ImageView<const float> df, ImageView<const float> af, float r);

}  // namespace dlsd::viz
