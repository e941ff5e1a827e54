// --memory-limit: the memory the network stage may plan for (DetectorOptions::memory_limit).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>

namespace dlsd::cli {

// Bytes of "512M", "2G", "1.5GiB", "300MB", "800000000" (units are powers of 1024; a bare
// number is bytes). Throws Error(Usage) naming the flag on anything else.
uint64_t parse_memory_size(const std::string& text);

// Adds --memory-limit to `app`, writing bytes into `bytes` (0 = the backend's default).
void add_memory_limit(CLI::App& app, uint64_t& bytes);

}  // namespace dlsd::cli
