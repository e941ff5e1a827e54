// Detector facade: weights handling, option validation, coordinates in input pixels.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "dlsd/detector/detector.hpp"
#include "dlsd/error.hpp"
#include "dlsd/gt/rasterize.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/net/weights_io.hpp"
#include "dlsd/refine/grad_fit.hpp"
#include "support/test_paths.hpp"

namespace fs = std::filesystem;

namespace {

fs::path tmpdir() {
  auto d = fs::temp_directory_path() / ("dlsd_detector_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

std::string tiny_weights() {
  const auto p = (tmpdir() / "tiny.dlsd").string();
  if (!fs::exists(p)) dlsd::net::save_weights(p, dlsd::net::random_weights(dlsd::net::NetConfig::tiny(), 7));
  return p;
}

// The bundled model (real weights: lines are found), or "" when absent.
std::string bundled_model() {
  const fs::path p = fs::path(dlsd::test::source_dir()) / "models" / "deeplsd.dlsd";
  return fs::exists(p) ? p.string() : "";
}

dlsd::ErrorKind error_kind(const std::function<void()>& f) {
  try {
    f();
  } catch (const dlsd::Error& e) {
    return e.kind();
  }
  return dlsd::ErrorKind::Internal;  // "no error" is reported as a mismatch below
}

// The CPU stage alone on fields rasterized from known segments (standing in for the network),
// with the tiny random weights and the CPU device.
dlsd::DetectResult lines_on_fields(dlsd::DetectorOptions o, const dlsd::Image<std::uint8_t>& img,
                                   const dlsd::gt::Raster& f) {
  o.weights = tiny_weights();
  o.device = "cpu";
  dlsd::Detector d(o);
  dlsd::DetectResult r;
  r.width = img.width();
  r.height = img.height();
  r.fields = {f.df, f.af};
  d.lines(img.view(), r);
  return r;
}

// Largest over `lines` of the distance to the closest line of `truth` (the farther endpoint).
double worst_distance_to_truth(const dlsd::Segments& lines, const dlsd::Segments& truth) {
  double worst = 0;
  for (const auto& s : lines) {
    double best = 1e9;
    for (const auto& t : truth) {
      const double dx = t.x2 - t.x1, dy = t.y2 - t.y1, n = std::hypot(dx, dy);
      auto dist = [&](double x, double y) { return std::fabs(dy * (x - t.x1) - dx * (y - t.y1)) / n; };
      best = std::min(best, std::max(dist(s.x1, s.y1), dist(s.x2, s.y2)));
    }
    worst = std::max(worst, best);
  }
  return worst;
}

}  // namespace

TEST(Detector, MissingOrCorruptWeightsAreInputErrors) {
  dlsd::DetectorOptions o;
  o.weights = (tmpdir() / "none.dlsd").string();
  EXPECT_EQ(error_kind([&] { dlsd::Detector d(o); }), dlsd::ErrorKind::Input);
  const auto bad = tmpdir() / "bad.dlsd";
  std::ofstream(bad) << "not a weight file";
  o.weights = bad.string();
  EXPECT_EQ(error_kind([&] { dlsd::Detector d(o); }), dlsd::ErrorKind::Input);
}

// One Model, read once, shared by Detectors on two threads: each gives the serial result.
TEST(Detector, OneModelSharedByDetectorsOnSeveralThreads) {
  const auto tiny = dlsd::Model::load(tiny_weights());
  EXPECT_TRUE(tiny->is_tiny());
  EXPECT_EQ(tiny->path(), tiny_weights());
  if (bundled_model().empty()) GTEST_SKIP() << "models/deeplsd.dlsd is absent";
  const auto model = dlsd::Model::load(bundled_model());
  dlsd::Image<std::uint8_t> img(48, 40);
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) img(x, y) = std::uint8_t(x < 20 || y > 30 ? 40 : 200);
  dlsd::DetectorOptions o;
  o.device = "cpu";
  o.threads = 1;
  o.weights = bundled_model();
  const dlsd::DetectResult serial = dlsd::Detector(o).detect(img.view());
  // The two edges of the bright quadrant (x = 19.5, y = 30.5) are found.
  ASSERT_GE(serial.lines.size(), 2u);
  o.weights = "/nonexistent.dlsd";  // ignored: the model is given
  std::vector<dlsd::DetectResult> got(2);
  std::vector<std::thread> pool;
  for (int t = 0; t < 2; ++t)
    pool.emplace_back([&, t] {
      dlsd::Detector d(o, model);
      EXPECT_EQ(d.model(), model);
      for (int k = 0; k < 3; ++k) got[std::size_t(t)] = d.detect(img.view());
    });
  for (auto& t : pool) t.join();
  EXPECT_EQ(model.use_count(), 1);  // the Detectors are gone, nothing else holds it
  for (const auto& r : got) {
    ASSERT_EQ(r.lines.size(), serial.lines.size());
    EXPECT_EQ(r.scores, serial.scores);
    for (std::size_t i = 0; i < r.lines.size(); ++i) {
      EXPECT_EQ(r.lines[i].x1, serial.lines[i].x1);
      EXPECT_EQ(r.lines[i].y1, serial.lines[i].y1);
      EXPECT_EQ(r.lines[i].x2, serial.lines[i].x2);
      EXPECT_EQ(r.lines[i].y2, serial.lines[i].y2);
    }
    EXPECT_EQ(r.fields.df.vec(), serial.fields.df.vec());
    EXPECT_EQ(r.fields.af.vec(), serial.fields.af.vec());
  }
  EXPECT_EQ(error_kind([] { dlsd::Model::load("/nonexistent/none.dlsd"); }), dlsd::ErrorKind::Input);
}

TEST(Detector, BadOptionsAreUsageErrors) {
  dlsd::DetectorOptions o;
  o.weights = tiny_weights();
  o.device = "tpu";
  EXPECT_EQ(error_kind([&] { dlsd::Detector d(o); }), dlsd::ErrorKind::Usage);
  o.device = "cpu";
  o.max_side = 3;
  EXPECT_EQ(error_kind([&] { dlsd::Detector d(o); }), dlsd::ErrorKind::Usage);
  o.max_side = 0;
  o.min_length = -1;
  EXPECT_EQ(error_kind([&] { dlsd::Detector d(o); }), dlsd::ErrorKind::Usage);
  o.min_length = 0;
  o.precision = "fp8";
  EXPECT_EQ(error_kind([&] { dlsd::Detector d(o); }), dlsd::ErrorKind::Usage);
}

// Releasing the network's memory between images changes nothing but where the activations live:
// the next image obtains them again and gets the same fields and lines.
TEST(Detector, ReleasedNetworkMemoryIsObtainedAgain) {
  dlsd::DetectorOptions o;
  o.weights = tiny_weights();
  o.device = "cpu";
  dlsd::Detector d(o);
  dlsd::Image<std::uint8_t> img(96, 80, 30);
  for (int y = 20; y < 60; ++y)
    for (int x = 15; x < 70; ++x) img(x, y) = 220;
  const dlsd::DetectResult first = d.detect(img.view());
  d.release_network_memory();
  dlsd::DetectResult again = d.fields(img.view());
  d.release_network_memory();  // between fields() and lines(), as deeplsd detect does
  d.lines(img.view(), again);
  EXPECT_TRUE(std::equal(first.fields.df.data(), first.fields.df.data() + 96 * 80, again.fields.df.data()));
  EXPECT_TRUE(std::equal(first.fields.af.data(), first.fields.af.data() + 96 * 80, again.fields.af.data()));
  ASSERT_EQ(first.lines.size(), again.lines.size());
  for (std::size_t i = 0; i < first.lines.size(); ++i) EXPECT_EQ(first.lines[i].x1, again.lines[i].x1);
}

TEST(Detector, EmptyImageIsInputError) {
  dlsd::DetectorOptions o;
  o.weights = tiny_weights();
  o.device = "cpu";
  dlsd::Detector d(o);
  dlsd::Image<std::uint8_t> empty;
  EXPECT_EQ(error_kind([&] { d.detect(empty.view()); }), dlsd::ErrorKind::Input);
}

TEST(Detector, MaxSideKeepsInputCoordinatesAndFieldSize) {
  if (bundled_model().empty()) GTEST_SKIP() << "models/deeplsd.dlsd is absent";
  dlsd::DetectorOptions o;
  o.weights = bundled_model();
  o.device = "cpu";
  o.max_side = 40;
  o.lines.filtering = dlsd::detector::Filtering::Off;
  dlsd::Detector d(o);
  dlsd::Image<std::uint8_t> img(100, 60, 30);
  for (int y = 20; y < 45; ++y)
    for (int x = 15; x < 80; ++x) img(x, y) = 220;
  const auto r = d.detect(img.view());
  EXPECT_EQ(r.width, 100);
  EXPECT_EQ(r.height, 60);
  EXPECT_EQ(r.fields.df.width(), 40);
  EXPECT_EQ(r.fields.df.height(), 24);
  EXPECT_EQ(r.lines.size(), r.scores.size());
  // Found at 40 x 24 and scaled back: on the rectangle's edges in input pixels (x = 14.5, 79.5,
  // y = 19.5, 44.5) within 4 px, i.e. 1.6 processing pixels (measured worst: 3.0, the top edge
  // one processing pixel high); lines left at the processing scale would be 10-40 px off.
  ASSERT_GE(r.lines.size(), 2u);
  const dlsd::Segments truth{
      {14.5, 19.5, 79.5, 19.5}, {79.5, 19.5, 79.5, 44.5}, {79.5, 44.5, 14.5, 44.5}, {14.5, 44.5, 14.5, 19.5}};
  EXPECT_LT(worst_distance_to_truth(r.lines, truth), 4.0);
  ASSERT_FALSE(r.timings.empty());
}

TEST(Detector, RefineKeepsLinesOnTheTrueEdges) {
  // CPU stage only: fields rasterized from a known rectangle stand in for the network output.
  dlsd::DetectorOptions o;
  o.weights = tiny_weights();
  o.device = "cpu";
  o.refine = true;
  dlsd::Detector d(o);
  const int w = 120, h = 90;
  dlsd::Image<std::uint8_t> img(w, h, 40);
  for (int y = 30; y < 60; ++y)
    for (int x = 25; x < 95; ++x) img(x, y) = 200;
  // Edges in pixel-centre coordinates lie half-way between the last dark and first bright pixel.
  const dlsd::Segments truth{
      {24.5, 29.5, 94.5, 29.5}, {94.5, 29.5, 94.5, 59.5}, {94.5, 59.5, 24.5, 59.5}, {24.5, 59.5, 24.5, 29.5}};
  dlsd::gt::RasterOptions ro;
  ro.max_dist = 5;
  const auto f = dlsd::gt::rasterize(truth, w, h, ro);
  dlsd::DetectResult r;
  r.width = w;
  r.height = h;
  r.fields = {f.df, f.af};
  d.lines(img.view(), r);
  ASSERT_EQ(r.lines.size(), 4u);
  EXPECT_LT(worst_distance_to_truth(r.lines, truth), 0.3);
  EXPECT_EQ(r.vp_index.size(), r.lines.size());
  bool timed = false;
  for (const auto& t : r.timings) timed |= t.stage == "refine";
  EXPECT_TRUE(timed);
}

// --min-length and --max-lines against the unfiltered result (the oracle): the filtered runs
// must return exactly the full run's segments of length >= L, and its N best-scoring ones in
// their original order.
TEST(Detector, MinLengthAndMaxLinesSelectFromTheFullResult) {
  const int w = 160, h = 120;
  const dlsd::Segments truth{{10.5, 10.5, 150.5, 10.5},  {20.5, 30.5, 60.5, 30.5},
                             {15.5, 50.5, 15.5, 110.5},  {40.5, 60.5, 40.5, 80.5},
                             {70.5, 50.5, 140.5, 100.5}, {100.5, 20.5, 125.5, 20.5},
                             {60.5, 105.5, 150.5, 105.5}};
  dlsd::gt::RasterOptions ro;
  ro.max_dist = 5;
  const auto f = dlsd::gt::rasterize(truth, w, h, ro);
  dlsd::Image<std::uint8_t> img(w, h, 40);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (f.df(x, y) < 1.0f) img(x, y) = 210;
  auto run = [&](double min_length, int max_lines) {
    dlsd::DetectorOptions o;
    o.min_length = min_length;
    o.max_lines = max_lines;
    return lines_on_fields(o, img, f);
  };
  const auto all = run(0, 0);
  ASSERT_GE(all.lines.size(), 6u);
  auto same = [](const dlsd::Segment& a, const dlsd::Segment& b) {
    return a.x1 == b.x1 && a.y1 == b.y1 && a.x2 == b.x2 && a.y2 == b.y2;
  };
  const auto longer = run(45, 0);
  std::size_t k = 0;
  for (std::size_t i = 0; i < all.lines.size(); ++i) {
    if (all.lines[i].length() < 45) continue;
    ASSERT_LT(k, longer.lines.size());
    EXPECT_TRUE(same(all.lines[i], longer.lines[k])) << i;
    EXPECT_EQ(all.scores[i], longer.scores[k]);
    ++k;
  }
  EXPECT_EQ(k, longer.lines.size());
  EXPECT_LT(longer.lines.size(), all.lines.size());  // some are shorter than 45 px
  const auto best = run(0, 3);
  ASSERT_EQ(best.lines.size(), 3u);
  std::vector<double> sorted = all.scores;
  std::sort(sorted.begin(), sorted.end(), std::greater<>());
  for (std::size_t i = 0; i < 3; ++i) EXPECT_GE(best.scores[i], sorted[2]);
  std::size_t j = 0;  // the three keep the full run's order
  for (std::size_t i = 0; i < all.lines.size() && j < 3; ++i)
    if (same(all.lines[i], best.lines[j])) ++j;
  EXPECT_EQ(j, 3u);
}

// An anti-aliased bright rectangle whose edges sit at fractional pixel positions (pixel-centre
// coordinates; pixel (x, y) covers [x - 0.5, x + 0.5] x [y - 0.5, y + 0.5]), and its four edges.
namespace {
struct Rectangle {
  int w = 120, h = 90;
  double x0 = 24.3, x1 = 94.7, y0 = 29.6, y1 = 59.2;
  dlsd::Segments edges{{x0, y0, x1, y0}, {x1, y0, x1, y1}, {x1, y1, x0, y1}, {x0, y1, x0, y0}};
  dlsd::Image<std::uint8_t> image() const {
    auto cover = [](double p, double a, double b) {
      return std::clamp(std::min(p + 0.5, b) - std::max(p - 0.5, a), 0.0, 1.0);
    };
    dlsd::Image<std::uint8_t> img(w, h, 40);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        img(x, y) = std::uint8_t(std::lround(40 + 160 * cover(x, x0, x1) * cover(y, y0, y1)));
    return img;
  }
};
}  // namespace

// The DF fit (default) against the reference pipeline (df_fit = false) on exact fields of a
// rectangle whose edges sit at fractional pixel positions: LSD's centroid is biased by the
// sub-pixel phase, the fit removes it. Oracle: the known edges.
TEST(Detector, DfFitRemovesTheSubPixelPhaseBias) {
  const Rectangle R;
  const int w = R.w, h = R.h;
  const dlsd::Segments& truth = R.edges;
  const dlsd::Image<std::uint8_t> img = R.image();
  dlsd::gt::RasterOptions ro;
  ro.max_dist = 5;
  const auto f = dlsd::gt::rasterize(truth, w, h, ro);
  auto worst_error = [&](bool fit) {
    dlsd::DetectorOptions o;
    o.df_fit = fit;
    o.grad_fit = false;  // the DF fit alone (the gradient fit has its own test below)
    const dlsd::DetectResult r = lines_on_fields(o, img, f);
    EXPECT_EQ(r.lines.size(), 4u) << "fit " << fit;
    return worst_distance_to_truth(r.lines, truth);
  };
  const double with_fit = worst_error(true), without = worst_error(false);
  EXPECT_LT(with_fit, 0.02);
  EXPECT_GT(without, 0.1);  // the bias the fit exists for (measured: see the message)
  std::printf("worst edge error: %.4f px with the DF fit, %.4f px without\n", with_fit, without);
}

// The gradient fit (default) when the fields are off: the same anti-aliased rectangle, but the
// DF and AF drawn from edges shifted by (0.3, -0.25) px, as a network's small errors would be.
// The fit must bring the lines back to the image's edges; without it they stay on the fields'.
// Oracle: the known edges of the image.
TEST(Detector, GradFitMovesLinesFromOffsetFieldsToTheImageEdges) {
  const Rectangle R;
  const int w = R.w, h = R.h;
  const dlsd::Segments& truth = R.edges;
  const dlsd::Image<std::uint8_t> img = R.image();
  dlsd::Segments off = truth;
  for (auto& s : off) s.x1 += 0.3, s.x2 += 0.3, s.y1 -= 0.25, s.y2 -= 0.25;
  dlsd::gt::RasterOptions ro;
  ro.max_dist = 5;
  const auto f = dlsd::gt::rasterize(off, w, h, ro);
  auto worst_error = [&](bool grad_fit) {
    dlsd::DetectorOptions o;
    o.grad_fit = grad_fit;
    const dlsd::DetectResult r = lines_on_fields(o, img, f);
    EXPECT_EQ(r.lines.size(), 4u) << "grad_fit " << grad_fit;
    return worst_distance_to_truth(r.lines, truth);
  };
  const double with_fit = worst_error(true), without = worst_error(false);
  EXPECT_LT(with_fit, 0.08);  // measured 0.047: the corners' other edge disturbs the last columns
  EXPECT_GT(without, 0.2);
  std::printf("worst edge error: %.4f px with the gradient fit, %.4f px without\n", with_fit, without);
}

bool same_lines(const dlsd::Segments& a, const dlsd::Segments& b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](const auto& p, const auto& q) {
           return p.x1 == q.x1 && p.y1 == q.y1 && p.x2 == q.x2 && p.y2 == q.y2;
         });
}

