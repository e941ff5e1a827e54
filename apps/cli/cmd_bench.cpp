// deeplsd bench INPUT...: end-to-end throughput with a per-stage breakdown, per device.
#include <algorithm>
#include <filesystem>
#include <fstream>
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

namespace fs = std::filesystem;

const std::vector<std::string> kStages{"decode", "resize", "network", "gradient",
                                       "lsd",    "filter", "refine",  "df-fit", "grad-fit"};

// Disjoint sorted intervals (ns) and their measures, for the overlap of timelines.
using Intervals = std::vector<std::pair<int64_t, int64_t>>;
Intervals merged(Intervals v) {
  std::sort(v.begin(), v.end());
  Intervals out;
  for (const auto& [b, e] : v)
    if (!out.empty() && b <= out.back().second)
      out.back().second = std::max(out.back().second, e);
    else
      out.emplace_back(b, e);
  return out;
}
double measure_ms(const Intervals& m) {
  double s = 0;
  for (const auto& [b, e] : m) s += double(e - b);
  return s * 1e-6;
}
double overlap_ms(const Intervals& a, const Intervals& b) {  // both merged
  double s = 0;
  for (std::size_t i = 0, j = 0; i < a.size() && j < b.size();) {
    s += double(std::max<int64_t>(0, std::min(a[i].second, b[j].second) - std::max(a[i].first, b[j].first)));
    (a[i].second < b[j].second ? i : j)++;
  }
  return s * 1e-6;
}

// The device's work on an image: its GPU timestamps ("gpu:*"), else the host's network spans
// (a CPU engine, or tiled and multiscale forwards).
bool is_device_span(const std::vector<TimeSpan>& tl, const TimeSpan& s) {
  const bool gpu =
      std::any_of(tl.begin(), tl.end(), [](const TimeSpan& t) { return t.name.rfind("gpu:", 0) == 0; });
  return gpu ? s.name.rfind("gpu:", 0) == 0 : s.name == "unet" || s.name == "network";
}

// One pass of detect_batch over the images, with its timelines.
struct Pass {
  double wall_ms = 0, ips = 0, device_ms = 0, cpu_ms = 0, device_cpu_ms = 0, device_io_ms = 0;
  int64_t start_ns = 0;
  std::vector<std::vector<TimeSpan>> timelines;
  std::vector<Segments> lines;
  std::map<std::string, double> stage_ms;  // mean per image
};

Pass run_pass(Detector& det, const std::vector<std::string>& files, bool pipeline) {
  Pass p;
  p.timelines.resize(files.size());
  p.lines.resize(files.size());
  p.start_ns = steady_now_ns();
  det.detect_batch(
      files.size(), [&](std::size_t i) { return io::load_gray(files[i]); },
      [&](std::size_t i, ImageView<const std::uint8_t>, DetectResult* r, std::exception_ptr error) {
        if (error) std::rethrow_exception(error);
        for (const auto& t : r->timings) p.stage_ms[t.stage] += t.ms;
        for (const auto& t : r->timeline)
          if (t.name == "load") p.stage_ms["decode"] += t.ms();
        p.timelines[i] = r->timeline;
        p.lines[i] = r->lines;
      },
      pipeline);
  p.wall_ms = double(steady_now_ns() - p.start_ns) * 1e-6;
  p.ips = double(files.size()) / (p.wall_ms / 1000);
  for (auto& [k, v] : p.stage_ms) v /= double(files.size());
  Intervals device, cpu, io;
  for (const auto& tl : p.timelines)
    for (const auto& s : tl) {
      if (is_device_span(tl, s)) device.emplace_back(s.begin_ns, s.end_ns);
      if (s.name == "cpu-stages") cpu.emplace_back(s.begin_ns, s.end_ns);
      if (s.name == "load" || s.name == "upload") io.emplace_back(s.begin_ns, s.end_ns);
    }
  device = merged(device), cpu = merged(cpu), io = merged(io);
  p.device_ms = measure_ms(device);
  p.cpu_ms = measure_ms(cpu);
  p.device_cpu_ms = overlap_ms(device, cpu);
  p.device_io_ms = overlap_ms(device, io);
  return p;
}

