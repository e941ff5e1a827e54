// The pseudo-GT file of one image, as written by `deeplsd gt` and read by the trainer
// (docs/gt.md "File format"): one 16-bit, 4-channel PNG `<stem>.gt.png` at the image's size.
//   cv::Mat channel 0 (PNG blue):  DF    u16 = round(DF / 16 * 65535), DF in [0, 16] px
//   cv::Mat channel 1 (PNG green): AF    u16 = round(AF / pi * 65536) mod 65536, AF in [0, pi)
//   cv::Mat channel 2 (PNG red):   count u16 = warps that saw the pixel
//   cv::Mat channel 3 (PNG alpha): hits  u16 = warps with DF < 1 at the pixel
// Resolution: 0.00025 px for DF, 4.8e-5 rad for AF. DF >= max_dist of the run means "no line
// within max_dist" (16 by default, the largest the file holds).
#pragma once

#include <string>

#include "dlsd/gt/ha.hpp"
#include "dlsd/image.hpp"

namespace dlsd::gt {

inline constexpr float kGtFileMaxDist = 16.0f;

// Writes atomically: to "<path>.part.png" first, then renamed onto path, so an interrupted run
// never leaves a truncated file under the final name. Throws Error(Input) on I/O failure.
void save_gt(const std::string& path, const GtFields& f);
// Throws Error(Input) naming the file for a missing, unreadable or wrong-format file.
GtFields load_gt(const std::string& path);

// The GT file name of an image, relative path kept: "a/b/img.jpg" -> "a/b/img.gt.png".
std::string gt_relative_path(const std::string& image_relative_path);

// A picture for checking, 4 tiles side by side: the image | DF (turbo colours from 0 = red to
// r = blue, white beyond r) | AF (hue = angle, black where DF >= r) | count (gray, 0..max).
// Format by extension (.jpg, .png). Throws Error(Input) if it cannot be written.
void save_visualization(const std::string& path, ImageView<const std::uint8_t> image, const GtFields& f,
                        float r = 5.0f);

}  // namespace dlsd::gt
