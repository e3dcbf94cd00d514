// Private: line numbers of the values in a JSON text, keyed by JSON pointer ("/frames/1/time"),
// so that recording.json diagnostics can say `recording.json:42: error: ...`. nlohmann::json
// keeps no positions; this scanner runs on text that nlohmann already parsed successfully.
#pragma once

#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

namespace pliant::calibration::internal {

class JsonLines {
 public:
  /// `text` must be valid JSON (parse it with nlohmann first).
  explicit JsonLines(std::string_view text);
  /// Line (1-based) where the value at `pointer` starts; for a missing member, the line of the
  /// closest enclosing value that exists.
  int Line(std::string pointer) const;

  /// Pointer of the first scalar value whose text is exactly `literal` ("" if none).
  std::string PointerOfLiteral(const std::string& literal) const;
  /// "/frames/1/time" -> "frames[1].time" (all-digit tokens are array indices, as in v1).
  static std::string Dotted(const std::string& pointer);

  /// 1-based line of byte offset `byte` in `text`.
  static int LineOfByte(std::string_view text, std::size_t byte);

 private:
  void Value(const std::string& pointer);
  void SkipSpace();
  std::string String();

  std::string_view text_;
  std::size_t pos_ = 0;
  int line_ = 1;
  std::unordered_map<std::string, int> lines_;
  std::vector<std::pair<std::string, std::string>> literals_;  // (text, pointer), in text order
};

}  // namespace pliant::calibration::internal
