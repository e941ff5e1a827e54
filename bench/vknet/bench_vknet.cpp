// bench_vknet: forward time of the Vulkan UNet (issue 4) at 512x512 and 640x480, full and tiny
// widths, with achieved GFLOP/s and, with --torch, the ratio to PyTorch CPU (2 threads, same
// architecture and size) measured in the same run. --layers prints every conv dispatch's GPU
// time and GFLOP/s (timestamps).
//   bench_vknet [--sizes 512x512,640x480] [--widths full,tiny] [--repeats 2] [--device SEL]
//               [--torch] [--layers] [--memory] [--conv-variant N]
//   --conv-variant N runs every conv layer with shader variant N (default: chosen per layer).
//   --memory prints the planned device memory per size instead of running.
//   --precision auto|fp32|fp16 storage of activations and weights (VulkanOptions::precision).
//   --tune off|auto|cached|retune [--cache DIR] the per-device conv choice (VulkanOptions::tuning).
//   --staging: device buffers unmapped, uploads/downloads through staging copies in the list.
//   --torch-device cpu|cuda|auto: where --torch runs PyTorch (auto: CUDA when importable).
//   --conv CIN:COUT:WxH,... times single 3x3 conv layers instead (GPU timestamps, best of
//   --repeats, every shader variant of --variants 0,1,.. interleaved in each repeat so they
//   share the machine's load; run with LP_NUM_THREADS=1 on a busy machine).
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "dlsd/error.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/vknet/backend.hpp"
#include "dlsd/vknet/layers.hpp"

namespace {

using namespace dlsd;

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) out.push_back(item);
  return out;
}

// CPU seconds of this process (lavapipe's worker threads included).
double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

// CPU seconds of the calling thread only.
double thread_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_THREAD, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

// Best PyTorch forward in seconds (-1 when torch is missing) and the device it ran on.
double torch_seconds(const std::string& widths, int w, int h, int reps, const std::string& device,
                     std::string* ran_on) {
  const std::string cmd = std::string("python3 ") + DLSD_BENCH_TORCH_SCRIPT + " " + widths + " " +
                          std::to_string(w) + " " + std::to_string(h) + " " + std::to_string(reps) + " " +
                          device + " 2>/dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return -1;
  double s = -1;
  char where[32] = "cpu";
  const int got = std::fscanf(p, "%lf %31s", &s, where);
  if (got < 1) s = -1;
  pclose(p);
  *ran_on = where;
  return s;
}

net::Tensor random_tensor(std::vector<int64_t> shape, std::mt19937& rng) {
  net::Tensor t{"t", std::move(shape), {}};
  t.data.resize(static_cast<size_t>(t.numel()));
  std::uniform_real_distribution<float> u(-1, 1);
  for (auto& v : t.data) v = u(rng);
  return t;
}

int run_convs(const std::vector<std::string>& shapes, std::vector<int> variants, int repeats,
              const std::string& device) {
  rt::ContextOptions co;
  co.device = device;
  rt::Context ctx(co);
  vknet::LayerRunner runner(ctx);
  if (variants.empty())
    for (int v = 0; v < vknet::LayerRunner::conv_variants(); ++v) variants.push_back(v);
  std::printf("%-22s", "conv (cin:cout:WxH)");
  for (int v : variants) std::printf(" %24s", vknet::LayerRunner::conv_variant_name(v));
  std::printf(
      "\n(GFLOP/s from GPU timestamps / GFLOP per CPU second of lavapipe's threads (process minus\n"
      " this thread, which only waits), best of %d each; ratios to the first variant in the [])\n",
      repeats);
  std::mt19937 rng(1);
  for (const auto& s : shapes) {
    int cin = 0, cout = 0, w = 0, h = 0;
    if (std::sscanf(s.c_str(), "%d:%d:%dx%d", &cin, &cout, &w, &h) != 4 || cin < 1 || cout < 1 || w < 1 ||
        h < 1)
      fail(ErrorKind::Usage, "--conv: bad shape '" + s + "' (want CIN:COUT:WxH)");
    net::ref::NCHW x(1, cin, h, w);
    std::uniform_real_distribution<float> u(-1, 1);
    for (auto& v : x.data) v = u(rng);
    const net::Tensor wt = random_tensor({cout, cin, 3, 3}, rng), b = random_tensor({cout}, rng);
    std::vector<double> best(variants.size(), 1e30), best_cpu(variants.size(), 1e30);
    for (int r = 0; r < repeats; ++r)
      for (size_t i = 0; i < variants.size(); ++i) {
        runner.set_conv_variant(variants[i]);
        const double c0 = cpu_seconds(), t0 = thread_cpu_seconds();
        runner.conv3x3(x, wt, b, nullptr);
        const double worker = (cpu_seconds() - c0) - (thread_cpu_seconds() - t0);
        best[i] = std::min(best[i], runner.last_ms());
        best_cpu[i] = std::min(best_cpu[i], worker);
      }
    const double flop = 2.0 * 9.0 * cin * cout * w * h;
    std::printf("%-22s", s.c_str());
    for (size_t i = 0; i < variants.size(); ++i)
      std::printf(" %5.1f / %5.1f [%4.2fx]", flop / (best[i] * 1e-3) * 1e-9, flop / best_cpu[i] * 1e-9,
                  best_cpu[0] / best_cpu[i]);
    std::printf("\n");
    std::fflush(stdout);
  }
  return 0;
}

