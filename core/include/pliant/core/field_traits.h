// How each field type is named, parsed from an XML attribute string and written back.
//
// Supported: bool, int, double, std::string, enums declared with PLIANT_ENUM, Vec3,
// std::vector of double / int / std::string / Vec3, and std::vector<std::array<int, N>>
// (index tuples: edges N = 2, triangles N = 3, tetrahedra N = 4).
// Lists are whitespace- or comma-separated; a Vec3 is "x y z"; index tuples are flat lists
// whose length is a multiple of N.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

namespace pliant::core {

using Vec3 = Eigen::Vector3d;
/// Lists of index tuples (edges: 2, triangles: 3, tetrahedra: 4), comma-free for macros.
template <std::size_t N>
using IndexTuples = std::vector<std::array<int, N>>;

/// Splits on whitespace and commas; empty tokens are dropped.
std::vector<std::string_view> SplitTokens(std::string_view text);

/// Strict number parsing: the whole token must be a finite number. Returns an error text or "".
std::string ParseDouble(std::string_view token, double* out);
std::string ParseInt(std::string_view token, int* out);
std::string ParseBool(std::string_view token, bool* out);
/// Shortest text that parses back to the same double.
std::string FormatDouble(double value);

namespace detail {
std::vector<std::string> SplitEnumText(std::string_view text);
std::string JoinNames(const std::vector<std::string>& names);
}  // namespace detail

template <typename T, typename = void>
struct FieldTraits;

template <typename E>
struct FieldTraits<E, std::enable_if_t<std::is_enum_v<E>>> {
  // PliantEnumNames is found by argument-dependent lookup (declared by PLIANT_ENUM).
  static const std::vector<std::string>& Names() { return PliantEnumNames(E{}); }
  static std::string TypeName() { return "enum{" + detail::JoinNames(Names()) + "}"; }
  static std::string Parse(std::string_view text, E* out) {
    auto tokens = SplitTokens(text);
    if (tokens.size() == 1) {
      const auto& names = Names();
      for (std::size_t i = 0; i < names.size(); ++i) {
        if (tokens[0] == names[i]) {
          *out = static_cast<E>(i);
          return {};
        }
      }
    }
    return std::string("'") + std::string(text) + "' is not one of: " + detail::JoinNames(Names());
  }
  static std::string Format(const E& value) {
    return Names()[static_cast<std::size_t>(value)];
  }
  template <typename F>
  static void ForEachNumber(const E&, F&&) {}
};

template <>
struct FieldTraits<bool> {
  static std::string TypeName() { return "bool"; }
  static std::string Parse(std::string_view text, bool* out);
  static std::string Format(const bool& v) { return v ? "true" : "false"; }
  template <typename F>
  static void ForEachNumber(const bool&, F&&) {}
};

template <>
struct FieldTraits<int> {
  static std::string TypeName() { return "int"; }
  static std::string Parse(std::string_view text, int* out);
  static std::string Format(const int& v) { return std::to_string(v); }
  template <typename F>
  static void ForEachNumber(const int& v, F&& f) { f(static_cast<double>(v)); }
};

template <>
struct FieldTraits<double> {
  static std::string TypeName() { return "double"; }
  static std::string Parse(std::string_view text, double* out);
  static std::string Format(const double& v) { return FormatDouble(v); }
  template <typename F>
  static void ForEachNumber(const double& v, F&& f) { f(v); }
};

template <>
struct FieldTraits<std::string> {
  static std::string TypeName() { return "string"; }
  static std::string Parse(std::string_view text, std::string* out) {
    *out = std::string(text);
    return {};
  }
  static std::string Format(const std::string& v) { return v; }
  template <typename F>
  static void ForEachNumber(const std::string&, F&&) {}
};

template <>
struct FieldTraits<Vec3> {
  static std::string TypeName() { return "Vec3"; }
  static std::string Parse(std::string_view text, Vec3* out);
  static std::string Format(const Vec3& v);
  template <typename F>
  static void ForEachNumber(const Vec3& v, F&& f) {
    for (int i = 0; i < 3; ++i) f(v[i]);
  }
};

template <>
struct FieldTraits<std::vector<double>> {
  static std::string TypeName() { return "vector<double>"; }
  static std::string Parse(std::string_view text, std::vector<double>* out);
  static std::string Format(const std::vector<double>& v);
  template <typename F>
  static void ForEachNumber(const std::vector<double>& v, F&& f) {
    for (double x : v) f(x);
  }
};

template <>
struct FieldTraits<std::vector<int>> {
  static std::string TypeName() { return "vector<int>"; }
  static std::string Parse(std::string_view text, std::vector<int>* out);
  static std::string Format(const std::vector<int>& v);
  template <typename F>
  static void ForEachNumber(const std::vector<int>& v, F&& f) {
    for (int x : v) f(static_cast<double>(x));
  }
};

template <>
struct FieldTraits<std::vector<std::string>> {
  static std::string TypeName() { return "vector<string>"; }
  static std::string Parse(std::string_view text, std::vector<std::string>* out);
  static std::string Format(const std::vector<std::string>& v);
  template <typename F>
  static void ForEachNumber(const std::vector<std::string>&, F&&) {}
};

template <>
struct FieldTraits<std::vector<Vec3>> {
  static std::string TypeName() { return "vector<Vec3>"; }
  static std::string Parse(std::string_view text, std::vector<Vec3>* out);
  static std::string Format(const std::vector<Vec3>& v);
  template <typename F>
  static void ForEachNumber(const std::vector<Vec3>& v, F&& f) {
    for (const Vec3& p : v)
      for (int i = 0; i < 3; ++i) f(p[i]);
  }
};

/// Flat-list helpers shared by the index-tuple traits.
std::string ParseIntList(std::string_view text, std::vector<int>* out);

template <std::size_t N>
struct FieldTraits<std::vector<std::array<int, N>>> {
  static std::string TypeName() { return "vector<int[" + std::to_string(N) + "]>"; }
  static std::string Parse(std::string_view text, std::vector<std::array<int, N>>* out) {
    std::vector<int> flat;
    if (std::string error = ParseIntList(text, &flat); !error.empty()) return error;
    if (flat.size() % N != 0) {
      return std::to_string(flat.size()) + " indices is not a multiple of " + std::to_string(N);
    }
    out->resize(flat.size() / N);
    for (std::size_t i = 0; i < flat.size(); ++i) (*out)[i / N][i % N] = flat[i];
    return {};
  }
  static std::string Format(const std::vector<std::array<int, N>>& v) {
    std::string s;
    for (const auto& tuple : v)
      for (int x : tuple) {
        if (!s.empty()) s += ' ';
        s += std::to_string(x);
      }
    return s;
  }
  template <typename F>
  static void ForEachNumber(const std::vector<std::array<int, N>>& v, F&& f) {
    for (const auto& tuple : v)
      for (int x : tuple) f(static_cast<double>(x));
  }
};

}  // namespace pliant::core

/// Declares `enum class Name { a, b, c }` usable as a field type, parsed from its value names:
///   PLIANT_ENUM(FemMethod, small, large, polar, svd);
/// Use at namespace scope; values take their default numbering (no initialisers).
#define PLIANT_ENUM(Name, ...)                                                         \
  enum class Name { __VA_ARGS__ };                                                     \
  [[maybe_unused]] inline const std::vector<std::string>& PliantEnumNames(Name) {      \
    static const std::vector<std::string> names =                                      \
        ::pliant::core::detail::SplitEnumText(#__VA_ARGS__);                           \
    return names;                                                                      \
  }
