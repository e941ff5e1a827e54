// Options of the Vulkan backend shared by the commands that run the network: --precision, and
// the tuning cache directory (user-facing location: $XDG_CACHE_HOME/deeplsd-vk, else
// ~/.cache/deeplsd-vk; docs/vknet.md "Tuning").
#pragma once

#include <CLI/CLI.hpp>
#include <string>

namespace dlsd::cli {

// Adds --precision auto|fp32|fp16 writing into `precision`.
void add_precision_option(CLI::App& app, std::string& precision);
// $XDG_CACHE_HOME/deeplsd-vk, or $HOME/.cache/deeplsd-vk; "" when neither is set (no cache).
std::string tuning_cache_dir();

}  // namespace dlsd::cli
