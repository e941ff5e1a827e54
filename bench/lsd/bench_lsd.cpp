// bench_lsd [IMAGE...] [--reps N] [--threads T] [--cpu-time]: times dlsd::lsd (LSD 1.6
// settings, a reused Detector) against OpenCV's LSD with LSD_REFINE_ADV (the same settings and
// NFA validation) on the same gray images in the same run, single-threaded, best of N runs
// each, and prints the ratio. --cpu-time measures thread CPU time instead of wall time for the
// single-threaded runs (use it on a loaded machine); the T-thread run is always wall time.
// Default images: the first 8 Strecha images (1536x1024) of ../shared/data.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "dlsd/lsd/lsd.hpp"

namespace fs = std::filesystem;

namespace {

double wall_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// CPU time of the calling thread: robust to other processes competing for the cores (the
// single-threaded runs, ours and OpenCV's with setNumThreads(1), do all their work in it).
double cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

template <class Fn>
double best_ms(int reps, bool cpu, Fn&& fn) {
  double best = 1e30;
  for (int i = 0; i < reps; ++i) {
    const double t0 = cpu ? cpu_ms() : wall_ms();
    fn();
    best = std::min(best, (cpu ? cpu_ms() : wall_ms()) - t0);
  }
  return best;
}

std::vector<std::string> default_images() {
  std::vector<std::string> out;
  const fs::path root = fs::path(DLSD_BENCH_SOURCE_DIR) / "../shared/data/train/strecha";
  if (!fs::is_directory(root)) return out;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.path().extension() == ".jpg") out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  if (out.size() > 8) out.resize(8);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> images;
  int reps = 5, threads = 1;
  bool cpu = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--reps") && i + 1 < argc)
      reps = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc)
      threads = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--cpu-time"))
      cpu = true;
    else
      images.push_back(argv[i]);
  }
  if (images.empty()) images = default_images();
  if (images.empty()) {
    std::fprintf(stderr, "bench_lsd: no images (pass paths, or provide ../shared/data)\n");
    return 2;
  }
  cv::setNumThreads(1);
  dlsd::lsd::Detector det;  // LSD 1.6 defaults
  dlsd::lsd::Options mt;
  mt.threads = threads;
  dlsd::lsd::Detector det_mt(mt);
  auto cv_lsd = cv::createLineSegmentDetector(cv::LSD_REFINE_ADV);
  double sum_ours = 0, sum_mt = 0, sum_cv = 0;
  std::printf("%-24s %9s %9s %9s %7s %7s %7s\n", "image", "ours ms", "oursMT ms", "opencv ms", "ratio",
              "n ours", "n cv");
  for (const std::string& path : images) {
    const cv::Mat g = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (g.empty()) {
      std::fprintf(stderr, "bench_lsd: cannot read %s\n", path.c_str());
      return 2;
    }
    cv::Mat f;
    g.convertTo(f, CV_32F);
    const dlsd::ImageView<const float> v(f.ptr<float>(), f.cols, f.rows, std::ptrdiff_t(f.step1()));
    dlsd::lsd::Result r;
    const double t_ours = best_ms(reps, cpu, [&] { r = det.detect(v); });
    const double t_mt = threads > 1 ? best_ms(reps, false, [&] { r = det_mt.detect(v); }) : t_ours;
    std::vector<cv::Vec4f> cl;
    const double t_cv = best_ms(reps, cpu, [&] { cv_lsd->detect(g, cl); });
    sum_ours += t_ours, sum_mt += t_mt, sum_cv += t_cv;
    const std::string name = fs::path(path).parent_path().parent_path().filename().string() + "/" +
                             fs::path(path).filename().string();
    std::printf("%-24s %9.1f %9.1f %9.1f %7.2f %7zu %7zu\n", name.c_str(), t_ours, t_mt, t_cv, t_cv / t_ours,
                r.lines.size(), cl.size());
  }
  std::printf(
      "%s time, best of %d. total: ours %.1f ms, ours with %d threads %.1f ms (wall), OpenCV LSD_REFINE_ADV "
      "%.1f ms; speed-up %.2fx (1 thread), %.2fx (%d threads); implementation build: %s\n",
      cpu ? "thread CPU" : "wall", reps, sum_ours, threads, sum_mt, sum_cv, sum_cv / sum_ours,
      sum_cv / sum_mt, threads, dlsd::lsd::arch());
  return 0;
}
