// The reference's LSD for homography adaptation: pytlsd with its defaults (facts 4.1, 5.2).
#include <opencv2/imgproc.hpp>
#include <vector>

#include "dlsd/gt/ha.hpp"
#include "dlsd/lsd/lsd.hpp"

namespace dlsd::gt {

Detector default_detector() {
  return [](ImageView<const std::uint8_t> img) {
    Image<float> f(img.width, img.height);
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) f(x, y) = img(x, y);
    // pytlsd's settings (scale 0.8, sigma_scale 0.6, no density refinement), but endpoints in
    // the integer-pixel-centre convention: pytlsd's raw output sits +0.5 / scale px off in x and
    // y (+0.625 at scale 0.8; backward gradient without IPOL's compensation, facts 4.4), which
    // would shift every GT line off its image edge (docs/gt.md).
    lsd::Options o = lsd::pytlsd_options();
    o.coords = lsd::Coords::PixelCenter;
    const lsd::Result r = lsd::detect(ImageView<const float>(f.view()), o);
    Segments s;
    s.reserve(r.lines.size());
    for (const auto& d : r.lines) s.push_back(d.seg);
    return s;
  };
}
const char* default_detector_name() {
  return "dlsd_lsd";
}

// OpenCV's LSD (IPOL 1.6 code) without refinement, at the pytlsd parameters. Its output is
// already in integer-pixel-centre coordinates (forward gradient + IPOL's 0.5 compensation).
Detector opencv_detector() {
  return [](ImageView<const std::uint8_t> img) {
    const cv::Mat m(img.height, img.width, CV_8UC1, const_cast<std::uint8_t*>(img.data),
                    std::size_t(img.stride));
    auto lsd = cv::createLineSegmentDetector(cv::LSD_REFINE_NONE, 0.8, 0.6, 2.0, 22.5, 0.0, 0.0, 1024);
    std::vector<cv::Vec4f> lines;
    lsd->detect(m, lines);
    Segments s;
    s.reserve(lines.size());
    for (const auto& l : lines) s.push_back({l[0], l[1], l[2], l[3]});
    return s;
  };
}

}  // namespace dlsd::gt
