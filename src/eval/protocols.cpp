#include "dlsd/io/codec.hpp"
#include "dlsd/eval/protocols.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <random>

#include "dlsd/error.hpp"
#include "dlsd/gt/homography.hpp"
#include "dlsd/io/image_io.hpp"

namespace dlsd::eval {
namespace fs = std::filesystem;

const char* to_string(Photometric p) {
  switch (p) {
    case Photometric::Clean:
      return "clean";
    case Photometric::Illumination:
      return "illumination";
    case Photometric::DarkNoisy:
      return "dark-noisy";
  }
  return "?";
}

Photometric parse_photometric(const std::string& s) {
  for (Photometric p : {Photometric::Clean, Photometric::Illumination, Photometric::DarkNoisy})
    if (s == to_string(p)) return p;
  fail(ErrorKind::Usage, "unknown photometric variant '" + s + "' (clean, illumination, dark-noisy)");
}

namespace {

cv::Mat as_mat(const Image<std::uint8_t>& img) {
  return cv::Mat(img.height(), img.width(), CV_8UC1, const_cast<std::uint8_t*>(img.data())).clone();
}
Image<std::uint8_t> from_mat(const cv::Mat& m) {
  Image<std::uint8_t> out(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y)
    std::copy_n(m.ptr<std::uint8_t>(y), m.cols, out.data() + std::size_t(y) * m.cols);
  return out;
}
std::uint8_t sat(double v) {
  return std::uint8_t(std::clamp(std::lround(v), 0L, 255L));
}

// splitmix64: decorrelates (seed, index) into one RNG seed.
std::uint64_t mix(std::uint64_t a, std::uint64_t b) {
  std::uint64_t z = a * 0x9E3779B97F4A7C15ull + b + 0x632BE59BD9B4E019ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

Mat3 read_h(const fs::path& p) {
  std::ifstream f(p);
  if (!f) fail(ErrorKind::Input, "cannot read homography " + p.string());
  Mat3 H;
  for (int i = 0; i < 9; ++i)
    if (!(f >> H(i / 3, i % 3))) fail(ErrorKind::Input, "homography " + p.string() + ": expected 9 numbers");
  check_homography(H, p.string().c_str());
  return H;
}

}  // namespace

Image<std::uint8_t> apply_photometric(const Image<std::uint8_t>& img, Photometric p, std::uint64_t seed) {
  if (p == Photometric::Clean) return img;
  std::mt19937_64 rng(mix(seed, 0xF00D));
  auto U = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  Image<std::uint8_t> out(img.width(), img.height());
  const int W = img.width(), H = img.height();
  if (p == Photometric::Illumination) {
    const double gamma = U(0.6, 1.6), contrast = U(0.6, 1.3), g0 = U(0.6, 1.4), g1 = U(0.6, 1.4);
    const double ang = U(0, 2 * M_PI), ca = std::cos(ang), sa = std::sin(ang);
    const double half = 0.5 * (std::abs(ca) * W + std::abs(sa) * H);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        // Gain ramp along a random direction through the image centre.
        const double t = std::clamp(0.5 + ((x - 0.5 * W) * ca + (y - 0.5 * H) * sa) / (2 * half), 0.0, 1.0);
        double v = 255.0 * std::pow(img(x, y) / 255.0, gamma);
        v = (v - 128.0) * contrast + 128.0;
        out(x, y) = sat(v * (g0 + (g1 - g0) * t));
      }
    return out;
  }
  // Dark + noisy.
  const double dark = U(0.12, 0.25);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const double s = img(x, y) * dark;
      const double noisy = s + std::sqrt(0.6 * s + 1.5 * 1.5) * N(rng);
      const double q = double(sat(noisy));  // the sensor's 8-bit value
      out(x, y) = sat(q * (0.5 / dark));
    }
  return from_mat(io::codec::jpeg_roundtrip(as_mat(out), 60));
}

