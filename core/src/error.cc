#include "pliant/core/error.h"

#include <cstdio>
#include <cstdlib>

namespace pliant::core {

std::string SourceLocation::ToString() const {
  if (file.empty()) return {};
  return line > 0 ? StrCat(file, ":", line) : file;
}

std::string FormatDiagnostic(const SourceLocation& location, const std::string& message,
                             const char* severity) {
  const std::string where = location.ToString();
  return where.empty() ? StrCat(severity, ": ", message)
                       : StrCat(where, ": ", severity, ": ", message);
}

InputError::InputError(SourceLocation location, std::string message)
    : std::runtime_error(FormatDiagnostic(location, message)),
      location_(std::move(location)),
      message_(std::move(message)) {}

void AssertionFailed(const char* condition, const char* file, int line,
                     const std::string& message) {
  std::fprintf(stderr, "%s:%d: internal error: assertion '%s' failed%s%s\n", file, line,
               condition, message.empty() ? "" : ": ", message.c_str());
  std::abort();
}

}  // namespace pliant::core
