// Where tests find their inputs.
#pragma once

#include <gtest/gtest.h>

#include <string>

namespace dlsd::test {

// Project source root (fixtures live in tests/fixtures/).
std::string source_dir();
// tests/fixtures/<rel>
std::string fixture(const std::string& rel);
// ../shared/data relative to the project root, or $DLSD_SHARED_DATA if set.
std::string shared_data();
bool has_shared_data();

}  // namespace dlsd::test

// Skips the current test when ../shared/data is absent (fresh clone without the data).
#define DLSD_REQUIRE_SHARED_DATA()                                                  \
  do {                                                                             \
    if (!::dlsd::test::has_shared_data()) GTEST_SKIP() << "../shared/data absent"; \
  } while (0)
