// dlsd/log.hpp: messages reach the installed callback, from several threads at once; an empty
// callback drops them; set_log_callback hands back the previous one.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

#include "dlsd/log.hpp"

namespace dlsd::test {
namespace {

TEST(Log, MessagesReachTheCallback) {
  std::vector<std::pair<LogLevel, std::string>> got;
  LogCallback before = set_log_callback([&](LogLevel l, const std::string& m) { got.emplace_back(l, m); });
  EXPECT_TRUE(log_enabled());
  log_message(LogLevel::Warning, "w");
  log_parts(LogLevel::Info, "step ", 12, " loss ", 0.5);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].first, LogLevel::Warning);
  EXPECT_EQ(got[0].second, "w");
  EXPECT_EQ(got[1].second, "step 12 loss 0.5");
  LogCallback mine = set_log_callback({});
  EXPECT_TRUE(bool(mine));
  EXPECT_FALSE(log_enabled());
  log_message(LogLevel::Info, "dropped");
  EXPECT_EQ(got.size(), 2u);
  set_log_callback(before);
}

TEST(Log, ConcurrentMessagesAreAllDelivered) {
  std::atomic<int> n{0};
  LogCallback before = set_log_callback([&](LogLevel, const std::string&) { ++n; });
  std::vector<std::thread> t;
  for (int i = 0; i < 4; ++i)
    t.emplace_back([] {
      for (int k = 0; k < 1000; ++k) log_message(LogLevel::Debug, "x");
    });
  for (auto& th : t) th.join();
  EXPECT_EQ(n.load(), 4000);
  set_log_callback(before);
}

}  // namespace
}  // namespace dlsd::test