std::vector<std::string> list_images(const std::string& dir) {
  if (!fs::is_directory(dir)) fail(ErrorKind::Input, "not a folder: " + dir);
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    for (const char* k : {".jpg", ".jpeg", ".png", ".ppm", ".pgm", ".bmp", ".tif", ".tiff"})
      if (ext == k) out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<PairSpec> synthetic_pairs(const std::vector<std::string>& images,
                                      const std::vector<Photometric>& variants, std::uint64_t seed) {
  std::vector<PairSpec> out;
  for (std::size_t i = 0; i < images.size(); ++i)
    for (Photometric v : variants) {
      PairSpec s;
      s.image0 = images[i];
      s.name = fs::path(images[i]).stem().string() + "__" + to_string(v);
      s.variant = v;
      s.seed = mix(seed, i);
      out.push_back(s);
    }
  return out;
}

bool is_hpatches_layout(const std::string& root) {
  if (!fs::is_directory(root)) return false;
  for (const auto& e : fs::directory_iterator(root))
    if (e.is_directory() && fs::exists(e.path() / "1.ppm") && fs::exists(e.path() / "H_1_2")) return true;
  return false;
}

std::vector<PairSpec> hpatches_pairs(const std::string& root, int max_side) {
  if (!is_hpatches_layout(root))
    fail(ErrorKind::Input, root + " is not an HPatches folder (<seq>/1.ppm, <seq>/H_1_2)");
  std::vector<fs::path> seqs;
  for (const auto& e : fs::directory_iterator(root))
    if (e.is_directory() && fs::exists(e.path() / "1.ppm")) seqs.push_back(e.path());
  std::sort(seqs.begin(), seqs.end());
  std::vector<PairSpec> out;
  for (const fs::path& s : seqs)
    for (int k = 2; k <= 6; ++k) {
      const fs::path img = s / (std::to_string(k) + ".ppm"), hp = s / ("H_1_" + std::to_string(k));
      if (!fs::exists(img) || !fs::exists(hp)) continue;
      PairSpec p;
      p.name = s.filename().string() + "__" + std::to_string(k);
      p.image0 = (s / "1.ppm").string();
      p.image1 = img.string();
      p.H = read_h(hp);
      p.min_length = 20;
      p.max_side = max_side;
      out.push_back(p);
    }
  return out;
}

EvalPair load_pair(const PairSpec& spec) {
  EvalPair p;
  p.name = spec.name;
  p.min_length = spec.min_length;
  p.img0 = io::load_gray(spec.image0);
  if (spec.image1.empty()) {
    std::mt19937_64 rng(spec.seed);
    p.H = gt::sample_homography(p.img0.width(), p.img0.height(), rng);
    cv::Mat w;
    cv::Mat Hcv(3, 3, CV_64F);
    for (int i = 0; i < 9; ++i) Hcv.at<double>(i / 3, i % 3) = p.H(i / 3, i % 3);
    cv::warpPerspective(as_mat(p.img0), w, Hcv, cv::Size(p.img0.width(), p.img0.height()), cv::INTER_LINEAR,
                        cv::BORDER_CONSTANT, 0);
    p.img1 = apply_photometric(from_mat(w), spec.variant, spec.seed);
    return p;
  }
  p.img1 = io::load_gray(spec.image1);
  p.H = spec.H;
  // Cap the longer side of image 0; image 1 is resized to image 0's size and H adapted with both
  // scalings (the reference assumes equal sizes and applies image 0's scaling on both sides).
  const int w0 = p.img0.width(), h0 = p.img0.height(), w1 = p.img1.width(), h1 = p.img1.height();
  const double s = spec.max_side > 0 ? std::min(1.0, double(spec.max_side) / std::max(w0, h0)) : 1.0;
  const int nw = int(w0 * s), nh = int(h0 * s);
  if (nw != w0 || nh != h0 || w1 != nw || h1 != nh) {
    cv::Mat r0, r1;
    cv::resize(as_mat(p.img0), r0, cv::Size(nw, nh), 0, 0, cv::INTER_AREA);
    cv::resize(as_mat(p.img1), r1, cv::Size(nw, nh), 0, 0, cv::INTER_AREA);
    Mat3 S0 = Mat3::Identity(), S1 = Mat3::Identity();
    S0(0, 0) = double(nw) / w0, S0(1, 1) = double(nh) / h0;
    S1(0, 0) = double(nw) / w1, S1(1, 1) = double(nh) / h1;
    p.H = S1 * p.H * S0.inverse();
    p.img0 = from_mat(r0);
    p.img1 = from_mat(r1);
  }
  return p;
}

}  // namespace dlsd::eval
