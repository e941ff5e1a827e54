#include "dlsd/log.hpp"

#include <memory>
#include <mutex>
#include <utility>

namespace dlsd {
namespace {

// The callback is copied out under the lock and called outside it, so that a callback may log
// or replace itself without deadlocking.
std::mutex& sink_mutex() {
  static std::mutex m;
  return m;
}
std::shared_ptr<const LogCallback>& sink() {
  static std::shared_ptr<const LogCallback> s;
  return s;
}

}  // namespace

LogCallback set_log_callback(LogCallback callback) {
  std::shared_ptr<const LogCallback> next =
      callback ? std::make_shared<const LogCallback>(std::move(callback)) : nullptr;
  std::lock_guard lock(sink_mutex());
  std::shared_ptr<const LogCallback> prev = std::exchange(sink(), std::move(next));
  return prev ? *prev : LogCallback{};
}

void log_message(LogLevel level, const std::string& message) {
  std::shared_ptr<const LogCallback> s;
  {
    std::lock_guard lock(sink_mutex());
    s = sink();
  }
  if (s) (*s)(level, message);
}

bool log_enabled() {
  std::lock_guard lock(sink_mutex());
  return sink() != nullptr;
}

}  // namespace dlsd
