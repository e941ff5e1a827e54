// Line detectors side by side: every detector is a function (gray image, image key) -> segments
// in pixel-centre coordinates (integer = pixel centre, x = column). The key names the image
// uniquely within a run (e.g. "P1020177__clean_1"); detectors that read precomputed segments
// use it to find their file.
//
// Registering another detector is one line in make_detector() (detectors.cpp), or a call to
// DetectorRegistry::add() from the application (the CLI adds DeepLSD this way).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "dlsd/image.hpp"
#include "dlsd/segment.hpp"

namespace dlsd::eval {

using DetectFn = std::function<Segments(ImageView<const std::uint8_t> gray, const std::string& key)>;

struct NamedDetector {
  std::string name;  // column title of the tables
  DetectFn detect;
};

// OpenCV's LSD (createLineSegmentDetector(LSD_REFINE_ADV), other parameters default: the
// detector of ../shared/data/eval-reference).
NamedDetector opencv_lsd();
// Segments read with dlsd/io/lines_io.hpp from <dir>/<key>.{json,csv,txt,npy}; `pixel_offset` is
// added to every coordinate (e.g. -0.5 for files in pixel-corner convention).
NamedDetector lines_from_files(const std::string& name, const std::string& dir, double pixel_offset = 0.0);
// Our LSD (src/lsd) when it is built: "lsd" (LSD 1.6) and "lsd-pytlsd" (DeepLSD's variant).
bool have_our_lsd();

// Factory of detectors by name: the built-in ones plus those added by the application.
class DetectorRegistry {
 public:
  using Factory = std::function<NamedDetector()>;
  DetectorRegistry();  // opencv-lsd, lsd and lsd-pytlsd (when built)
  void add(const std::string& name, const std::string& help, Factory f);
  bool has(const std::string& name) const { return factories_.count(name) != 0; }
  // Throws dlsd::Error(Usage) listing the known names for an unknown one.
  NamedDetector make(const std::string& name) const;
  std::vector<std::string> names() const;
  std::string help() const;

 private:
  std::map<std::string, std::pair<std::string, Factory>> factories_;
};

}  // namespace dlsd::eval
