// deeplsd devices [--device SEL] [--verbose]: lists every Vulkan device with its type, driver,
// memory, subgroup size and limits, and says which one would be chosen (and when that is a CPU
// implementation such as lavapipe/llvmpipe); --verbose adds each device's default precision and
// tuned conv shaders (the tuning cache, `deeplsd tune`). Exit 3 when no device exists or SEL
// matches none.
#include <iostream>

#include "command.hpp"
#include "dlsd/runtime/device.hpp"
#include "vulkan_options.hpp"
#ifdef DLSD_CLI_HAVE_VKNET
#include "dlsd/vknet/backend.hpp"
#endif

namespace dlsd::cli {
namespace {

const Register reg{
    "devices", "List the Vulkan devices and the one that would be used", [](CLI::App& app) -> Runner {
      auto selector = std::make_shared<std::string>();
      auto verbose = std::make_shared<bool>(false);
      auto cache = std::make_shared<std::string>(tuning_cache_dir());
      app.add_option("--device", *selector,
                     "Device to choose: an index, or a case-insensitive name substring "
                     "(default: discrete GPU > integrated > virtual > CPU)");
      app.add_flag("-v,--verbose", *verbose, "also print the default precision and the tuned conv shaders");
      app.add_option("--cache", *cache, "tuning cache directory (default $XDG_CACHE_HOME/deeplsd-vk)")
          ->capture_default_str();
      return [selector, verbose, cache]() -> int {
        const auto devices = rt::list_devices();
        std::cout << devices.size() << " Vulkan device" << (devices.size() == 1 ? "" : "s") << ":\n";
        for (const auto& d : devices) {
          std::cout << rt::describe(d);
#ifdef DLSD_CLI_HAVE_VKNET
          if (*verbose) {
            std::cout << "    precision (default): "
                      << vknet::precision_name(vknet::resolve_precision(vknet::Precision::Auto, d))
                      << ", tuning: " << (d.is_cpu() ? "built-in kernels unless tuned" : "on first run")
                      << "\n";
            for (const auto& line : vknet::describe_tuning(*cache, d))
              std::cout << "    tuning " << line << "\n";
          }
#endif
        }
        const rt::DeviceInfo& chosen = rt::select_device(devices, *selector);
        std::cout << "chosen: [" << chosen.index << "] " << chosen.name
                  << (selector->empty() ? " (default order)" : " (--device " + *selector + ")") << "\n";
        if (chosen.is_cpu())
          std::cout << "note: this is a CPU implementation of Vulkan ("
                    << (chosen.driver_name.empty() ? chosen.name : chosen.driver_name)
                    << "): it works everywhere but is much slower than a GPU"
                    << (selector->empty() ? "; no GPU was found" : "") << "\n";
        return 0;
      };
    }};

}  // namespace
}  // namespace dlsd::cli
