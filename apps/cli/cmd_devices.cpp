// deeplsd devices [--device SEL]: lists every Vulkan device with its type, driver, memory,
// subgroup size and limits, and says which one would be chosen (and when that is a CPU
// implementation such as lavapipe/llvmpipe). Exit 3 when no device exists or SEL matches none.
#include <iostream>

#include "command.hpp"
#include "dlsd/runtime/device.hpp"

namespace dlsd::cli {
namespace {

const Register reg{
    "devices", "List the Vulkan devices and the one that would be used", [](CLI::App& app) -> Runner {
      auto selector = std::make_shared<std::string>();
      app.add_option("--device", *selector,
                     "Device to choose: an index, or a case-insensitive name substring "
                     "(default: discrete GPU > integrated > virtual > CPU)");
      return [selector]() -> int {
        const auto devices = rt::list_devices();
        std::cout << devices.size() << " Vulkan device" << (devices.size() == 1 ? "" : "s") << ":\n";
        for (const auto& d : devices) std::cout << rt::describe(d);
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
