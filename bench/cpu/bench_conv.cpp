// bench_cpu_conv: each 3x3 convolution of the UNet (issue 5, the layers of net::architecture),
// timed alone, once per --winograd-min value, measured in the same run so the ratios are
// comparable on a shared machine. Prints per layer the best wall time and CPU time of `repeats`
// runs and the effective GFLOP/s (2 * 9 * cin * cout * H * W).
//
// Usage: bench_cpu_conv [--width full|tiny] [--size 512] [--batch 1] [--repeats 5] [--threads 2]
//                       [--layers block1.b,df_head.b] [--winograd-min PIXELS,...]
// (--winograd-min 0: the direct kernel everywhere; 1: Winograd everywhere; default: the engine's)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "dlsd/cpu/kernels.hpp"
#include "dlsd/net/architecture.hpp"

namespace {

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string t; std::getline(ss, t, ',');) out.push_back(t);
  return out;
}

struct Layer {
  std::string name;
  int cin, cout, div;  // div: input size / layer size
};

}  // namespace

int main(int argc, char** argv) {
  std::string width = "full";
  int size = 512, batch = 1, reps = 5, threads = 2;
  std::vector<std::string> variants{std::to_string(dlsd::cpu::Workspace{}.winograd_min_pixels)}, only;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--width")
      width = next();
    else if (a == "--size")
      size = std::stoi(next());
    else if (a == "--batch")
      batch = std::stoi(next());
    else if (a == "--repeats")
      reps = std::max(1, std::stoi(next()));
    else if (a == "--threads")
      threads = std::stoi(next());
    else if (a == "--layers")
      only = split(next());
    else if (a == "--winograd-min")
      variants = split(next());
    else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 1;
    }
  }
  std::vector<Layer> layers;
  for (const auto& blk : dlsd::net::architecture(width == "tiny" ? dlsd::net::NetConfig::tiny()
                                                                 : dlsd::net::NetConfig::full())) {
    if (blk.prefix == "angle_head") continue;  // counted twice with df_head: two heads
    layers.push_back({blk.name + ".a", blk.cin, blk.cmid, 1 << blk.level});
    layers.push_back({blk.name + ".b", blk.cmid, blk.cout, 1 << blk.level});
  }
  std::printf("%-11s %5s %5s %5s", "layer", "cin", "cout", "size");
  for (const auto& v : variants)
    std::printf(" | %-7s %8s %8s %7s", ("wmin=" + v).c_str(), "ms", "cpu_ms", "GFLOP/s");
  std::printf("\n");
  std::vector<double> total(variants.size(), 0.0), total_cpu(variants.size(), 0.0);
  for (const Layer& L : layers) {
    if (!only.empty() && std::find(only.begin(), only.end(), L.name) == only.end()) continue;
    const int hw = size / L.div;
    const dlsd::cpu::Shape xs{batch, L.cin, hw, hw};
    std::mt19937 g(7);
    std::uniform_real_distribution<float> u(-1.f, 1.f);
    std::vector<float> x(xs.numel()), w(std::size_t(L.cout) * L.cin * 9), b(std::size_t(L.cout)),
        sc(std::size_t(L.cout), 0.9f), sh(std::size_t(L.cout), 0.1f);
    for (auto& v : x) v = u(g);
    for (auto& v : w) v = u(g) * 0.1f;
    for (auto& v : b) v = u(g);
    std::vector<float> y(std::size_t(batch) * L.cout * xs.plane());
    const double flop = 18.0 * L.cin * L.cout * double(xs.plane()) * batch;
    const int mult = L.name.starts_with("df_head") ? 2 : 1;  // two heads
    std::printf("%-11s %5d %5d %5d", L.name.c_str(), L.cin, L.cout, hw);
    for (std::size_t v = 0; v < variants.size(); ++v) {
      dlsd::cpu::Workspace ws;
      ws.threads = threads;
      ws.winograd_min_pixels = std::stoul(variants[v]);
      double best = 1e30, best_cpu = 1e30;
      for (int r = 0; r < reps + 1; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        const double c0 = cpu_seconds();
        dlsd::cpu::conv3x3_forward(x.data(), xs, w.data(), b.data(), L.cout, y.data(), ws,
                                   {true, sc.data(), sh.data()});
        const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (r > 0) {
          best = std::min(best, t);
          best_cpu = std::min(best_cpu, cpu_seconds() - c0);
        }
      }
      total[v] += best * mult;
      total_cpu[v] += best_cpu * mult;
      std::printf(" | %-7s %8.2f %8.2f %7.1f", "", best * 1e3, best_cpu * 1e3, flop / best * 1e-9);
    }
    std::printf("\n");
    std::fflush(stdout);
  }
  std::printf("%-11s %17s", "total", "");
  for (std::size_t v = 0; v < variants.size(); ++v)
    std::printf(" | %-7s %8.1f %8.1f %7s", "", total[v] * 1e3, total_cpu[v] * 1e3, "");
  std::printf("\n");
  return 0;
}
