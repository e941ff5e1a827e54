// bench_cpu_stages [--reps N] [--weights FILE] [--max-side N] [--photo W H] IMAGES...: for each image, the
// network once (CPU engine, one thread), then Detector::lines() N times on one thread (default
// fits, no --refine): the median time of each CPU stage and of the whole, and how many
// full-size planes lines() allocates per image: the frame's planes as make_frame reports them
// (DetectorOptions::plane_log), and every heap block of at least one byte per pixel that any
// code (the frame, LSD, the fits) allocates during lines(), counted by this program's own
// malloc (after the first call, which also fills LSD's reusable workspace); and the minor page
// faults of the call.
#include <malloc.h>
#include <sys/resource.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "dlsd/detector/detector.hpp"
#include "dlsd/error.hpp"
#include "dlsd/io/image_io.hpp"

// Counting allocator: glibc's own entry points do the work. Blocks >= g_min bytes are counted
// while g_on is set (one thread allocates then).
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void* __libc_memalign(std::size_t, std::size_t);
namespace {
std::atomic<bool> g_on{false};
std::atomic<std::size_t> g_min{~std::size_t(0)}, g_count{0}, g_bytes{0};
void note(std::size_t n) {
  if (g_on.load(std::memory_order_relaxed) && n >= g_min.load(std::memory_order_relaxed)) {
    g_count.fetch_add(1, std::memory_order_relaxed);
    g_bytes.fetch_add(n, std::memory_order_relaxed);
  }
}
}  // namespace
extern "C" {
void* malloc(std::size_t n) {
  note(n);
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  note(a * b);
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  note(n);
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t al, std::size_t n) {
  note(n);
  return __libc_memalign(al, n);
}
void* memalign(std::size_t al, std::size_t n) {
  note(n);
  return __libc_memalign(al, n);
}
int posix_memalign(void** out, std::size_t al, std::size_t n) {
  note(n);
  *out = __libc_memalign(al, n);
  return *out ? 0 : 12;  // ENOMEM
}
}

