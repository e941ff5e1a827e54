// LSD against the reference outputs in ../shared/data/lsd-reference (README there): LSD 1.6
// (IPOL), pytlsd classic and pytlsd with an external gradient (grad_nfa off and on), on the
// very inputs the references were made from. Criterion (issue 3): >= 95 % of the reference's
// segments have a counterpart of ours (1 px orthogonal, 2 px endpoints) and vice versa, and
// the counts agree within 3 %. We also print how many are identical to 1e-3 px.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "dlsd/io/pfm.hpp"
#include "dlsd/lsd/lsd.hpp"
#include "lsd_match.hpp"
#include "support/test_paths.hpp"

namespace fs = std::filesystem;
using namespace dlsd;
using namespace dlsd::lsd;

namespace {

std::string ref_dir() {
  return dlsd::test::shared_data() + "/lsd-reference";
}

// Image of a reference name: samples/<name>.{jpg,png} or yorkurban-val/images/<name>.jpg.
std::string image_for(const std::string& name) {
  const std::string d = dlsd::test::shared_data();
  for (const std::string& p : {d + "/samples/" + name + ".jpg", d + "/samples/" + name + ".png",
                               d + "/yorkurban-val/images/" + name + ".jpg"})
    if (fs::exists(p)) return p;
  return {};
}

std::vector<std::string> ref_names(const std::string& folder) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(ref_dir() + "/" + folder)) {
    const std::string f = e.path().filename().string();
    if (f.size() > 4 && f.ends_with(".txt") && f.find('.') == f.size() - 4)
      out.push_back(f.substr(0, f.size() - 4));
  }
  std::sort(out.begin(), out.end());
  return out;
}

// The references read their inputs with OpenCV's IMREAD_GRAYSCALE (kept here as the oracle: the
// project's own codecs must match it, tests/core/test_codec_oracle.cpp) (libjpeg / libpng do the
// colour conversion, which differs from cvtColor by up to 15 levels on some pixels).
Image<float> load_ref_gray(const std::string& path) {
  const cv::Mat m = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (m.empty()) ADD_FAILURE() << "cannot read " << path;
  Image<float> f(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) f(x, y) = float(m.at<std::uint8_t>(y, x));
  return f;
}

std::vector<Segment> segs(const Result& r) {
  std::vector<Segment> s;
  for (const auto& d : r.lines) s.push_back(d.seg);
  return s;
}
std::vector<Segment> segs(const std::vector<dlsd::lsd::test::RefLine>& r) {
  std::vector<Segment> s;
  for (const auto& d : r) s.push_back(d.seg);
  return s;
}

// Sanitizer instrumentation changes the floating-point code GCC emits (where it fuses
// multiply-adds), so the bit-exact check holds for uninstrumented builds only; the 95 % / 3 %
// criteria apply to every build. (RelWithDebInfo is exact; the same with ASan + UBSan is not.)
#ifdef __SANITIZE_ADDRESS__
constexpr bool kInstrumented = true;
#else
constexpr bool kInstrumented = false;
#endif

struct Totals {
  std::size_t ref = 0, ours = 0, images = 0;
  double worst_ref = 1, worst_ours = 1, sum_ident = 0;
};

// Compares one image and checks the per-image criterion.
// strict: the FMA build on classic mode reproduces the references bit for bit (docs/lsd.md).
void compare(const std::string& label, const std::vector<Segment>& ref, const std::vector<Segment>& ours,
             Totals& t, bool strict = false) {
  const double fr = dlsd::lsd::test::matched_fraction(ref, ours);
  const double fo = dlsd::lsd::test::matched_fraction(ours, ref);
  const double ident = dlsd::lsd::test::identical_fraction(ref, ours);
  const double cnt = std::fabs(double(ours.size()) - double(ref.size())) / std::max<double>(1, ref.size());
  EXPECT_GE(fr, 0.95) << label << ": reference segments with a counterpart";
  EXPECT_GE(fo, 0.95) << label << ": our segments with a counterpart";
  EXPECT_LE(cnt, 0.03) << label << ": ours " << ours.size() << " vs reference " << ref.size();
  if (strict) {
    EXPECT_EQ(ours.size(), ref.size()) << label;
    EXPECT_EQ(ident, 1.0) << label << ": identical to 1e-3 px";
  }
  t.ref += ref.size();
  t.ours += ours.size();
  ++t.images;
  t.worst_ref = std::min(t.worst_ref, fr);
  t.worst_ours = std::min(t.worst_ours, fo);
  t.sum_ident += ident;
}

void report(const char* what, const Totals& t) {
  std::printf(
      "[%s, %s build] %zu images: %zu reference / %zu ours segments; worst per-image match %.4f (ref->ours) "
      "%.4f (ours->ref); mean identical (1e-3 px) %.4f\n",
      what, arch(), t.images, t.ref, t.ours, t.worst_ref, t.worst_ours,
      t.sum_ident / std::max<std::size_t>(1, t.images));
}

void run_classic(const std::string& folder, const Options& opt) {
  Totals t;
  for (const std::string& name : ref_names(folder)) {
    const std::string img = image_for(name);
    ASSERT_FALSE(img.empty()) << "no image for reference " << name;
    const auto ref = dlsd::lsd::test::read_ref(ref_dir() + "/" + folder + "/" + name + ".txt");
    const Image<float> f = load_ref_gray(img);
    compare(folder + "/" + name, segs(ref), segs(detect(f.view(), opt)), t,
            !kInstrumented && std::string(arch()) == "fma");
  }
  EXPECT_GT(t.images, 0u);
  report(folder.c_str(), t);
}

}  // namespace

TEST(LsdOracle, Ipol16) {
  DLSD_REQUIRE_SHARED_DATA();
  run_classic("ipol-1.6", Options{});
}

TEST(LsdOracle, PytlsdClassic) {
  DLSD_REQUIRE_SHARED_DATA();
  Options o = pytlsd_options();
  o.coords = Coords::Pytlsd;  // pytlsd's own numbers (the default frame is PixelCenter)
  run_classic("pytlsd-classic", o);
}

TEST(LsdOracle, PytlsdGradient) {
  DLSD_REQUIRE_SHARED_DATA();
  const std::string dir = ref_dir() + "/pytlsd-gradient/";
  for (const bool gnfa : {false, true}) {
    Totals t;
    for (const std::string& name : ref_names("pytlsd-gradient")) {
      const Image<float> img = load_ref_gray(image_for(name));
      const Image<float> mag = io::read_pfm(dir + name + ".gradnorm.pfm.gz");
      const Image<float> ang = io::read_pfm(dir + name + ".gradangle.pfm.gz");
      const auto ref = dlsd::lsd::test::read_ref(dir + name + (gnfa ? ".gradnfa.txt" : ".txt"));
      const Result r = detect(img.view(), GradientField{mag.view(), ang.view()}, pytlsd_options(gnfa));
      compare(name + (gnfa ? " grad_nfa" : ""), segs(ref), segs(r), t);
    }
    EXPECT_GT(t.images, 0u);
    report(gnfa ? "pytlsd-gradient grad_nfa" : "pytlsd-gradient", t);
  }
}
