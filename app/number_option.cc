#include "number_option.h"

#include "pliant/core/error.h"
#include "pliant/core/field_traits.h"

namespace pliant::app {

namespace internal {

namespace {
std::string Bound(const char* op, double x) { return std::string(op) + core::FormatDouble(x); }
}  // namespace

std::string OptionName(const std::string& names) {
  std::string first;
  std::size_t start = 0;
  while (start <= names.size()) {
    std::size_t end = names.find(',', start);
    if (end == std::string::npos) end = names.size();
    const std::string one = names.substr(start, end - start);
    if (one.starts_with("--")) return one;
    if (first.empty()) first = one;
    start = end + 1;
  }
  return first;
}

std::string Describe(const NumberRange& r) {
  if (r.min && r.max) {
    return std::string("in ") + (r.min_open ? "(" : "[") + core::FormatDouble(*r.min) + ", " +
           core::FormatDouble(*r.max) + (r.max_open ? ")" : "]");
  }
  if (r.min) return Bound(r.min_open ? "> " : ">= ", *r.min);
  if (r.max) return Bound(r.max_open ? "< " : "<= ", *r.max);
  return "";
}

std::string RangeViolation(const std::string& text, double value, const NumberRange& r) {
  const bool low = r.min && (r.min_open ? !(value > *r.min) : !(value >= *r.min));
  const bool high = r.max && (r.max_open ? !(value < *r.max) : !(value <= *r.max));
  if (!low && !high) return "";
  return "'" + text + "' must be " + Describe(r);
}

}  // namespace internal

void AssertNumberOptionsChecked(CLI::App& app) {
  for (CLI::Option* option : app.get_options()) {
    const std::string type = option->get_type_name();
    if (!type.starts_with("INT") && !type.starts_with("UINT") && !type.starts_with("FLOAT"))
      continue;
    bool checked = true;
    try {
      option->get_validator(kNumberValidatorName);
    } catch (const CLI::OptionNotFound&) {
      checked = false;
    }
    PLIANT_ASSERT(checked, "numeric option ", option->get_name(), " of ", app.get_name(),
                  " is not declared with AddNumberOption");
  }
  for (CLI::App* sub : app.get_subcommands({})) AssertNumberOptionsChecked(*sub);
}

}  // namespace pliant::app