// Per image: load, upload, device, download and CPU stages, in ms from the pass's start.
void print_timeline(const std::string& title, const Pass& p, const std::vector<std::string>& files) {
  std::printf("%s (ms from the pass's start; device = GPU timestamps on the host clock)\n", title.c_str());
  std::printf("%-24s %17s %17s %17s %17s %17s\n", "image", "load", "upload", "device", "download",
              "cpu-stages");
  auto span = [&](const std::vector<TimeSpan>& tl, auto pick) {
    int64_t b = INT64_MAX, e = INT64_MIN;
    for (const auto& s : tl)
      if (pick(s)) b = std::min(b, s.begin_ns), e = std::max(e, s.end_ns);
    char buf[64];
    if (b > e) return std::string("-");
    std::snprintf(buf, sizeof buf, "%.1f-%.1f", double(b - p.start_ns) * 1e-6, double(e - p.start_ns) * 1e-6);
    return std::string(buf);
  };
  for (std::size_t i = 0; i < files.size(); ++i) {
    const auto& tl = p.timelines[i];
    const std::string name = fs::path(files[i]).filename().string().substr(0, 24);
    auto named = [](const char* n) { return [n](const TimeSpan& s) { return s.name == n; }; };
    std::printf("%-24s %17s %17s %17s %17s %17s\n", name.c_str(), span(tl, named("load")).c_str(),
                span(tl, named("upload")).c_str(),
                span(tl, [&](const TimeSpan& s) { return is_device_span(tl, s); }).c_str(),
                span(tl, named("download")).c_str(), span(tl, named("cpu-stages")).c_str());
  }
}

struct DeviceRun {
  std::string device, backend;
  Pass sequential, pipelined;
  double lines = 0;
  bool identical = true;  // the pipelined pass found the same segments as the sequential one
};