TEST(Detector, EachPlaneOfAnImageIsMadeOnce) {
  // The seam injected through DetectorOptions: every full-size plane lines() makes, per call.
  const Rectangle R;
  const dlsd::Image<std::uint8_t> img = R.image();
  dlsd::gt::RasterOptions ro;
  ro.max_dist = 5;
  const auto f = dlsd::gt::rasterize(R.edges, R.w, R.h, ro);
  for (const bool grad_fit : {true, false}) {
    std::map<std::string, int> made;
    dlsd::DetectorOptions o;
    o.grad_fit = grad_fit;
    const dlsd::DetectResult plain = lines_on_fields(o, img, f);
    o.plane_log = [&](const char* name, std::size_t) { ++made[name]; };
    const dlsd::DetectResult r = lines_on_fields(o, img, f);
    ASSERT_EQ(r.lines.size(), 4u);
    EXPECT_TRUE(same_lines(r.lines, plain.lines)) << "the seam does not change the result";
    std::map<std::string, int> want{{"angle", 1},           {"blur", 1},      {"magnitude", 1},
                                    {"nfa_faint_words", 1}, {"nfa_words", 1}, {"oriented", 1},
                                    {"valley_angle", 1}};
    if (grad_fit) want["fit_blur"] = 1;
    EXPECT_EQ(made, want) << "grad_fit " << grad_fit;
  }
  // The fit on the validation's blur (grad_fit_sigma = nfa_sigma): one blur serves both, and
  // the fit still runs (it moves the lines).
  std::map<std::string, int> made;
  dlsd::DetectorOptions o;
  o.grad_fit_sigma = o.lines.nfa_sigma;
  o.plane_log = [&](const char* name, std::size_t) { ++made[name]; };
  const dlsd::DetectResult one = lines_on_fields(o, img, f);
  ASSERT_EQ(one.lines.size(), 4u);
  const std::map<std::string, int> want{{"angle", 1},           {"blur", 1},      {"magnitude", 1},
                                        {"nfa_faint_words", 1}, {"nfa_words", 1}, {"oriented", 1},
                                        {"valley_angle", 1}};
  EXPECT_EQ(made, want);
  dlsd::DetectorOptions nofit;
  nofit.grad_fit = false;
  EXPECT_FALSE(same_lines(one.lines, lines_on_fields(nofit, img, f).lines));
}

