#include "dlsd/gt/ha.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <string>

#include "dlsd/error.hpp"
#include "dlsd/parallel.hpp"

namespace dlsd::gt {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kBandRows = 16;

void check_options(int width, int height, const HaOptions& o) {
  if (width <= 0 || height <= 0)
    fail(ErrorKind::Usage,
         "gt: image size must be positive, got " + std::to_string(width) + "x" + std::to_string(height));
  if (o.num_warps < 1 || o.num_warps > 100000)
    fail(ErrorKind::Usage, "gt: num_warps must be in [1, 100000], got " + std::to_string(o.num_warps));
  if (o.border_margin < 0 || o.border_margin > 100)
    fail(ErrorKind::Usage, "gt: border_margin must be in [0, 100], got " + std::to_string(o.border_margin));
  if (o.min_counts < 0) fail(ErrorKind::Usage, "gt: min_counts must be >= 0");
  if (!(o.max_dist > 0 && o.max_dist <= 1000))
    fail(ErrorKind::Usage, "gt: max_dist must be in (0, 1000], got " + std::to_string(o.max_dist));
  if (o.threads < 0) fail(ErrorKind::Usage, "gt: threads must be >= 0");
}

// Valid mask of warp H for rows [ya, yb): pixel p of the original image is 1 when
// round(H p) lies inside the image, i.e. cv::warpPerspective(ones, H^-1, INTER_NEAREST).
void valid_rows(const Homography& H, int w, int h, int ya, int yb, std::uint8_t* out) {
  // round(q) in [0, w) <=> q in [-0.5, w - 0.5) (up to ties exactly at .5).
  const double xmax = w - 0.5, ymax = h - 0.5;
  for (int y = ya; y < yb; ++y) {
    std::uint8_t* row = out + std::size_t(y - ya) * w;
    const double a0 = H(0, 1) * y + H(0, 2), b0 = H(1, 1) * y + H(1, 2), c0 = H(2, 1) * y + H(2, 2);
    for (int x = 0; x < w; ++x) {
      const double wv = c0 + H(2, 0) * x;
      if (!(std::abs(wv) > 1e-12)) {
        row[x] = 0;
        continue;
      }
      const double inv = 1.0 / wv, qx = (a0 + H(0, 0) * x) * inv, qy = (b0 + H(1, 0) * x) * inv;
      row[x] = qx >= -0.5 && qx < xmax && qy >= -0.5 && qy < ymax;
    }
  }
}

// Per-thread buffers of one band: warp-major.
struct Band {
  std::vector<float> df, af;
  std::vector<std::uint8_t> valid, halo;
  std::vector<float> vdf, vaf;
};

void aggregate_band(const std::vector<Segments>& segs, const std::vector<Homography>& Hs, int w, int h,
                    int y0, int y1, const HaOptions& opt, const cv::Mat& kernel, Band& b, GtFields& out) {
  const int n = int(Hs.size()), m = opt.border_margin;
  const std::size_t np = std::size_t(y1 - y0) * w;
  b.df.resize(np * n);
  b.af.resize(np * n);
  b.valid.resize(np * n);
  const int ya = std::max(0, y0 - m), yb = std::min(h, y1 + m);
  b.halo.resize(std::size_t(yb - ya) * w);
  RasterOptions ro;
  ro.max_dist = opt.max_dist;
  ro.angle = opt.angle;
  for (int i = 0; i < n; ++i) {
    rasterize_rows(segs[i], w, h, y0, y1, ro, b.df.data() + np * i, b.af.data() + np * i, nullptr);
    valid_rows(Hs[i], w, h, ya, yb, b.halo.data());
    cv::Mat hm(yb - ya, w, CV_8UC1, b.halo.data());
    // Default border value of erode is +inf: the image border itself is not eroded (facts 5.2.6).
    if (m > 0) cv::erode(hm, hm, kernel);
    std::copy_n(b.halo.data() + std::size_t(y0 - ya) * w, np, b.valid.data() + np * i);
  }
  for (std::size_t k = 0; k < np; ++k) {
    b.vdf.clear();
    b.vaf.clear();
    int hits = 0;
    for (int i = 0; i < n; ++i) {
      const std::size_t j = np * i + k;
      if (!b.valid[j]) continue;
      const float d = b.df[j];
      b.vdf.push_back(d);
      if (d < opt.max_dist) b.vaf.push_back(b.af[j]);  // angle only from warps with a line near
      hits += d < 1.0f;
    }
    const std::size_t o = std::size_t(y0) * w + k;
    out.count.data()[o] = std::uint8_t(std::min<std::size_t>(b.vdf.size(), 255));
    out.hits.data()[o] = std::uint8_t(std::min(hits, 255));
    // Fast path: when more than half of the values are "far" (= max_dist, the largest
    // possible), both middle values are max_dist and so is the median.
    const std::size_t nfar = b.vdf.size() - b.vaf.size();
    out.df.data()[o] = b.vdf.empty() || 2 * nfar > b.vdf.size() ? opt.max_dist : median(b.vdf);
    out.af.data()[o] = circular_median(b.vaf);
  }
}

// Liang-Barsky clip of a segment to [x0, x1] x [y0, y1]; false when nothing is left.
bool clip(Segment& s, double x0, double y0, double x1, double y1) {
  double t0 = 0, t1 = 1;
  const double dx = s.x2 - s.x1, dy = s.y2 - s.y1;
  const double p[4] = {-dx, dx, -dy, dy}, q[4] = {s.x1 - x0, x1 - s.x1, s.y1 - y0, y1 - s.y1};
  for (int k = 0; k < 4; ++k) {
    if (p[k] == 0) {
      if (q[k] < 0) return false;
      continue;
    }
    const double t = q[k] / p[k];
    if (p[k] < 0)
      t0 = std::max(t0, t);
    else
      t1 = std::min(t1, t);
  }
  if (t0 > t1) return false;
  s = {s.x1 + t0 * dx, s.y1 + t0 * dy, s.x1 + t1 * dx, s.y1 + t1 * dy};
  return true;
}

}  // namespace

