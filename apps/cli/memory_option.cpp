#include "memory_option.hpp"

#include <cctype>
#include <cmath>

#include "dlsd/error.hpp"

namespace dlsd::cli {

uint64_t parse_memory_size(const std::string& text) {
  auto bad = [&]() -> uint64_t {
    fail(ErrorKind::Usage,
         "--memory-limit: '" + text + "' is not a size (e.g. 512M, 2G, 1.5GiB; 0 = default)");
  };
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    return bad();
  }
  std::string unit;
  for (std::size_t i = used; i < text.size(); ++i)
    unit += char(std::toupper(static_cast<unsigned char>(text[i])));
  double mult = 1;
  if (unit == "" || unit == "B")
    mult = 1;
  else if (unit == "K" || unit == "KB" || unit == "KIB")
    mult = 1024.0;
  else if (unit == "M" || unit == "MB" || unit == "MIB")
    mult = 1024.0 * 1024;
  else if (unit == "G" || unit == "GB" || unit == "GIB")
    mult = 1024.0 * 1024 * 1024;
  else
    return bad();
  const double bytes = v * mult;
  if (!std::isfinite(bytes) || bytes < 0 || bytes > 1e18) return bad();
  return uint64_t(bytes);
}

void add_memory_limit(CLI::App& app, uint64_t& bytes) {
  app.add_option_function<std::string>(
      "--memory-limit", [&bytes](const std::string& s) { bytes = parse_memory_size(s); },
      "memory for the network stage, e.g. 512M or 2G; larger images run as tiles with identical "
      "fields (default: the GPU's largest heap, or 1/32 of RAM within 128-512 MiB for the CPU engine)");
}

}  // namespace dlsd::cli