TEST(Detector, GradFitSigmaDefaultIsTheFitsOwn) {
  EXPECT_EQ(dlsd::DetectorOptions{}.grad_fit_sigma, dlsd::refine::GradFitOptions{}.sigma);
  dlsd::DetectorOptions o;
  o.weights = tiny_weights();
  o.device = "cpu";
  o.grad_fit_sigma = -1;
  EXPECT_EQ(error_kind([&] { dlsd::Detector d(o); }), dlsd::ErrorKind::Usage);
}

TEST(Detector, ProcessingImageIsMadeOnceByFields) {
  dlsd::DetectorOptions o;
  o.weights = tiny_weights();
  o.device = "cpu";
  o.max_side = 40;
  dlsd::Detector d(o);
  dlsd::Image<std::uint8_t> img(100, 60, 30);
  for (int y = 20; y < 45; ++y)
    for (int x = 15; x < 80; ++x) img(x, y) = 220;
  dlsd::DetectResult r = d.fields(img.view());
  EXPECT_EQ(r.processed.width(), 40);
  EXPECT_EQ(r.processed.height(), 24);
  // lines() reads the processed image fields() made: a different input of the same size is
  // not resized again (the lines stay those of the first image).
  dlsd::DetectResult again = r;
  d.lines(img.view(), r);
  const dlsd::Image<std::uint8_t> other(100, 60, 30);
  d.lines(other.view(), again);
  EXPECT_TRUE(same_lines(r.lines, again.lines));
  EXPECT_EQ(d.fields(dlsd::Image<std::uint8_t>(30, 20, 5).view()).processed.width(), 0)
      << "native size: no copy";
}
