// Shared fixture of the runtime tests: a Context with the validation layers on (when
// installed) whose messages fail the test.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "dlsd/runtime/runtime.hpp"

namespace dlsd::test {

// Validation is on unless DLSD_VK_VALIDATION=0 (the sanitizer builds set it: the layer is
// unloaded at vkDestroyInstance, so LeakSanitizer cannot attribute its allocations to it).
inline bool validation_wanted() {
  const char* v = std::getenv("DLSD_VK_VALIDATION");
  return !(v && std::strcmp(v, "0") == 0);
}

inline rt::ContextOptions validated_options(const std::shared_ptr<rt::ValidationLog>& log, bool sync = true) {
  rt::ContextOptions o;
  o.validation = validation_wanted();
  o.sync_validation = sync;
  o.validation_log = log;
  return o;
}

inline std::string joined(const rt::ValidationLog& log) {
  std::string s;
  for (const auto& m : log.messages()) s += m + "\n";
  return s;
}

class VkTest : public ::testing::Test {
 protected:
  void TearDown() override { EXPECT_TRUE(log->empty()) << joined(*log); }

  std::shared_ptr<rt::ValidationLog> log = std::make_shared<rt::ValidationLog>();
  rt::Context ctx{validated_options(log)};
};

}  // namespace dlsd::test