int run(int argc, char** argv) {
  std::vector<std::string> sizes = {"512x512", "640x480"}, widths = {"full", "tiny"};
  int repeats = 2;
  std::string device;
  bool torch = false, layers = false, memory_only = false;
  std::vector<std::string> convs;
  std::vector<int> variants;
  int conv_variant = -1;
  bool staging = false;
  std::string torch_device = "cpu", cache;
  vknet::Precision precision = vknet::Precision::Auto;
  vknet::Tuning tuning = vknet::Tuning::Off;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) fail(ErrorKind::Usage, a + " needs a value");
      return argv[++i];
    };
    if (a == "--sizes")
      sizes = split(next());
    else if (a == "--widths")
      widths = split(next());
    else if (a == "--repeats")
      repeats = std::max(1, std::atoi(next().c_str()));
    else if (a == "--device")
      device = next();
    else if (a == "--torch")
      torch = true;
    else if (a == "--layers")
      layers = true;
    else if (a == "--memory")
      memory_only = true;
    else if (a == "--conv-variant")
      conv_variant = std::atoi(next().c_str());
    else if (a == "--conv")
      convs = split(next());
    else if (a == "--precision") {
      const std::string v = next();
      if (v != "auto" && v != "fp32" && v != "fp16") fail(ErrorKind::Usage, "--precision auto|fp32|fp16");
      precision = v == "fp16" ? vknet::Precision::Fp16 : v == "fp32" ? vknet::Precision::Fp32 : vknet::Precision::Auto;
    } else if (a == "--tune") {
      const std::string v = next();
      if (v == "off")
        tuning = vknet::Tuning::Off;
      else if (v == "auto")
        tuning = vknet::Tuning::Auto;
      else if (v == "cached")
        tuning = vknet::Tuning::Cached;
      else if (v == "retune")
        tuning = vknet::Tuning::Retune;
      else
        fail(ErrorKind::Usage, "--tune off|auto|cached|retune");
    } else if (a == "--cache")
      cache = next();
    else if (a == "--staging")
      staging = true;
    else if (a == "--torch-device")
      torch_device = next();
    else if (a == "--variants")
      for (const auto& v : split(next())) variants.push_back(std::atoi(v.c_str()));
    else
      fail(ErrorKind::Usage, "unknown option " + a);
  }
  if (!convs.empty()) return run_convs(convs, variants, repeats, device);
  if (memory_only) {
    // Planned device memory only (no device needed): activations after reuse, without reuse,
    // packed weights, input/output buffers.
    std::printf("%-5s %-9s %12s %16s %12s %8s %10s\n", "net", "size", "act_MiB", "act_noreuse_MiB",
                "weights_MiB", "io_MiB", "total_MiB");
    for (const auto& wname : widths)
      for (const auto& sz : sizes) {
        int w = 0, h = 0;
        if (std::sscanf(sz.c_str(), "%dx%d", &w, &h) != 2) fail(ErrorKind::Usage, "bad size " + sz);
        const auto m =
            vknet::plan_memory(wname == "tiny" ? net::NetConfig::tiny() : net::NetConfig::full(), w, h);
        const double mib = 1 << 20;
        std::printf("%-5s %-9s %12.1f %16.1f %12.1f %8.1f %10.1f\n", wname.c_str(), sz.c_str(),
                    static_cast<double>(m.activations) / mib,
                    static_cast<double>(m.activations_no_reuse) / mib, static_cast<double>(m.weights) / mib,
                    static_cast<double>(m.io) / mib, static_cast<double>(m.total()) / mib);
      }
    return 0;
  }
  std::printf("%-5s %-8s %10s %9s %10s %12s %10s %8s %9s %5s %s\n", "net", "size", "vulkan_ms", "GFLOP/s",
              "cpu_s", "GFLOP/cpu_s", "torch_ms", "ratio", "act_MiB", "prec", "torch_dev");
  for (const auto& wname : widths) {
    const net::NetConfig cfg = wname == "tiny" ? net::NetConfig::tiny() : net::NetConfig::full();
    const net::Weights wts = net::random_weights(cfg, 1);
    vknet::VulkanOptions vo;
    vo.device = device;
    vo.conv_variant = conv_variant;
    vo.precision = precision;
    vo.tuning = tuning;
    vo.tuning_cache = cache;
    vo.force_staging = staging;
    auto be = vknet::make_vulkan_backend(wts, vo);
    const bool fp16 = be->name().find("fp16") != std::string::npos;
    for (const auto& sz : sizes) {
      int w = 0, h = 0;
      if (std::sscanf(sz.c_str(), "%dx%d", &w, &h) != 2) fail(ErrorKind::Usage, "bad size " + sz);
      Image<float> img(w, h);
      std::mt19937 rng(1);
      std::uniform_real_distribution<float> u(0, 1);
      for (auto& v : img.vec()) v = u(rng);
      be->forward(img.view());  // plans memory, records the command list, warms up
      double best = 1e30, best_cpu = 1e30;
      for (int r = 0; r < repeats; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        const double c0 = cpu_seconds();
        be->forward(img.view());
        best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        best_cpu = std::min(best_cpu, cpu_seconds() - c0);
      }
      const auto flops = vknet::layer_flops(cfg, w, h);
      double total = 0;
      for (const auto& [n, f] : flops) total += f;
      std::string torch_on = "-";
      const double ts = torch ? torch_seconds(wname, w, h, repeats, torch_device, &torch_on) : -1;
      const auto mem = vknet::plan_memory(cfg, w, h);
      char tms[32] = "-", ratio[32] = "-";
      if (ts > 0) {
        std::snprintf(tms, sizeof tms, "%.1f", ts * 1e3);
        std::snprintf(ratio, sizeof ratio, "%.3fx", ts / best);
      }
      std::printf("%-5s %-8s %10.1f %9.1f %10.2f %12.1f %10s %8s %9.1f %5s %s\n", wname.c_str(), sz.c_str(),
                  best * 1e3, total / best * 1e-9, best_cpu, total / best_cpu * 1e-9, tms, ratio,
                  static_cast<double>(mem.activations) / (1 << 20), fp16 ? "fp16" : "fp32",
                  ts > 0 ? torch_on.c_str() : "-");
      if (layers) {
        std::map<std::string, double> fl(flops.begin(), flops.end());
        // A layer may be several dispatches (conv outputs split over storage bindings): one
        // line per layer with their summed time.
        std::vector<net::LayerTime> merged;
        for (const auto& t : be->last_timings())
          if (!merged.empty() && merged.back().name == t.name)
            merged.back().ms += t.ms;
          else
            merged.push_back(t);
        for (const auto& t : merged) {
          const auto it = fl.find(t.name);
          if (it == fl.end())
            std::printf("    %-28s %9.2f ms\n", t.name.c_str(), t.ms);
          else
            std::printf("    %-28s %9.2f ms %7.1f GFLOP/s\n", t.name.c_str(), t.ms,
                        it->second / (t.ms * 1e-3) * 1e-9);
        }
      }
      std::fflush(stdout);
    }
  }
  std::printf(
      "(ratio = torch_ms / vulkan_ms: > 1 means the Vulkan backend is faster; best of %d;\n"
      " GFLOP/cpu_s = FLOPs per CPU second of this process, lavapipe threads included)\n",
      repeats);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const dlsd::Error& e) {
    std::fprintf(stderr, "bench_vknet: %s\n", e.what());
    return e.exit_code();
  }
}
