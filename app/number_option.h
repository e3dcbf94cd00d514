// Numeric command-line options. Every number flag of `pliant` is declared with AddNumberOption,
// which checks the text before CLI11 converts it, so that a bad value gets a message naming the
// flag and the value (`--steps: error: 'abc' is not a whole number`, `--dt: error: '0' must be
// > 0`: an InputError thrown out of CLI::App::parse, exit code 2) instead of CLI11's (a range
// printed with numeric_limits' 300 digits). The text is also rewritten in plain decimal, so that
// CLI11 never reads "010" as octal.
#pragma once

#include <CLI/CLI.hpp>
#include <charconv>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>

#include "pliant/core/error.h"

namespace pliant::app {

/// The values a numeric option accepts: an interval, each end open, closed or absent.
struct NumberRange {
  std::optional<double> min;
  std::optional<double> max;
  bool min_open = false;
  bool max_open = false;
};
inline NumberRange AtLeast(double min) { return {.min = min}; }
inline NumberRange Above(double min) { return {.min = min, .min_open = true}; }
/// [min, max], or [min, max) with `max_open`.
inline NumberRange Between(double min, double max, bool max_open = false) {
  return {.min = min, .max = max, .max_open = max_open};
}

/// The name of the validator AddNumberOption attaches (AssertNumberOptionsChecked looks for it).
inline constexpr const char* kNumberValidatorName = "pliant-number";

namespace internal {

/// "'-1' must be >= 0" when `value` is outside `range`, else "".
std::string RangeViolation(const std::string& text, double value, const NumberRange& range);
/// ">= 0", "> 0", "in [0, 1)", "" (no bounds): shown in --help.
std::string Describe(const NumberRange& range);

/// The name a message gives the option: its first long name ("--output" of "-o,--output").
std::string OptionName(const std::string& names);

/// Checks `text` as a T (a whole number for integer types, a finite number for floating ones)
/// within `range`; on success rewrites it in canonical decimal and returns "".
template <typename T>
std::string CheckNumber(std::string& text, const NumberRange& range) {
  std::string_view digits = text;
  if (digits.size() > 1 && digits.front() == '+') digits.remove_prefix(1);
  T value{};
  const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  const bool whole_text = end == digits.data() + digits.size();
  if constexpr (std::is_integral_v<T>) {
    if (error == std::errc::result_out_of_range && whole_text)
      return "'" + text + "' is out of range (" + std::to_string(std::numeric_limits<T>::min()) +
             " to " + std::to_string(std::numeric_limits<T>::max()) + ")";
    if (error != std::errc() || !whole_text) {
      // A negative number for an unsigned type: say so through the range.
      if (std::is_unsigned_v<T> && digits.starts_with('-')) {
        long long negative = 0;
        const auto [e2, r2] =
            std::from_chars(digits.data(), digits.data() + digits.size(), negative);
        if (r2 == std::errc() && e2 == digits.data() + digits.size())
          return "'" + text + "' must be >= 0";
      }
      return "'" + text + "' is not a whole number";
    }
    if (std::string v = RangeViolation(text, static_cast<double>(value), range); !v.empty())
      return v;
    text = std::to_string(value);
  } else {
    if (error == std::errc::result_out_of_range && whole_text)
      return "'" + text + "' is out of range";
    if (error != std::errc() || !whole_text || std::isnan(value))
      return "'" + text + "' is not a number";
    if (!std::isfinite(value)) return "'" + text + "' is not a finite number";
    if (std::string v = RangeViolation(text, static_cast<double>(value), range); !v.empty())
      return v;
    char buffer[64];
    const auto [p, e] = std::to_chars(buffer, buffer + sizeof buffer, value);
    text.assign(buffer, p);
  }
  return "";
}

}  // namespace internal

/// Adds the option `name` (e.g. "--steps" or "--output,-o") to `cmd`, stored in `value` (an
/// integer or floating-point variable), accepting only numbers of that type within `range`.
template <typename T>
CLI::Option* AddNumberOption(CLI::App* cmd, const std::string& name, T& value,
                             const std::string& help, const NumberRange& range = {}) {
  static_assert(std::is_arithmetic_v<T> && !std::is_same_v<T, bool>,
                "AddNumberOption takes an integer or floating-point variable");
  CLI::Option* option = cmd->add_option(name, value, help);
  option->transform(CLI::Validator(
      [range, flag = internal::OptionName(name)](std::string& text) {
        const std::string error = internal::CheckNumber<T>(text, range);
        if (!error.empty()) throw core::InputError({flag}, error);
        return error;
      },
      internal::Describe(range), kNumberValidatorName));
  return option;
}

/// Aborts (a bug, not bad input) naming the option if a numeric option of `app` or of any of its
/// subcommands was declared without AddNumberOption.
void AssertNumberOptionsChecked(CLI::App& app);

}  // namespace pliant::app
