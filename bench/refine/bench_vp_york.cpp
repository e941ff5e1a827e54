// VP accuracy on York Urban (../shared/data/yorkurban-val, 51 images) with the protocol of facts
// 8.6: predicted VPs unprojected with K^-1 and y-flipped (data README), matched to the 3 GT
// directions by |cos| (best one-to-one assignment), error clipped at 10 deg, a missing VP counts
// 10 deg; mean per image then over images; AUC of the recall curve at 0, 0.5, ..., 10 deg (/10).
// Segments: the GT segments, and LSD 1.6 segments longer than 15 px.
// Usage: bench_vp_york [threshold=1.5] [min_support=10]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include "dlsd/eval/york_urban.hpp"
#include "dlsd/io/image_io.hpp"
#include "dlsd/lsd/lsd.hpp"
#include "dlsd/refine/vp.hpp"

using namespace dlsd;
namespace fs = std::filesystem;

namespace {

using Dir = std::array<double, 3>;

Dir direction(const refine::Vp& v, const eval::Intrinsics& K) {  // diag(1, -1, 1) K^-1 v, normalised
  Dir d{(v[0] - K.px * v[2]) / K.f, -(v[1] - K.py * v[2]) / K.f, v[2]};
  const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  return {d[0] / n, d[1] / n, d[2] / n};
}

// Errors (deg, clipped at 10) of the GT directions under the best one-to-one assignment.
std::vector<double> errors(const std::vector<Dir>& gt, const std::vector<Dir>& pred) {
  std::vector<double> best(gt.size(), 10.0);
  double best_sum = -1;
  std::vector<int> pick(gt.size(), -1);
  std::vector<bool> used(pred.size(), false);
  std::function<void(std::size_t, double)> rec = [&](std::size_t i, double sum) {
    if (i == gt.size()) {
      if (sum > best_sum) {
        best_sum = sum;
        for (std::size_t k = 0; k < gt.size(); ++k) {
          if (pick[k] < 0) {
            best[k] = 10.0;
            continue;
          }
          const Dir& p = pred[std::size_t(pick[k])];
          const double c = std::min(1.0, std::abs(gt[k][0] * p[0] + gt[k][1] * p[1] + gt[k][2] * p[2]));
          best[k] = std::min(10.0, std::acos(c) * 180 / M_PI);
        }
      }
      return;
    }
    pick[i] = -1;
    rec(i + 1, sum);
    for (std::size_t j = 0; j < pred.size(); ++j) {
      if (used[j]) continue;
      used[j] = true;
      pick[i] = int(j);
      rec(i + 1, sum + std::abs(gt[i][0] * pred[j][0] + gt[i][1] * pred[j][1] + gt[i][2] * pred[j][2]));
      used[j] = false;
      pick[i] = -1;
    }
  };
  rec(0, 0.0);
  return best;
}

struct Stats {
  std::vector<double> all;
  double mean_of_means = 0;
  int images = 0;
  double vps = 0;
};

void report(const char* name, const Stats& s) {
  std::vector<double> e = s.all;
  std::sort(e.begin(), e.end());
  double auc = 0;
  for (int k = 0; k <= 20; ++k) {
    const double t = 0.5 * k;
    auc +=
        0.5 * double(std::count_if(e.begin(), e.end(), [&](double v) { return v < t; })) / double(e.size());
  }
  std::printf("%-22s images %d  mean VPs %.2f  mean error %.3f deg  median %.3f deg  AUC %.3f\n", name,
              s.images, s.vps / s.images, s.mean_of_means / s.images, e[e.size() / 2], auc / 10);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string root = std::string(DLSD_BENCH_SHARED_DATA) + "/yorkurban-val";
  if (!fs::is_directory(root + "/gt")) {
    std::printf("no %s: nothing to measure\n", root.c_str());
    return 0;
  }
  refine::VpOptions opt;
  opt.threshold = argc > 1 ? std::atof(argv[1]) : 1.5;
  opt.min_support = argc > 2 ? std::atoi(argv[2]) : 10;
  const eval::YorkUrbanSet set = eval::load_york_urban(root);  // the one York Urban reader
  std::printf("York Urban val, %zu images, VP threshold %.2f px, min support %d\n", set.images.size(),
              opt.threshold, opt.min_support);
  Stats gt_stats, lsd_stats;
  for (const eval::YorkUrbanImage& im : set.images) {
    std::vector<Dir> gt;
    for (const auto& d : im.yud_dirs) gt.push_back({d[0], d[1], d[2]});
    auto measure = [&](const Segments& segs, Stats& st) {
      const refine::VpResult r = refine::detect_vps(segs, opt);
      std::vector<Dir> pred;
      for (const auto& v : r.vps) pred.push_back(direction(v, set.K));
      const std::vector<double> e = errors(gt, pred);
      double m = 0;
      for (double v : e) m += v / double(e.size());
      st.all.insert(st.all.end(), e.begin(), e.end());
      st.mean_of_means += m;
      st.vps += double(r.vps.size());
      ++st.images;
    };
    measure(im.gt_lines, gt_stats);
    const Image<std::uint8_t> img = io::load_gray(im.image_path);
    Segments ls;
    for (const auto& d : lsd::detect(img.view()).lines)
      if (d.seg.length() > 15) ls.push_back(d.seg);
    measure(ls, lsd_stats);
  }
  report("GT segments", gt_stats);
  if (lsd_stats.images > 0) report("LSD 1.6 (> 15 px)", lsd_stats);
  return 0;
}
