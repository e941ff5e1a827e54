// deeplsd bench INPUT...: end-to-end throughput with a per-stage breakdown, per device.
#include <chrono>
#include <fstream>
#include <future>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <thread>

#include "dlsd/io/codec.hpp"
#include "batch.hpp"
#include "command.hpp"
#include "vulkan_options.hpp"
#include "dlsd/detector/detector.hpp"
#include "dlsd/error.hpp"
#include "dlsd/io/image_io.hpp"

namespace dlsd::cli {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

const std::vector<std::string> kStages{"decode", "resize", "network", "gradient",
                                       "lsd",    "filter", "refine",  "df-fit", "grad-fit"};

struct DeviceRun {
  std::string device, backend;
  std::map<std::string, double> stage_ms;  // mean per image
  double sequential_ips = 0, pipelined_ips = 0, lines = 0;
};

DeviceRun bench_device(const std::vector<std::string>& files, DetectorOptions opt,
                       const std::string& device) {
  opt.device = device;
  Detector det(opt);
  DeviceRun run{device, det.backend_name(), {}, 0, 0, 0};
  {
    auto warm = io::load_gray(files[0]);
    det.detect(warm.view());
  }  // warm-up (pipelines, caches)
  // Sequential: every stage timed on its own.
  auto t_all = Clock::now();
  for (const auto& f : files) {
    auto t0 = Clock::now();
    const auto img = io::load_gray(f);
    run.stage_ms["decode"] += ms_since(t0);
    const DetectResult r = det.detect(img.view());
    for (const auto& t : r.timings) run.stage_ms[t.stage] += t.ms;
    run.lines += double(r.lines.size());
  }
  run.sequential_ips = double(files.size()) / (ms_since(t_all) / 1000);
  for (auto& [k, v] : run.stage_ms) v /= double(files.size());
  run.lines /= double(files.size());
  // Pipelined: the network stage of image k+1 overlaps the CPU stage of image k.
  t_all = Clock::now();
  std::future<void> pending;
  for (const auto& f : files) {
    auto img = std::make_shared<Image<std::uint8_t>>(io::load_gray(f));
    DetectResult r = det.fields(img->view());
    if (pending.valid()) pending.get();
    pending = std::async(std::launch::async,
                         [&det, img, r = std::move(r)]() mutable { det.lines(img->view(), r); });
  }
  if (pending.valid()) pending.get();
  run.pipelined_ips = double(files.size()) / (ms_since(t_all) / 1000);
  return run;
}

void bar_chart(const std::string& png, const std::vector<DeviceRun>& runs) {
  const int W = 1000, row = 60, H = 80 + row * int(runs.size()), L = 180;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar colours[] = {{180, 180, 180}, {120, 120, 120}, {200, 90, 0}, {0, 160, 0},
                                {0, 140, 255},   {160, 0, 160},   {0, 0, 200},  {0, 200, 200}};
  double maxv = 1;
  for (const auto& r : runs) {
    double s = 0;
    for (const auto& k : kStages) s += r.stage_ms.count(k) ? r.stage_ms.at(k) : 0;
    maxv = std::max(maxv, s);
  }
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const int y = 40 + row * int(i);
    cv::putText(img, runs[i].backend.substr(0, 24), {5, y + 25}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0});
    double x = L;
    for (std::size_t k = 0; k < kStages.size(); ++k) {
      const double v = runs[i].stage_ms.count(kStages[k]) ? runs[i].stage_ms.at(kStages[k]) : 0;
      const double w = (W - L - 20) * v / maxv;
      cv::rectangle(img, cv::Rect(int(x), y, std::max(1, int(w)), 36), colours[k], -1);
      x += w;
    }
  }
  for (std::size_t k = 0; k < kStages.size(); ++k) {
    cv::rectangle(img, cv::Rect(L + int(k) * 100, H - 30, 14, 14), colours[k], -1);
    cv::putText(img, kStages[k], {L + int(k) * 100 + 18, H - 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0});
  }
  cv::putText(img, "ms per image by stage (sequential)", {5, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.55, {0, 0, 0});
  io::codec::write(png, img);
}

