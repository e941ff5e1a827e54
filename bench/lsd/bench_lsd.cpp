// bench_lsd [IMAGE...] [--reps N] [--threads T] [--cpu-time] [--only-ours]: times dlsd::lsd
// (LSD 1.6 settings, a reused Detector) against OpenCV's LSD with LSD_REFINE_ADV (the same
// settings and NFA validation) on the same gray images in the same run, single-threaded, in N
// interleaved rounds (ours, then OpenCV, image by image), and prints the best-of-N ratio and
// the median of the per-round ratios. --only-ours skips OpenCV (for profiling). --cpu-time measures thread
// CPU time instead of wall time for the single-threaded runs (use it on a loaded machine); the T-thread run
// is always wall time. Default images: the first 8 Strecha images (1536x1024) of ../shared/data.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "dlsd/error.hpp"
#include "dlsd/io/codec.hpp"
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
double time_ms(bool cpu, Fn&& fn) {
  const double t0 = cpu ? cpu_ms() : wall_ms();
  fn();
  return (cpu ? cpu_ms() : wall_ms()) - t0;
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

// Median of a copy.
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n == 0 ? 0.0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Input {
  std::string name;
  cv::Mat gray, f32;
};

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> images;
  int reps = 5, threads = 1;
  bool cpu = false, only_ours = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--reps") && i + 1 < argc)
      reps = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc)
      threads = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--cpu-time"))
      cpu = true;
    else if (!std::strcmp(argv[i], "--only-ours"))
      only_ours = true;
    else
      images.push_back(argv[i]);
  }
  if (images.empty()) images = default_images();
  if (images.empty()) {
    std::fprintf(stderr, "bench_lsd: no images (pass paths, or provide ../shared/data)\n");
    return 2;
  }
  std::vector<Input> in;
  for (const std::string& path : images) {
    Input x;
    try {
      x.gray = dlsd::io::codec::read(path, dlsd::io::codec::Read::Gray);
    } catch (const dlsd::Error& e) {
      std::fprintf(stderr, "bench_lsd: %s\n", e.what());
      return 2;
    }
    x.gray.convertTo(x.f32, CV_32F);
    x.name = fs::path(path).parent_path().parent_path().filename().string() + "/" +
             fs::path(path).filename().string();
    in.push_back(std::move(x));
  }
  cv::setNumThreads(1);
  dlsd::lsd::Detector det;  // LSD 1.6 defaults
  dlsd::lsd::Options mt;
  mt.threads = threads;
  dlsd::lsd::Detector det_mt(mt);
  auto cv_lsd = cv::createLineSegmentDetector(cv::LSD_REFINE_ADV);
  const std::size_t n_img = in.size();
  // t[k][round][image]: k = 0 ours, 1 ours with T threads, 2 OpenCV. Rounds interleave the
  // programs image by image, so that load changes of the machine hit all of them alike.
  std::vector<std::vector<std::vector<double>>> t(
      3, std::vector<std::vector<double>>(std::size_t(reps), std::vector<double>(n_img)));
  std::vector<std::size_t> n_ours(n_img), n_cv(n_img);
  for (int rep = 0; rep < reps; ++rep)
    for (std::size_t i = 0; i < n_img; ++i) {
      const cv::Mat& f = in[i].f32;
      const dlsd::ImageView<const float> v(f.ptr<float>(), f.cols, f.rows, std::ptrdiff_t(f.step1()));
      dlsd::lsd::Result r;
      t[0][std::size_t(rep)][i] = time_ms(cpu, [&] { r = det.detect(v); });
      n_ours[i] = r.lines.size();
      t[1][std::size_t(rep)][i] =
          threads > 1 ? time_ms(false, [&] { r = det_mt.detect(v); }) : t[0][std::size_t(rep)][i];
      if (only_ours) continue;
      std::vector<cv::Vec4f> cl;
      t[2][std::size_t(rep)][i] = time_ms(cpu, [&] { cv_lsd->detect(in[i].gray, cl); });
      n_cv[i] = cl.size();
    }
  // Per image: best of the rounds. Totals: best-of-N = sum of per-image bests; per round the
  // sum over the images and the ratio OpenCV / ours of that round, whose median is printed.
  std::printf("%-28s %9s %9s %9s %7s %7s %7s\n", "image", "ours ms", "oursMT ms", "opencv ms", "ratio",
              "n ours", "n cv");
  double best[3] = {0, 0, 0};
  for (std::size_t i = 0; i < n_img; ++i) {
    double b[3];
    for (int k = 0; k < 3; ++k) {
      b[k] = 1e30;
      for (int rep = 0; rep < reps; ++rep) b[k] = std::min(b[k], t[std::size_t(k)][std::size_t(rep)][i]);
      best[k] += b[k];
    }
    std::printf("%-28s %9.1f %9.1f %9.1f %7.2f %7zu %7zu\n", in[i].name.c_str(), b[0], b[1], b[2],
                b[2] / b[0], n_ours[i], n_cv[i]);
  }
  std::vector<double> ratio, ratio_mt, tot_ours;
  for (int rep = 0; rep < reps; ++rep) {
    double s[3] = {0, 0, 0};
    for (int k = 0; k < 3; ++k)
      for (std::size_t i = 0; i < n_img; ++i) s[k] += t[std::size_t(k)][std::size_t(rep)][i];
    tot_ours.push_back(s[0]);
    ratio.push_back(s[2] / s[0]);
    ratio_mt.push_back(s[2] / s[1]);
  }
  std::printf(
      "%s time, %d interleaved rounds, %zu images. best of %d (sum of per-image bests): ours %.1f ms, ours "
      "with "
      "%d threads %.1f ms (wall), OpenCV LSD_REFINE_ADV %.1f ms\n",
      cpu ? "thread CPU" : "wall", reps, n_img, reps, best[0], threads, best[1], best[2]);
  if (only_ours)
    std::printf("ours: median round %.1f ms; implementation build: %s\n", median(tot_ours),
                dlsd::lsd::arch());
  else
    std::printf(
        "speed-up vs OpenCV, 1 thread: best-of-%d %.2fx, median of the rounds %.2fx; %d threads: best-of-%d "
        "%.2fx, median %.2fx; implementation build: %s\n",
        reps, best[2] / best[0], median(ratio), threads, reps, best[2] / best[1], median(ratio_mt),
        dlsd::lsd::arch());
  return 0;
}
