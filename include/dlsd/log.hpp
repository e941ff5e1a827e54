// Messages of the library (progress, notes, warnings) go to one process-wide callback instead of
// std::cerr, so that an application decides where they land: the deeplsd CLI prints them to
// stderr as "deeplsd: ..." lines, the Python module prints them to stderr too (docs/python.md),
// a program that installs nothing sees nothing. Errors are never logged: they are thrown as
// dlsd::Error.
#pragma once

#include <functional>
#include <sstream>
#include <string>

namespace dlsd {

enum class LogLevel { Debug = 0, Info = 1, Warning = 2 };

// Called with each message (one line, no trailing newline). It may be called from any thread
// that runs library code, concurrently: make it thread-safe.
using LogCallback = std::function<void(LogLevel level, const std::string& message)>;

// Installs `callback` (an empty one: messages are dropped, the default) and returns the previous.
LogCallback set_log_callback(LogCallback callback);

// Sends one message to the installed callback, if any.
void log_message(LogLevel level, const std::string& message);

// Whether a callback is installed (to skip building a message nobody reads).
bool log_enabled();

// log_message of the parts streamed one after the other (e.g. "step ", 12, " loss ", 0.3).
template <class... Parts>
void log_parts(LogLevel level, const Parts&... parts) {
  if (!log_enabled()) return;
  std::ostringstream o;
  (o << ... << parts);
  log_message(level, o.str());
}

}  // namespace dlsd