DeviceRun bench_device(const std::vector<std::string>& files, DetectorOptions opt,
                       const std::string& device) {
  opt.device = device;
  Detector det(opt);
  DeviceRun run{device, det.backend_name(), {}, {}, 0, true};
  // Warm-up (pipelines, caches, both in-flight slots): the first image twice, pipelined.
  const std::vector<std::string> warm{files[0], files[0]};
  run_pass(det, warm, true);
  // The baseline, one image after the other, then the pipeline over the same images.
  run.sequential = run_pass(det, files, false);
  run.pipelined = run_pass(det, files, true);
  for (std::size_t i = 0; i < files.size(); ++i) {
    run.lines += double(run.sequential.lines[i].size());
    const auto &a = run.sequential.lines[i], &b = run.pipelined.lines[i];
    run.identical = run.identical && a.size() == b.size() &&
                    std::equal(a.begin(), a.end(), b.begin(), [](const Segment& x, const Segment& y) {
                      return x.x1 == y.x1 && x.y1 == y.y1 && x.x2 == y.x2 && x.y2 == y.y2;
                    });
  }
  run.lines /= double(files.size());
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
    for (const auto& k : kStages) s += r.sequential.stage_ms.count(k) ? r.sequential.stage_ms.at(k) : 0;
    maxv = std::max(maxv, s);
  }
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const int y = 40 + row * int(i);
    cv::putText(img, runs[i].backend.substr(0, 24), {5, y + 25}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0});
    double x = L;
    for (std::size_t k = 0; k < kStages.size(); ++k) {
      const auto& st = runs[i].sequential.stage_ms;
      const double v = st.count(kStages[k]) ? st.at(kStages[k]) : 0;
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
        bool timeline = false;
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
      app.add_flag("--timeline", a->timeline,
                   "print each image's timeline (load, upload, device, download, CPU stages) in both passes");
      app.footer(
          "Each device runs the images twice through Detector::detect_batch: one after the other (the "
          "baseline, as detect --no-pipeline) and pipelined (image k's network on the device while image "
          "k-1's CPU stages run and image k+1 is decoded and uploaded). The stage table is the "
          "sequential pass's; the pass table measures the overlap from the timelines (GPU timestamps "
          "placed on the host clock).");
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
        auto stage = [](const DeviceRun& r, const std::string& k) {
          const auto& st = r.sequential.stage_ms;
          return st.count(k) ? st.at(k) : -1.0;
        };
        for (const auto& k : kStages) {
          std::printf("%-28s", k.c_str());
          for (const auto& r : runs) std::printf(" %20.1f", std::max(0.0, stage(r, k)));
          std::printf("\n");
          if (k != "network") continue;
          // The backends' split of the network stage, where they report one (Vulkan: host timers
          // around upload / submit+wait / download, and the sum of the GPU timestamps).
          for (const char* sub : {"upload", "unet", "unet-gpu", "download"}) {
            const std::string key = "network." + std::string(sub);
            bool any = false;
            for (const auto& r : runs) any = any || stage(r, key) >= 0;
            if (!any) continue;
            std::printf("  %-26s", sub);
            for (const auto& r : runs) {
              if (stage(r, key) >= 0)
                std::printf(" %20.1f", stage(r, key));
              else
                std::printf(" %20s", "-");
            }
            std::printf("\n");
          }
        }
        auto row = [&](const char* label, auto value, const char* fmt = " %20.2f") {
          std::printf("%-28s", label);
          for (const auto& r : runs) std::printf(fmt, value(r));
          std::printf("\n");
        };
        row("sequential images/s", [](const DeviceRun& r) { return r.sequential.ips; });
        row("pipelined images/s", [](const DeviceRun& r) { return r.pipelined.ips; });
        row("lines/image", [](const DeviceRun& r) { return r.lines; });
        std::printf("%-28s", "pipelined = sequential");
        for (const auto& r : runs) std::printf(" %20s", r.identical ? "yes" : "NO");
        std::printf("\n");
        // Overlap over each whole pass: the union of the device's work (GPU timestamps) against
        // the union of the CPU stages and of the loads + uploads.
        std::printf("\n%-28s", "pass (ms in total)");
        for (const auto& r : runs)
          std::printf(" %20s %20s", (r.backend.substr(0, 15) + " seq").c_str(),
                      (r.backend.substr(0, 15) + " pipe").c_str());
        std::printf("\n");
        for (auto [label, f] : {std::pair{"wall", &Pass::wall_ms},
                                {"device busy", &Pass::device_ms},
                                {"CPU stages", &Pass::cpu_ms},
                                {"device || CPU stages", &Pass::device_cpu_ms},
                                {"device || load+upload", &Pass::device_io_ms}}) {
          std::printf("%-28s", label);
          for (const auto& r : runs) std::printf(" %20.1f %20.1f", r.sequential.*f, r.pipelined.*f);
          std::printf("\n");
        }
        if (a->timeline)
          for (const auto& r : runs) {
            std::printf("\n");
            print_timeline(r.backend + ", sequential (--no-pipeline)", r.sequential, files);
            print_timeline(r.backend + ", pipelined", r.pipelined, files);
          }
        if (!a->json.empty()) {
          auto pass_json = [](const Pass& p) {
            return nlohmann::ordered_json{{"images_per_s", p.ips},
                                          {"wall_ms", p.wall_ms},
                                          {"device_busy_ms", p.device_ms},
                                          {"cpu_stages_ms", p.cpu_ms},
                                          {"device_cpu_overlap_ms", p.device_cpu_ms},
                                          {"device_io_overlap_ms", p.device_io_ms}};
          };
          nlohmann::ordered_json j;
          j["images"] = files.size();
          j["hardware_threads"] = hw;
          for (const auto& r : runs)
            j["runs"].push_back({{"device", r.device},
                                 {"backend", r.backend},
                                 {"stage_ms", r.sequential.stage_ms},
                                 {"sequential_ips", r.sequential.ips},
                                 {"pipelined_ips", r.pipelined.ips},
                                 {"sequential", pass_json(r.sequential)},
                                 {"pipelined", pass_json(r.pipelined)},
                                 {"pipelined_equals_sequential", r.identical},
                                 {"lines", r.lines}});
          std::ofstream(a->json) << j.dump(1) << "\n";
        }
        if (!a->chart.empty()) bar_chart(a->chart, runs);
        return 0;
      };
    }};

}  // namespace
}  // namespace dlsd::cli
