// The one exception type of the project. Every failure a user can cause or meet (bad file,
// bad parameter, missing device, failed Vulkan call) is reported as a dlsd::Error whose
// message says what failed; `kind` maps to the CLI's exit codes.
#pragma once

#include <stdexcept>
#include <string>

namespace dlsd {

enum class ErrorKind {
  Usage = 1,     // bad option or parameter value
  Input = 2,     // unreadable / invalid input file (image, weights, lines)
  Device = 3,    // Vulkan device missing or a Vulkan call failed
  Internal = 4,  // a bug: an invariant did not hold
};

class Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, const std::string& what) : std::runtime_error(what), kind_(kind) {}
  ErrorKind kind() const noexcept { return kind_; }
  int exit_code() const noexcept { return static_cast<int>(kind_); }

 private:
  ErrorKind kind_;
};

[[noreturn]] inline void fail(ErrorKind kind, const std::string& what) { throw Error(kind, what); }

}  // namespace dlsd
