// bench_cpu: timings of the CPU engine (issue 5). For each width (full, tiny), crop size and
// batch: eval forward (Backend-equivalent, batch via the UNet) and one training step
// (forward + loss + backward + Adam). GFLOP/s count 353.1 GFLOP per full 512x512 forward
// (127 tiny, facts 1.7) and 3x that for a training step (forward, input and weight gradients).
// With --torch, PyTorch CPU (2 threads, NCHW and channels_last) runs the same shapes in the same
// run via /usr/bin/python3 (skipped when unavailable).
//
// Usage: bench_cpu [--widths full,tiny] [--sizes 256,512] [--batches 1,4] [--modes fwd,train]
//                  [--repeats 3] [--threads 2] [--torch] [--gemm] [--winograd-min PIXELS] [--big]
//        bench_cpu --widths full --write-model FILE.dlsd   (the benchmark's random weights as a file)
// cpu_s is the process CPU time of the best run: on a machine shared with other jobs it, not the
// wall time, shows the engine's cost (wall ~ cpu_s / threads when the cores are free).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "dlsd/cpu/kernels.hpp"
#include "dlsd/cpu/trainer.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/net/weights_io.hpp"

namespace {

using Clock = std::chrono::steady_clock;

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

struct TorchTime {
  std::string format;
  double wall, cpu;
};

// Best of `reps` PyTorch timings per memory format, or empty on failure.
std::vector<TorchTime> torch_time(const std::string& width, int size, int batch, const std::string& mode,
                                  int reps) {
  const std::string cmd = std::string("/usr/bin/python3 ") + DLSD_BENCH_TORCH_SCRIPT + " " + width + " " +
                          std::to_string(size) + " " + std::to_string(batch) + " " + mode + " " +
                          std::to_string(reps) + " 2>/dev/null";
  std::vector<TorchTime> out;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return out;
  char name[64];
  double t = 0, c = 0;
  while (std::fscanf(p, "%63s %lf %lf", name, &t, &c) == 3) out.push_back({name, t, c});
  pclose(p);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> widths{"tiny", "full"}, modes{"fwd", "train"};
  std::vector<int> sizes{256, 512}, batches{1, 4};
  int reps = 3, threads = 2;
  bool torch = false, gemm = false, big = false;
  std::string write_model;
  std::size_t winograd_min = dlsd::cpu::CpuOptions{}.winograd_min_pixels;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--widths")
      widths = split(next());
    else if (a == "--modes")
      modes = split(next());
    else if (a == "--sizes") {
      sizes.clear();
      for (auto& s : split(next())) sizes.push_back(std::stoi(s));
    } else if (a == "--batches") {
      batches.clear();
      for (auto& s : split(next())) batches.push_back(std::stoi(s));
    } else if (a == "--repeats")
      reps = std::max(1, std::stoi(next()));
    else if (a == "--threads")
      threads = std::stoi(next());
    else if (a == "--torch")
      torch = true;
    else if (a == "--gemm")
      gemm = true;
    else if (a == "--big")
      big = true;
    else if (a == "--winograd-min")
      winograd_min = std::stoul(next());
    else if (a == "--write-model")  // the random weights of --widths' first width, as a .dlsd
      write_model = next();
    else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 1;
    }
  }
  if (!write_model.empty()) {
    // For whole-process runs of the same network (`deeplsd fields --weights FILE`, README).
    const auto cfg = widths.front() == "full" ? dlsd::net::NetConfig::full() : dlsd::net::NetConfig::tiny();
    dlsd::net::save_weights(write_model, dlsd::net::random_weights(cfg, 1), dlsd::net::WeightDtype::F32,
                            true);
    std::printf("wrote %s (%s, random seed 1)\n", write_model.c_str(), widths.front().c_str());
    return 0;
  }
  std::printf("%-5s %5s %5s %-6s %10s %9s %9s %22s %22s\n", "width", "size", "batch", "mode", "seconds",
              "cpu_s", "GFLOP/s", "torch_nchw(wall ratio/cpu ratio)", "torch_channels_last");
  for (const auto& wname : widths) {
    const dlsd::net::NetConfig cfg =
        wname == "full" ? dlsd::net::NetConfig::full() : dlsd::net::NetConfig::tiny();
    const auto w0 = dlsd::net::random_weights(cfg, 1);
    const double gflop512 = wname == "full" ? 353.1 : 127.0;
    for (int size : sizes)
      for (int batch : batches)
        for (const auto& mode : modes) {
          const std::size_t n = std::size_t(batch) * size * size;
          // A training step keeps every activation: about 8 KB per pixel at full width.
          if (mode == "train" && n > (std::size_t(1) << 19) && !big) {
            std::printf("%-5s %5d %5d %-6s   skipped (needs ~%.0f GB; --big runs it)\n", wname.c_str(), size,
                        batch, mode.c_str(), double(n) * 8.5e3 / 1e9);
            continue;
          }
          std::mt19937 g(3);
          std::uniform_real_distribution<float> u(0.f, 1.f);
          std::vector<float> img(n), gdf(n), gaf(n);
          for (std::size_t i = 0; i < n; ++i) {
            img[i] = u(g);
            gdf[i] = 8.f * u(g);
            gaf[i] = 3.14159f * u(g);
          }
          const dlsd::cpu::TrainBatch b{batch, size, size, img.data(), gdf.data(), gaf.data(), nullptr};
          dlsd::cpu::CpuOptions eo;
          eo.threads = threads;
          eo.winograd_min_pixels = winograd_min;
          eo.force_gemm = gemm;
          dlsd::cpu::Trainer tr(w0, {}, eo);
          double best = 1e30, best_cpu = 1e30;
          for (int r = 0; r < reps + 1; ++r) {  // the first run warms the buffers up
            const auto t0 = Clock::now();
            const double c0 = cpu_seconds();
            if (mode == "fwd")
              tr.evaluate(b);
            else
              tr.train_step(b);
            const double s = std::chrono::duration<double>(Clock::now() - t0).count();
            if (r > 0) {
              best = std::min(best, s);
              best_cpu = std::min(best_cpu, cpu_seconds() - c0);
            }
          }
          const double flop =
              gflop512 * batch * (double(size) * size) / (512.0 * 512.0) * (mode == "fwd" ? 1 : 3);
          std::string tn = "-", tc = "-";
          if (torch) {
            for (const auto& t : torch_time(wname, size, batch, mode, reps)) {
              // wall seconds, our wall / theirs, our CPU time / theirs
              char buf[96];
              std::snprintf(buf, sizeof buf, "%.2fs %.2fx/%.2fx", t.wall, best / t.wall, best_cpu / t.cpu);
              (t.format == "nchw" ? tn : tc) = buf;
            }
          }
          std::printf("%-5s %5d %5d %-6s %10.3f %9.3f %9.1f %22s %22s\n", wname.c_str(), size, batch,
                      mode.c_str(), best, best_cpu, flop / best, tn.c_str(), tc.c_str());
          std::fflush(stdout);
        }
  }
  return 0;
}
