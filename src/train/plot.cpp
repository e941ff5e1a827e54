#include "dlsd/io/codec.hpp"
#include "plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "dlsd/error.hpp"

namespace dlsd::train {

void plot_curves(const std::string& png, const std::vector<CurvePoint>& pts) {
  const int W = 900, H = 500, L = 70, R = 20, T = 30, B = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  if (pts.size() >= 1) {
    double lo = 1e30, hi = -1e30, smax = std::max(1.0, pts.back().step);
    for (const auto& p : pts)
      for (double v : {p.train, p.val})
        if (v > 0 && std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    if (lo >= hi) hi = lo * 1.1 + 1e-9;
    const double l0 = std::log10(lo) - 0.05, l1 = std::log10(hi) + 0.05;
    auto px = [&](double s, double v) {
      return cv::Point(L + int((W - L - R) * s / smax), T + int((H - T - B) * (l1 - std::log10(v)) / (l1 - l0)));
    };
    cv::rectangle(img, {L, T}, {W - R, H - B}, cv::Scalar(0, 0, 0));
    for (int k = int(std::floor(l0)); k <= int(std::ceil(l1)); ++k)
      for (int m = 1; m < 10; ++m) {
        const double v = m * std::pow(10.0, k);
        if (std::log10(v) < l0 || std::log10(v) > l1) continue;
        const cv::Point a = px(0, v);
        cv::line(img, a, {W - R, a.y}, cv::Scalar(225, 225, 225));
        char buf[32];
        std::snprintf(buf, sizeof buf, "%g", v);
        if (m == 1 || m == 2 || m == 5 || l1 - l0 < 1.0) cv::putText(img, buf, {5, a.y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0});
      }
    for (std::size_t i = 1; i < pts.size(); ++i) {
      if (pts[i - 1].train > 0 && pts[i].train > 0)
        cv::line(img, px(pts[i - 1].step, pts[i - 1].train), px(pts[i].step, pts[i].train), {0, 140, 255}, 2, cv::LINE_AA);
      if (pts[i - 1].val > 0 && pts[i].val > 0)
        cv::line(img, px(pts[i - 1].step, pts[i - 1].val), px(pts[i].step, pts[i].val), {200, 90, 0}, 2, cv::LINE_AA);
    }
    char buf[64];
    std::snprintf(buf, sizeof buf, "step %.0f", smax);
    cv::putText(img, buf, {W - R - 110, H - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0});
  }
  cv::putText(img, "loss (train orange, validation blue)", {L, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.55, {0, 0, 0});
  io::codec::write(png, img);
}

}  // namespace dlsd::train