float median(std::vector<float>& v) {
  if (v.empty()) return 0.0f;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(mid), v.end());
  const float hi = v[mid];
  if (v.size() % 2) return hi;
  const float lo = *std::max_element(v.begin(), v.begin() + std::ptrdiff_t(mid));
  return 0.5f * (lo + hi);
}

float circular_median(std::vector<float>& a) {
  if (a.empty()) return 0.0f;
  double s = 0;
  for (float v : a) s += std::min(double(v), kPi - v);
  if (s / double(a.size()) < 0.3)  // near the 0 / pi seam: unwrap to (-pi/2, pi/2]
    for (float& v : a)
      if (v > kPi / 2) v = float(v - kPi);
  return angle_mod_pi(median(a));
}

std::vector<Homography> sample_warps(int width, int height, const HaOptions& opt) {
  check_options(width, height, opt);
  std::mt19937_64 rng(opt.seed);
  std::vector<Homography> Hs{Homography::Identity()};
  for (int i = 1; i < opt.num_warps; ++i) Hs.push_back(sample_homography(width, height, rng, opt.homography));
  return Hs;
}

GtFields aggregate(const std::vector<Segments>& segs, const std::vector<Homography>& Hs, int width,
                   int height, const HaOptions& opt) {
  check_options(width, height, opt);
  if (segs.size() != Hs.size() || Hs.empty())
    fail(ErrorKind::Usage, "gt::aggregate: need one segment list per homography (" +
                               std::to_string(segs.size()) + " vs " + std::to_string(Hs.size()) + ")");
  GtFields out{Image<float>(width, height), Image<float>(width, height), Image<std::uint8_t>(width, height),
               Image<std::uint8_t>(width, height), opt.max_dist};
  const cv::Mat kernel =
      cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * opt.border_margin, 2 * opt.border_margin));
  const int bands = (height + kBandRows - 1) / kBandRows;
  const int threads = std::min(resolve_threads(opt.threads), bands);
  std::vector<Band> buf(static_cast<std::size_t>(threads));
  std::atomic<int> slot{0};
  // One Band buffer per worker: workers take a slot on their first band.
  parallel_dynamic(threads, threads, 1, [&](int t) {
    Band& b = buf[std::size_t(t)];
    for (int band = slot++; band < bands; band = slot++) {
      const int y0 = band * kBandRows, y1 = std::min(height, y0 + kBandRows);
      aggregate_band(segs, Hs, width, height, y0, y1, opt, kernel, b, out);
    }
  });
  return out;
}

GtFields homography_adaptation(ImageView<const std::uint8_t> image, const Detector& detect,
                               const HaOptions& opt) {
  if (image.empty()) fail(ErrorKind::Usage, "gt::homography_adaptation: empty image");
  if (!detect) fail(ErrorKind::Usage, "gt::homography_adaptation: no detector");
  const int w = image.width, h = image.height;
  const std::vector<Homography> Hs = sample_warps(w, h, opt);
  std::vector<Segments> segs(Hs.size());
  parallel_dynamic(int(Hs.size()), resolve_threads(opt.threads), 1, [&](int i) {
    const Homography& H = Hs[std::size_t(i)];
    Segments found;
    if (i == 0) {
      found = detect(image);
    } else {
      const Image<std::uint8_t> warped = warp_image(image, H, w, h, Border::Replicate);
      found = warp_segments(detect(warped.view()), H.inverse());
    }
    // Keep only the part inside the image (the rule; the reference does not clip):
    // lines found in the replicated border of a warp map back outside the image.
    Segments kept;
    for (Segment s : found)
      if (clip(s, -0.5, -0.5, w - 0.5, h - 0.5)) kept.push_back(s);
    segs[std::size_t(i)] = std::move(kept);
  });
  return aggregate(segs, Hs, w, h, opt);
}

}  // namespace dlsd::gt
