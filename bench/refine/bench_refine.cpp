// Refinement speed (issue 9): a synthetic 640x480 Manhattan scene of ~500 segments perturbed by
// up to 1.5 px / 2 degrees, and the York cases of ../shared/data/refine-reference when present.
// Each configuration: 1 warm-up call, then the median of N timed calls (steady_clock), fields
// already in memory, VP detection included (as in the reference's timings).
// Usage: bench_refine [N=15]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>

#include "dlsd/gt/rasterize.hpp"
#include "dlsd/io/pfm.hpp"
#include "dlsd/refine/refine.hpp"

using namespace dlsd;

namespace {

double cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return 1e3 * double(ts.tv_sec) + 1e-6 * double(ts.tv_nsec);
}

// Median wall time, and the median process CPU time (all threads) of the same calls: on a
// loaded machine the CPU time is the load-independent measure.
struct Timing {
  double wall = 0, cpu = 0;
};

Timing median_ms(int n, const std::function<void()>& f) {
  f();  // warm-up
  std::vector<double> t, c;
  for (int i = 0; i < n; ++i) {
    const double c0 = cpu_ms();
    const auto a = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
    c.push_back(cpu_ms() - c0);
  }
  std::sort(t.begin(), t.end());
  std::sort(c.begin(), c.end());
  return {t[t.size() / 2], c[c.size() / 2]};
}

struct Scene {
  Image<float> df, af;
  Segments in;
  std::string name;
};

Scene synthetic(int n) {
  const int w = 640, h = 480;
  const double vps[3][2] = {{-401.59, 169.23}, {319.5, 3797.18}, {673.04, 169.23}};
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> ux(20, w - 20), uy(20, h - 20), ul(25, 110), ud(-1.5, 1.5),
      ua(-2, 2);
  Segments truth, in;
  while (int(truth.size()) < n) {
    const auto& v = vps[truth.size() % 3];
    const double mx = ux(rng), my = uy(rng), L = ul(rng), dx = v[0] - mx, dy = v[1] - my,
                 nn = std::hypot(dx, dy);
    truth.push_back(
        {mx - 0.5 * L * dx / nn, my - 0.5 * L * dy / nn, mx + 0.5 * L * dx / nn, my + 0.5 * L * dy / nn});
    const double d = ud(rng), a = std::atan2(dy, dx) + ua(rng) * M_PI / 180;
    const double cx = mx - d * dy / nn, cy = my + d * dx / nn;
    in.push_back({cx - 0.5 * L * std::cos(a), cy - 0.5 * L * std::sin(a), cx + 0.5 * L * std::cos(a),
                  cy + 0.5 * L * std::sin(a)});
  }
  gt::RasterOptions ro;
  ro.max_dist = 5;
  gt::Raster r = gt::rasterize(truth, w, h, ro);
  return {std::move(r.df), std::move(r.af), in, "synthetic-manhattan-" + std::to_string(n)};
}

bool york(const std::string& id, Scene* s) {
  const std::string d = std::string(DLSD_BENCH_SHARED_DATA) + "/refine-reference/real-york-" + id;
  if (!std::filesystem::is_directory(d)) return false;
  s->df = io::read_pfm(d + "/df.pfm");
  s->af = io::read_pfm(d + "/af.pfm");
  std::ifstream f(d + "/lines_in.txt");
  for (Segment g; f >> g.x1 >> g.y1 >> g.x2 >> g.y2;) s->in.push_back(g);
  s->name = "real-york-" + id;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::max(1, std::atoi(argv[1])) : 15;
  std::vector<Scene> scenes;
  scenes.push_back(synthetic(500));
  for (const char* id : {"P1020177", "P1080045"}) {
    Scene s;
    if (york(id, &s)) scenes.push_back(std::move(s));
  }
  std::printf("median of %d calls (ms); paper: 154 ms without VPs, 542 ms with (goal < 50 / 100 ms)\n", n);
  std::printf("wall ms, with the CPU ms of all threads in brackets (the load-independent measure)\n");
  std::printf("%-24s %5s | %17s %17s %5s | %17s %17s %5s | %s\n", "scene", "lines", "noVP 1t", "noVP 2t", "x",
              "VP 1t", "VP 2t", "x", "VP detection 1t");
  auto cell = [](const Timing& x) {
    char b[40];
    std::snprintf(b, sizeof b, "%7.1f (%7.1f)", x.wall, x.cpu);
    return std::string(b);
  };
  for (const Scene& s : scenes) {
    Timing t[2][2];
    for (int vp = 0; vp < 2; ++vp)
      for (int th = 0; th < 2; ++th) {
        refine::Options o = refine::Options::line_refiner();
        o.use_vps = vp == 1;
        o.num_threads = th + 1;
        t[vp][th] = median_ms(n, [&] { (void)refine::refine(s.df.view(), s.af.view(), s.in, o); });
      }
    const Timing det = median_ms(n, [&] { (void)refine::detect_vps(s.in, {}); });
    std::printf("%-24s %5zu | %s %s %5.2f | %s %s %5.2f | %s\n", s.name.c_str(), s.in.size(),
                cell(t[0][0]).c_str(), cell(t[0][1]).c_str(), t[0][0].wall / t[0][1].wall,
                cell(t[1][0]).c_str(), cell(t[1][1]).c_str(), t[1][0].wall / t[1][1].wall, cell(det).c_str());
  }
  return 0;
}
