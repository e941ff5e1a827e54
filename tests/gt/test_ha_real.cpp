// Homography adaptation on real photos against human-annotated lines (York Urban, shared data;
// skipped without it): the GT of our pipeline must put its lines on the annotated ones, which
// checks the whole coordinate chain (warps, LSD convention, mapping back, rasterization).
#include <gtest/gtest.h>

#include <algorithm>

#include "dlsd/eval/york_urban.hpp"
#include "dlsd/gt/ha.hpp"
#include "dlsd/io/image_io.hpp"
#include "support/test_paths.hpp"

namespace {

using namespace dlsd::gt;

TEST(HomographyAdaptationReal, LinesLieOnYorkUrbanAnnotations) {
  DLSD_REQUIRE_SHARED_DATA();
  const std::string root = dlsd::test::shared_data() + "/yorkurban-val/";
  const dlsd::eval::YorkUrbanSet york = dlsd::eval::load_york_urban(root);
  // Images whose annotations are one line per edge (in others, e.g. P1020819, thin bars are
  // annotated by their middle while LSD finds both edges, so medians of 1-1.6 px are normal).
  double sum = 0;
  int count = 0;
  for (const char* id : {"P1020177", "P1020833", "P1020841", "P1020871"}) {
    const auto it =
        std::find_if(york.images.begin(), york.images.end(), [&](const auto& im) { return im.id == id; });
    ASSERT_NE(it, york.images.end()) << id;
    const auto img = dlsd::io::load_gray(it->image_path);
    const dlsd::Segments& lines = it->gt_lines;  // 0-based: pixel centres
    ASSERT_GT(lines.size(), 20u);
    HaOptions opt;
    opt.num_warps = 20;
    opt.threads = 2;
    const GtFields g = homography_adaptation(img.view(), default_detector(), opt);
    // Sample points along each annotated line (away from its ends) and read the GT DF there.
    std::vector<double> d;
    for (const auto& s : lines) {
      const double len = s.length();
      for (double t = 5; t < len - 5; t += 2) {
        const double x = s.x1 + (s.x2 - s.x1) * t / len, y = s.y1 + (s.y2 - s.y1) * t / len;
        const int xi = int(std::lround(x)), yi = int(std::lround(y));
        if (xi < 0 || yi < 0 || xi >= img.width() || yi >= img.height()) continue;
        d.push_back(g.df(xi, yi));
      }
    }
    ASSERT_GT(d.size(), 500u);
    std::sort(d.begin(), d.end());
    const double med = d[d.size() / 2];
    const double near = double(std::lower_bound(d.begin(), d.end(), 1.5) - d.begin()) / double(d.size());
    std::printf(
        "%s: %zu points on annotated lines: median GT DF %.2f px, %.0f %% within 1.5 px; q25 %.2f q75 %.2f\n",
        id, d.size(), med, 100 * near, d[d.size() / 4], d[3 * d.size() / 4]);
    EXPECT_LT(med, 0.8) << id;
    EXPECT_GT(near, 0.75) << id;
    sum += med;
    ++count;
  }
  // Measured (N = 20): medians 0.43 / 0.70 / 0.58 / 0.53 px, mean 0.56. With pytlsd's raw
  // coordinates (+0.625 px in x and y, docs/gt.md) they are 0.71 / 0.79 / 0.83 / 0.86, mean 0.80.
  EXPECT_LT(sum / count, 0.65);
}

}  // namespace
