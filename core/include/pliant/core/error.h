// Diagnostics: user-input errors that carry where they came from, and internal assertions.
//
// Bad user input (a scene, a mesh, a recording, a flag) throws `InputError`, whose message has
// the form `file:line: error: what` (the compiler convention editors understand). Internal
// invariants use PLIANT_ASSERT, which aborts: those are bugs, not user errors.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace pliant::core {

/// Where a piece of user input came from. `line` is 1-based; 0 means "no line" (e.g. a flag).
struct SourceLocation {
  std::string file;
  int line = 0;

  bool empty() const { return file.empty(); }
  /// "file:line" or "file" or "" for an unknown location.
  std::string ToString() const;
};

/// Thrown for bad user input. `what()` is the full `file:line: error: message` text;
/// `message()` is the bare message, `location()` where it came from.
class InputError : public std::runtime_error {
 public:
  InputError(SourceLocation location, std::string message);

  const SourceLocation& location() const { return location_; }
  const std::string& message() const { return message_; }

 private:
  SourceLocation location_;
  std::string message_;
};

/// Formats `file:line: error: message` (or `error: message` without a location).
std::string FormatDiagnostic(const SourceLocation& location, const std::string& message,
                             const char* severity = "error");

/// Concatenates its arguments with operator<< into a string.
template <typename... Args>
std::string StrCat(Args&&... args) {
  std::ostringstream out;
  (out << ... << std::forward<Args>(args));
  return out.str();
}

[[noreturn]] void AssertionFailed(const char* condition, const char* file, int line,
                                  const std::string& message);

}  // namespace pliant::core

/// Throws pliant::core::InputError at `location` unless `condition` holds. The remaining
/// arguments are streamed into the message: PLIANT_CHECK_INPUT(nu < 0.5, loc, "nu = ", nu, ...).
#define PLIANT_CHECK_INPUT(condition, location, ...)                                  \
  do {                                                                                \
    if (!(condition)) {                                                               \
      throw ::pliant::core::InputError((location), ::pliant::core::StrCat(__VA_ARGS__)); \
    }                                                                                 \
  } while (0)

/// Aborts with a message when an internal invariant is broken (a bug, not bad input).
#define PLIANT_ASSERT(condition, ...)                                                    \
  do {                                                                                   \
    if (!(condition)) {                                                                  \
      ::pliant::core::AssertionFailed(#condition, __FILE__, __LINE__,                    \
                                      ::pliant::core::StrCat("" __VA_OPT__(, ) __VA_ARGS__)); \
    }                                                                                    \
  } while (0)
