#include "pliant/core/field_traits.h"

#include <charconv>
#include <cmath>
#include <cstdio>

namespace pliant::core {

std::vector<std::string_view> SplitTokens(std::string_view text) {
  std::vector<std::string_view> tokens;
  std::size_t i = 0;
  auto is_sep = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == ','; };
  while (i < text.size()) {
    while (i < text.size() && is_sep(text[i])) ++i;
    std::size_t j = i;
    while (j < text.size() && !is_sep(text[j])) ++j;
    if (j > i) tokens.push_back(text.substr(i, j - i));
    i = j;
  }
  return tokens;
}

std::string ParseDouble(std::string_view token, double* out) {
  const char* begin = token.data();
  const char* end = begin + token.size();
  if (!token.empty() && *begin == '+') ++begin;  // from_chars refuses a leading '+'
  double value = 0.0;
  auto [ptr, ec] = std::from_chars(begin, end, value);
  if (ec == std::errc::result_out_of_range) {
    return "'" + std::string(token) + "' is out of the range of a double";
  }
  if (ec != std::errc() || ptr != end || begin == end) {
    return "cannot parse '" + std::string(token) + "' as a number";
  }
  if (!std::isfinite(value)) return "'" + std::string(token) + "' is not a finite number";
  *out = value;
  return {};
}

std::string ParseInt(std::string_view token, int* out) {
  const char* begin = token.data();
  const char* end = begin + token.size();
  if (!token.empty() && *begin == '+') ++begin;
  int value = 0;
  auto [ptr, ec] = std::from_chars(begin, end, value);
  if (ec == std::errc::result_out_of_range) {
    return "'" + std::string(token) + "' is out of the range of an int";
  }
  if (ec != std::errc() || ptr != end || begin == end) {
    return "cannot parse '" + std::string(token) + "' as an integer";
  }
  *out = value;
  return {};
}

std::string ParseBool(std::string_view token, bool* out) {
  if (token == "true" || token == "1") {
    *out = true;
  } else if (token == "false" || token == "0") {
    *out = false;
  } else {
    return "cannot parse '" + std::string(token) + "' as a bool (true, false, 1 or 0)";
  }
  return {};
}

std::string FormatDouble(double value) {
  char buffer[64];
  auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, ptr);
}

namespace {
std::string ExpectOne(std::string_view text, std::vector<std::string_view>* tokens) {
  *tokens = SplitTokens(text);
  if (tokens->size() != 1) {
    return "expected one value, got " + std::to_string(tokens->size()) + " in '" +
           std::string(text) + "'";
  }
  return {};
}
}  // namespace

std::string FieldTraits<bool>::Parse(std::string_view text, bool* out) {
  std::vector<std::string_view> t;
  if (auto e = ExpectOne(text, &t); !e.empty()) return e;
  return ParseBool(t[0], out);
}

std::string FieldTraits<int>::Parse(std::string_view text, int* out) {
  std::vector<std::string_view> t;
  if (auto e = ExpectOne(text, &t); !e.empty()) return e;
  return ParseInt(t[0], out);
}

std::string FieldTraits<double>::Parse(std::string_view text, double* out) {
  std::vector<std::string_view> t;
  if (auto e = ExpectOne(text, &t); !e.empty()) return e;
  return ParseDouble(t[0], out);
}

std::string FieldTraits<Vec3>::Parse(std::string_view text, Vec3* out) {
  auto tokens = SplitTokens(text);
  if (tokens.size() != 3) {
    return "expected 3 numbers (x y z), got " + std::to_string(tokens.size());
  }
  for (int i = 0; i < 3; ++i) {
    if (auto e = ParseDouble(tokens[i], &(*out)[i]); !e.empty()) return e;
  }
  return {};
}

std::string FieldTraits<Vec3>::Format(const Vec3& v) {
  return FormatDouble(v[0]) + " " + FormatDouble(v[1]) + " " + FormatDouble(v[2]);
}

std::string FieldTraits<std::vector<double>>::Parse(std::string_view text,
                                                    std::vector<double>* out) {
  auto tokens = SplitTokens(text);
  out->assign(tokens.size(), 0.0);
  for (std::size_t i = 0; i < tokens.size(); ++i) {
    if (auto e = ParseDouble(tokens[i], &(*out)[i]); !e.empty()) {
      return "value " + std::to_string(i) + ": " + e;
    }
  }
  return {};
}

std::string FieldTraits<std::vector<double>>::Format(const std::vector<double>& v) {
  std::string s;
  for (double x : v) {
    if (!s.empty()) s += ' ';
    s += FormatDouble(x);
  }
  return s;
}

std::string ParseIntList(std::string_view text, std::vector<int>* out) {
  auto tokens = SplitTokens(text);
  out->assign(tokens.size(), 0);
  for (std::size_t i = 0; i < tokens.size(); ++i) {
    if (auto e = ParseInt(tokens[i], &(*out)[i]); !e.empty()) {
      return "value " + std::to_string(i) + ": " + e;
    }
  }
  return {};
}

std::string FieldTraits<std::vector<int>>::Parse(std::string_view text, std::vector<int>* out) {
  return ParseIntList(text, out);
}

std::string FieldTraits<std::vector<int>>::Format(const std::vector<int>& v) {
  std::string s;
  for (int x : v) {
    if (!s.empty()) s += ' ';
    s += std::to_string(x);
  }
  return s;
}

std::string FieldTraits<std::vector<std::string>>::Parse(std::string_view text,
                                                         std::vector<std::string>* out) {
  out->clear();
  for (auto t : SplitTokens(text)) out->emplace_back(t);
  return {};
}

std::string FieldTraits<std::vector<std::string>>::Format(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) {
    if (!s.empty()) s += ' ';
    s += x;
  }
  return s;
}

std::string FieldTraits<std::vector<Vec3>>::Parse(std::string_view text,
                                                  std::vector<Vec3>* out) {
  auto tokens = SplitTokens(text);
  if (tokens.size() % 3 != 0) {
    return std::to_string(tokens.size()) + " numbers is not a multiple of 3 (x y z per point)";
  }
  out->assign(tokens.size() / 3, Vec3::Zero());
  for (std::size_t i = 0; i < tokens.size(); ++i) {
    if (auto e = ParseDouble(tokens[i], &(*out)[i / 3][static_cast<int>(i % 3)]); !e.empty()) {
      return "point " + std::to_string(i / 3) + ": " + e;
    }
  }
  return {};
}

std::string FieldTraits<std::vector<Vec3>>::Format(const std::vector<Vec3>& v) {
  std::string s;
  for (const Vec3& p : v) {
    if (!s.empty()) s += ' ';
    s += FieldTraits<Vec3>::Format(p);
  }
  return s;
}

namespace detail {

std::vector<std::string> SplitEnumText(std::string_view text) {
  std::vector<std::string> names;
  for (auto t : SplitTokens(text)) names.emplace_back(t);
  return names;
}

std::string JoinNames(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) {
    if (!s.empty()) s += ", ";
    s += n;
  }
  return s;
}

}  // namespace detail
}  // namespace pliant::core
