// Throughput of `deeplsd gt`'s work: images per minute of homography adaptation at N warps on
// 640x480 images (issue 6 goal: >= 15 / min with both cores). Baseline measured in the same
// run: N plain detector calls on the unwarped image (the part HA cannot avoid).
//   bench_gt [IMAGE_DIR] [--warps N] [--images K] [--threads T]
// Defaults: ../shared/data/yorkurban-val/images (640x480), N = 100, K = 4, T = 2.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "dlsd/gt/ha.hpp"
#include "dlsd/io/image_io.hpp"

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}
// Process CPU seconds: on a shared machine the wall time depends on the other jobs, the CPU
// time much less; 60 * threads / cpu is the rate with all `threads` cores free.
double cpu_now() {
  return double(std::clock()) / CLOCKS_PER_SEC;
}

std::vector<dlsd::Image<std::uint8_t>> load(const std::string& dir, int k) {
  std::vector<std::string> files;
  if (fs::is_directory(dir))
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().extension() == ".jpg" || e.path().extension() == ".png")
        files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  std::vector<dlsd::Image<std::uint8_t>> out;
  for (int i = 0; i < k && i < int(files.size()); ++i)
    out.push_back(dlsd::io::load_gray(files[std::size_t(i)]));
  if (out.empty()) {  // synthetic fallback: a grid of rectangles, 640x480
    std::printf("(no images in %s: synthetic 640x480 scenes)\n", dir.c_str());
    for (int i = 0; i < k; ++i) {
      dlsd::Image<std::uint8_t> img(640, 480, 60);
      for (int y = 0; y < 480; ++y)
        for (int x = 0; x < 640; ++x)
          if (((x + 7 * i) / 40 + y / 30) % 3 == 0) img(x, y) = 190;
      out.push_back(std::move(img));
    }
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir = std::string(DLSD_SOURCE_DIR) + "/../shared/data/yorkurban-val/images";
  int warps = 100, k = 4, threads = 2;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--warps") && i + 1 < argc)
      warps = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--images") && i + 1 < argc)
      k = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc)
      threads = std::atoi(argv[++i]);
    else
      dir = argv[i];
  }
  const auto images = load(dir, k);
  const auto det = dlsd::gt::default_detector();
  std::printf("detector %s, %zu images %dx%d, N = %d, %d threads\n", dlsd::gt::default_detector_name(),
              images.size(), images[0].width(), images[0].height(), warps, threads);

  // Baseline: N detector calls per image on the original, spread over the same threads.
  auto t0 = Clock::now();
  double c0 = cpu_now();
  std::atomic<int> next{0};
  auto base_work = [&] {
    for (int j = next++; j < int(images.size()) * warps; j = next++)
      det(images[std::size_t(j / warps)].view());
  };
  {
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(base_work);
    base_work();
    for (auto& t : pool) t.join();
  }
  const double base = seconds_since(t0) / double(images.size());
  const double base_cpu = (cpu_now() - c0) / double(images.size());

  // HA, one image at a time, warps in parallel.
  dlsd::gt::HaOptions o;
  o.num_warps = warps;
  o.threads = threads;
  t0 = Clock::now();
  c0 = cpu_now();
  for (const auto& img : images) dlsd::gt::homography_adaptation(img.view(), det, o);
  const double ha = seconds_since(t0) / double(images.size());
  const double ha_cpu = (cpu_now() - c0) / double(images.size());

  // HA, `threads` images at once with one thread each (what `deeplsd gt` does by default).
  o.threads = 1;
  next = 0;
  t0 = Clock::now();
  c0 = cpu_now();
  auto img_work = [&] {
    for (int j = next++; j < int(images.size()); j = next++)
      dlsd::gt::homography_adaptation(images[std::size_t(j)].view(), det, o);
  };
  {
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(img_work);
    img_work();
    for (auto& t : pool) t.join();
  }
  const double ha_img = seconds_since(t0) / double(images.size());
  const double ha_img_cpu = (cpu_now() - c0) / double(images.size());

  auto row = [&](const char* name, double wall, double cpu) {
    std::printf(
        "%-40s wall %6.2f s/image (%5.1f /min)  cpu %6.2f s/image (%5.1f /min on %d free cores)  %.2fx "
        "baseline cpu\n",
        name, wall, 60 / wall, cpu, 60.0 * threads / cpu, threads, cpu / base_cpu);
  };
  row("baseline: N detector calls, no warps", base, base_cpu);
  row("HA, warps in parallel", ha, ha_cpu);
  row("HA, images in parallel (CLI default)", ha_img, ha_img_cpu);
  return 0;
}
