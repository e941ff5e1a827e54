#include "support/test_paths.hpp"

#include <cstdlib>
#include <filesystem>

namespace dlsd::test {

std::string source_dir() { return DLSD_SOURCE_DIR; }
std::string fixture(const std::string& rel) { return source_dir() + "/tests/fixtures/" + rel; }
std::string shared_data() {
  if (const char* p = std::getenv("DLSD_SHARED_DATA")) return p;
  return DLSD_SHARED_DATA_DIR;
}
bool has_shared_data() { return std::filesystem::is_directory(shared_data() + "/samples"); }

}  // namespace dlsd::test