Register reg{
    "bench", "Throughput and per-stage times over a folder, per device", [](CLI::App& app) -> Runner {
      struct Args {
        std::vector<std::string> inputs;
        std::string devices = "auto", json, chart;
        int count = 20;
        DetectorOptions opt;
      };
      auto a = std::make_shared<Args>();
      app.add_option("inputs", a->inputs, "images, folders, globs or list files")->required();
      app.add_option("--devices", a->devices, "comma-separated devices to compare (auto,cpu,vulkan,...)")
          ->capture_default_str();
      app.add_option("--weights", a->opt.weights, "model weights; default: the bundled model");
      app.add_option("-n,--count", a->count, "images used (0 = all)")->capture_default_str();
      app.add_option("--max-side", a->opt.max_side, "downscale larger images")->capture_default_str();
      app.add_option("--threads", a->opt.threads, "CPU threads (0 = all)")->capture_default_str();
      add_precision_option(app, a->opt.precision);
      a->opt.tuning_cache = tuning_cache_dir();
      app.add_flag("--refine", a->opt.refine, "include refinement against DF/AF and VPs (the refine stage)");
      app.add_option("--json", a->json, "write the results as JSON");
      app.add_option("--chart", a->chart, "write a PNG bar chart of the stages");
      return [a]() {
        auto files = expand_inputs(a->inputs, true);
        if (a->count < 0) fail(ErrorKind::Usage, "--count must be >= 0");
        if (a->count > 0 && int(files.size()) > a->count) files.resize(std::size_t(a->count));
        std::vector<DeviceRun> runs;
        std::stringstream list(a->devices);
        for (std::string d; std::getline(list, d, ',');) runs.push_back(bench_device(files, a->opt, d));
        const unsigned hw = std::thread::hardware_concurrency();
        std::printf("deeplsd bench: %zu images, %u hardware threads, --threads %d\n", files.size(), hw,
                    a->opt.threads);
        std::printf("%-28s", "stage (ms/image)");
        for (const auto& r : runs) std::printf(" %20s", r.backend.substr(0, 20).c_str());
        std::printf("\n");
        for (const auto& k : kStages) {
          std::printf("%-28s", k.c_str());
          for (const auto& r : runs) std::printf(" %20.1f", r.stage_ms.count(k) ? r.stage_ms.at(k) : 0.0);
          std::printf("\n");
          if (k != "network") continue;
          // The backends' split of the network stage, where they report one (Vulkan: host timers
          // around upload / submit+wait / download, and the sum of the GPU timestamps).
          for (const char* sub : {"upload", "unet", "unet-gpu", "download"}) {
            const std::string key = "network." + std::string(sub);
            bool any = false;
            for (const auto& r : runs) any = any || r.stage_ms.count(key);
            if (!any) continue;
            std::printf("  %-26s", sub);
            for (const auto& r : runs) {
              if (r.stage_ms.count(key))
                std::printf(" %20.1f", r.stage_ms.at(key));
              else
                std::printf(" %20s", "-");
            }
            std::printf("\n");
          }
        }
        for (auto [label, f] : {std::pair{"sequential images/s", &DeviceRun::sequential_ips},
                                {"pipelined images/s", &DeviceRun::pipelined_ips},
                                {"lines/image", &DeviceRun::lines}}) {
          std::printf("%-28s", label);
          for (const auto& r : runs) std::printf(" %20.2f", r.*f);
          std::printf("\n");
        }
        if (!a->json.empty()) {
          nlohmann::ordered_json j;
          j["images"] = files.size();
          j["hardware_threads"] = hw;
          for (const auto& r : runs)
            j["runs"].push_back({{"device", r.device},
                                 {"backend", r.backend},
                                 {"stage_ms", r.stage_ms},
                                 {"sequential_ips", r.sequential_ips},
                                 {"pipelined_ips", r.pipelined_ips},
                                 {"lines", r.lines}});
          std::ofstream(a->json) << j.dump(1) << "\n";
        }
        if (!a->chart.empty()) bar_chart(a->chart, runs);
        return 0;
      };
    }};

}  // namespace
}  // namespace dlsd::cli
