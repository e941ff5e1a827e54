// The smallest use of the library: detect DeepLSD segments in an image and print them.
//   build/example_detect_lines photo.jpg [weights.dlsd]   (or built against an install, docs/install.md)
#include <cstdio>
#include <exception>

#include "dlsd/detector/detector.hpp"
#include "dlsd/io/image_io.hpp"  // installed with the facade (OpenCV stays inside the library)

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s IMAGE [WEIGHTS]\n", argv[0]);
    return 1;
  }
  try {
    dlsd::DetectorOptions opt;            // the project's defaults (docs/detect.md), not the reference's
    if (argc > 2) opt.weights = argv[2];  // empty = the bundled model
    dlsd::Detector detector(opt);         // one per thread
    const auto gray = dlsd::io::load_gray(argv[1]);
    const dlsd::DetectResult r = detector.detect(gray.view());
    // Pixel-centre frame: the centre of the top-left pixel is (0, 0), whatever frame the model
    // was trained in; score = -log10(NFA) of the final segment.
    std::printf("%zu segments (%s); x1 y1 x2 y2 score, pixel-centre origin\n", r.lines.size(),
                detector.backend_name().c_str());
    for (std::size_t i = 0; i < r.lines.size(); ++i) {
      const auto& s = r.lines[i];
      std::printf("%.2f %.2f %.2f %.2f %.1f\n", s.x1, s.y1, s.x2, s.y2, r.scores[i]);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  return 0;
}