namespace {

// CPU time of this thread (lines() runs on it alone): less disturbed by other load than wall.
double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

long minor_faults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// VmRSS or VmHWM (peak) of this process from /proc/self/status, in kB.
long status_kb(const char* key) {
  std::FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return -1;
  char line[256];
  long v = -1;
  while (std::fgets(line, sizeof line, f))
    if (std::strncmp(line, key, std::strlen(key)) == 0) v = std::atol(line + std::strlen(key) + 1);
  std::fclose(f);
  return v;
}

// Resets the peak RSS to the current RSS (Linux: "5" into clear_refs).
void reset_peak() {
  malloc_trim(0);
  if (std::FILE* f = std::fopen("/proc/self/clear_refs", "w")) {
    std::fputs("5", f);
    std::fclose(f);
  }
}

// The CPU stages alone on a W x H photo: the network runs on a 1024 px reduction (cheap), its
// fields are resized to W x H, and lines() runs at full size; the process RSS before lines() and its peak
// during lines() (the peak is reset to the current RSS before it; the network ran before).
int photo_peak(dlsd::DetectorOptions opt, const std::string& path, int w, int h) {
  try {
    const dlsd::Image<std::uint8_t> src = dlsd::io::load_gray(path);
    dlsd::Image<std::uint8_t> gray(w, h);
    cv::resize(cv::Mat(src.height(), src.width(), CV_8UC1, const_cast<std::uint8_t*>(src.data())),
               cv::Mat(h, w, CV_8UC1, gray.data()), cv::Size(w, h), 0, 0, cv::INTER_CUBIC);
    dlsd::DetectorOptions small = opt;
    small.max_side = 1024;
    dlsd::DetectResult r;
    {
      dlsd::Detector net(small);
      const dlsd::DetectResult f = net.fields(gray.view());
      auto up = [&](const dlsd::Image<float>& p, int interp) {
        dlsd::Image<float> out(w, h);
        cv::resize(cv::Mat(p.height(), p.width(), CV_32FC1, const_cast<float*>(p.data())),
                   cv::Mat(h, w, CV_32FC1, out.data()), cv::Size(w, h), 0, 0, interp);
        return out;
      };
      r.width = w, r.height = h;
      r.fields = {up(f.fields.df, cv::INTER_LINEAR), up(f.fields.af, cv::INTER_NEAREST)};
    }
    opt.max_side = 0;
    dlsd::Detector det(opt);
    reset_peak();
    const long before = status_kb("VmRSS:");
    const double c0 = thread_cpu_ms();
    det.lines(gray.view(), r);
    const double cpu = thread_cpu_ms() - c0;
    const long after = status_kb("VmHWM:");
    std::printf("# bench_cpu_stages --photo %dx%d (%s): %zu lines, lines() %.0f ms CPU\n", w, h, path.c_str(),
                r.lines.size(), cpu);
    std::printf(
        "RSS before lines() %ld MB (image, fields, model), peak during lines() %ld MB: the CPU stages add "
        "%ld MB\n",
        before / 1024, after / 1024, (after - before) / 1024);
  } catch (const dlsd::Error& e) {
    std::fprintf(stderr, "bench_cpu_stages: %s\n", e.what());
    return 2;
  }
  return 0;
}

// The usage (status 0 for --help, else 1 naming the unknown option or the missing images).
int usage(int status, const std::string& bad) {
  if (!bad.empty() && status != 0)
    std::fprintf(stderr, "bench_cpu_stages: unknown option '%s'\n", bad.c_str());
  std::fprintf(status ? stderr : stdout,
               "usage: bench_cpu_stages [--reps N] [--weights FILE] [--max-side N] [--photo W H] IMAGES...\n"
               "  --reps N      calls of Detector::lines() per image (median; default 9)\n"
               "  --weights F   model weights (default: the bundled model)\n"
               "  --max-side N  processing size, as deeplsd detect --max-side\n"
               "  --photo W H   instead: the peak memory of lines() on the first image made W x H\n");
  return status;
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 9;
  int photo_w = 0, photo_h = 0;  // --photo W H: the CPU stages' peak memory on a W x H photo
  dlsd::DetectorOptions opt;
  opt.device = "cpu";
  opt.threads = 1;
  std::vector<std::string> images;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--reps" && i + 1 < argc)
      reps = std::max(1, std::atoi(argv[++i]));
    else if (a == "--weights" && i + 1 < argc)
      opt.weights = argv[++i];
    else if (a == "--max-side" && i + 1 < argc)
      opt.max_side = std::atoi(argv[++i]);
    else if (a == "--photo" && i + 2 < argc)
      photo_w = std::atoi(argv[++i]), photo_h = std::atoi(argv[++i]);
    else if (a == "-h" || a == "--help" || (a.size() > 1 && a[0] == '-'))
      return usage(a == "-h" || a == "--help" ? 0 : 1, a);
    else
      images.push_back(a);
  }
  if (images.empty()) return usage(1, "");
  std::map<std::string, std::size_t> frame_planes;
  // (A build of the old detector has no plane_log: the same source then counts the heap only.)
  auto set_log = [&](auto& o) {
    if constexpr (requires { o.plane_log; })
      o.plane_log = [&](const char* name, std::size_t) { ++frame_planes[name]; };
  };
  set_log(opt);
  if (photo_w > 0 && photo_h > 0) return photo_peak(opt, images.at(0), photo_w, photo_h);
  try {
    dlsd::Detector det(opt);
    const char* stages[] = {"gradient", "lsd", "filter", "df-fit", "grad-fit"};
    std::map<std::string, std::vector<double>> all;  // per-image medians
    std::vector<double> planes_all;
    std::printf("# bench_cpu_stages: one thread, %d reps per image (median), default fits, no refine\n",
                reps);
    std::printf(
        "# stage columns: wall ms (Detector timings); wall_ms / cpu_ms: the whole lines() call, wall and\n"
        "# this thread's CPU time; frame: planes make_frame reported; planes / plane_MB: heap blocks of\n"
        "# >= W*H bytes allocated during lines()\n");
    std::printf("%-16s %9s %9s %9s %9s %9s %9s %9s %7s %7s %9s %7s\n", "image", "gradient", "lsd", "filter",
                "df-fit", "grad-fit", "wall_ms", "cpu_ms", "frame", "planes", "plane_MB", "faults");
    for (const std::string& path : images) {
      const dlsd::Image<std::uint8_t> gray = dlsd::io::load_gray(path);
      const dlsd::DetectResult base = det.fields(gray.view());
      std::map<std::string, std::vector<double>> t;
      std::size_t planes = 0, bytes = 0, frame = 0;
      const std::size_t w = std::size_t(base.fields.df.width()), h = std::size_t(base.fields.df.height());
      for (int k = 0; k <= reps; ++k) {
        dlsd::DetectResult r = base;
        frame_planes.clear();
        g_count = 0, g_bytes = 0, g_min = w * h;
        g_on = true;
        const auto t0 = std::chrono::steady_clock::now();
        const double c0 = thread_cpu_ms();
        const long f0 = minor_faults();
        det.lines(gray.view(), r);
        const double cpu = thread_cpu_ms() - c0;
        const long faults = minor_faults() - f0;
        const double ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        g_on = false;
        if (k == 0) continue;  // warm-up: LSD's workspace grows to the image once
        planes = g_count, bytes = g_bytes, frame = 0;
        for (const auto& [name, n] : frame_planes) frame += n;
        for (const auto& s : r.timings) t[s.stage].push_back(s.ms);
        t["wall"].push_back(ms);
        t["cpu"].push_back(cpu);
        t["faults"].push_back(double(faults));
      }
      std::string name = path.substr(path.find_last_of('/') + 1);
      if (name.size() > 16) name = name.substr(0, 16);
      std::printf("%-16s", name.c_str());
      for (const char* s : stages) {
        all[s].push_back(median(t[s]));
        std::printf(" %9.2f", median(t[s]));
      }
      all["wall"].push_back(median(t["wall"]));
      all["cpu"].push_back(median(t["cpu"]));
      planes_all.push_back(double(planes));
      std::printf(" %9.2f %9.2f %7zu %7zu %9.1f %7.0f\n", median(t["wall"]), median(t["cpu"]), frame, planes,
                  double(bytes) / 1048576.0, median(t["faults"]));
    }
    std::printf("%-16s", "median");
    for (const char* s : stages) std::printf(" %9.2f", median(all[s]));
    std::printf(" %9.2f %9.2f %7s %7.0f\n", median(all["wall"]), median(all["cpu"]), "", median(planes_all));
    std::printf("# frame planes (make_frame, per image):");
    for (const auto& [name, n] : frame_planes) std::printf(" %s x%zu", name.c_str(), n);
    std::printf("\n");
  } catch (const dlsd::Error& e) {
    std::fprintf(stderr, "bench_cpu_stages: %s\n", e.what());
    return 2;
  }
  return 0;
}
