// deeplsd tune [--device SEL] [--sizes WxH,...] [--precision P] [--weights F] [--cache DIR]:
// times every candidate 3x3 conv shader for each layer shape of the network at the given input
// sizes on the Vulkan device (GPU timestamps), keeps the fastest and writes the per-device tuning
// cache that later runs use (docs/vknet.md "Tuning"); prints the choices.
#include <iostream>
#include <sstream>

#include "command.hpp"
#include "dlsd/detector/detector.hpp"
#include "dlsd/error.hpp"
#include "dlsd/net/weights_io.hpp"
#include "dlsd/runtime/device.hpp"
#include "dlsd/vknet/backend.hpp"
#include "vulkan_options.hpp"

namespace dlsd::cli {
namespace {

std::vector<std::pair<int, int>> parse_sizes(const std::string& text) {
  std::vector<std::pair<int, int>> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    int w = 0, h = 0;
    char x = 0, extra = 0;
    std::istringstream is(item);
    if (!(is >> w >> x >> h) || x != 'x' || (is >> extra) || w < 8 || h < 8 || w > 16384 || h > 16384)
      fail(ErrorKind::Usage, "--sizes: '" + item + "' is not WxH with 8 <= W, H <= 16384");
    out.emplace_back(w, h);
  }
  if (out.empty()) fail(ErrorKind::Usage, "--sizes: no size given");
  return out;
}

const Register reg{
    "tune", "Time the conv shader variants on a Vulkan device and cache the fastest per layer shape",
    [](CLI::App& app) -> Runner {
      struct Args {
        std::string device, sizes = "512x512,640x480", precision = "auto", weights,
                            cache = tuning_cache_dir();
      };
      auto a = std::make_shared<Args>();
      app.add_option("--device", a->device,
                     "Vulkan device: an index or a name substring (default: the best)");
      app.add_option("--sizes", a->sizes, "network input sizes to tune for, WxH,...")->capture_default_str();
      add_precision_option(app, a->precision);
      app.add_option("--weights", a->weights, "model weights (.dlsd; its widths give the layer shapes)");
      app.add_option("--cache", a->cache, "tuning cache directory (default $XDG_CACHE_HOME/deeplsd-vk)")
          ->capture_default_str();
      return [a]() -> int {
        const auto sizes = parse_sizes(a->sizes);
        if (a->cache.empty())
          fail(ErrorKind::Usage, "--cache: no directory (HOME and XDG_CACHE_HOME are unset)");
        vknet::VulkanOptions o;
        o.device = a->device;
        o.verbose = true;
        o.tuning = vknet::Tuning::Retune;
        o.tuning_cache = a->cache;
        o.precision = a->precision == "fp16"   ? vknet::Precision::Fp16
                      : a->precision == "fp32" ? vknet::Precision::Fp32
                                               : vknet::Precision::Auto;
        const net::Weights w = net::load_weights(a->weights.empty() ? default_model_path() : a->weights);
        auto be = vknet::make_vulkan_backend(w, o);
        for (const auto& [wd, h] : sizes) {
          Image<float> img(wd, h);
          for (auto& v : img.vec()) v = 0.5f;
          be->forward(img.view());
          std::cerr << "deeplsd tune: " << wd << "x" << h << " done\n";
        }
        const auto devices = rt::list_devices();
        const rt::DeviceInfo& d = rt::select_device(devices, a->device);
        for (const auto& line : vknet::describe_tuning(a->cache, d)) std::cout << line << "\n";
        return 0;
      };
    }};

}  // namespace
}  // namespace dlsd::cli
