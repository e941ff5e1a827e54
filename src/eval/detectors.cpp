#include "dlsd/eval/detectors.hpp"

#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "dlsd/error.hpp"
#include "dlsd/io/lines_io.hpp"
#include "dlsd/lsd/lsd.hpp"

namespace dlsd::eval {

NamedDetector opencv_lsd() {
  return {"opencv-lsd", [](ImageView<const std::uint8_t> gray, const std::string&) {
            const cv::Mat img(gray.height, gray.width, CV_8UC1, const_cast<std::uint8_t*>(gray.data),
                              std::size_t(gray.stride));
            std::vector<cv::Vec4f> raw;
            cv::createLineSegmentDetector(cv::LSD_REFINE_ADV)->detect(img, raw);
            Segments s;
            for (const cv::Vec4f& l : raw) s.push_back({l[0], l[1], l[2], l[3]});
            return s;
          }};
}

NamedDetector lines_from_files(const std::string& name, const std::string& dir, double pixel_offset) {
  if (!std::filesystem::is_directory(dir)) fail(ErrorKind::Input, "lines from files: no folder " + dir);
  return {name, [dir, pixel_offset](ImageView<const std::uint8_t> gray, const std::string& key) {
            for (const char* ext : {".json", ".csv", ".txt", ".npy"}) {
              const std::string p = dir + "/" + key + ext;
              if (!std::filesystem::exists(p)) continue;
              const io::LinesFile f = io::read_lines(p);
              io::check_image_size(f, p, gray.width, gray.height, "the image");
              Segments s = f.lines;
              for (Segment& l : s)
                l.x1 += pixel_offset, l.y1 += pixel_offset, l.x2 += pixel_offset, l.y2 += pixel_offset;
              return s;
            }
            fail(ErrorKind::Input, "lines from files: no " + dir + "/" + key + ".{json,csv,txt,npy}");
          }};
}

bool have_our_lsd() {
  return true;
}
namespace {
NamedDetector our_lsd(const std::string& name, lsd::Options opt) {
  opt.coords = lsd::Coords::PixelCenter;
  return {name, [opt](ImageView<const std::uint8_t> gray, const std::string&) {
            Segments s;
            for (const lsd::Detection& d : lsd::detect(gray, opt).lines) s.push_back(d.seg);
            return s;
          }};
}
}  // namespace

DetectorRegistry::DetectorRegistry() {
  add("opencv-lsd", "OpenCV 4 LSD (LSD_REFINE_ADV)", [] { return opencv_lsd(); });
  add("lsd", "our LSD 1.6 (src/lsd, defaults)", [] { return our_lsd("lsd", lsd::Options{}); });
  add("lsd-pytlsd", "our LSD, pytlsd variant as DeepLSD calls it", [] {
    lsd::Options o = lsd::pytlsd_options();
    return our_lsd("lsd-pytlsd", o);
  });
}

void DetectorRegistry::add(const std::string& name, const std::string& help, Factory f) {
  factories_[name] = {help, std::move(f)};
}

NamedDetector DetectorRegistry::make(const std::string& name) const {
  auto it = factories_.find(name);
  if (it == factories_.end()) {
    std::string known;
    for (const auto& n : names()) known += (known.empty() ? "" : ", ") + n;
    fail(ErrorKind::Usage, "unknown detector '" + name + "' (known: " + known + ", or files:NAME=DIR)");
  }
  return it->second.second();
}

std::vector<std::string> DetectorRegistry::names() const {
  std::vector<std::string> n;
  for (const auto& [k, v] : factories_) n.push_back(k);
  return n;
}

std::string DetectorRegistry::help() const {
  std::string h;
  for (const auto& [k, v] : factories_) h += "  " + k + ": " + v.first + "\n";
  return h;
}

}  // namespace dlsd::eval
