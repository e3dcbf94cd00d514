#include "recording_json_lines.h"

namespace pliant::calibration::internal {

JsonLines::JsonLines(std::string_view text) : text_(text) {
  SkipSpace();
  if (pos_ < text_.size()) Value("");
}

int JsonLines::LineOfByte(std::string_view text, std::size_t byte) {
  int line = 1;
  for (std::size_t i = 0; i < byte && i < text.size(); ++i) line += text[i] == '\n';
  return line;
}

int JsonLines::Line(std::string pointer) const {
  while (true) {
    auto it = lines_.find(pointer);
    if (it != lines_.end()) return it->second;
    if (pointer.empty()) return 1;
    pointer.erase(pointer.rfind('/'));
  }
}

void JsonLines::SkipSpace() {
  while (pos_ < text_.size() &&
         (text_[pos_] == ' ' || text_[pos_] == '\t' || text_[pos_] == '\n' || text_[pos_] == '\r')) {
    line_ += text_[pos_] == '\n';
    ++pos_;
  }
}

std::string JsonLines::String() {
  // At the opening quote. Keys are used as pointer tokens; escapes are kept verbatim except the
  // JSON-pointer escapes of '~' and '/', which recording keys never need.
  std::string out;
  ++pos_;
  while (pos_ < text_.size() && text_[pos_] != '"') {
    if (text_[pos_] == '\\' && pos_ + 1 < text_.size()) out += text_[pos_++];
    out += text_[pos_++];
  }
  ++pos_;
  return out;
}

void JsonLines::Value(const std::string& pointer) {
  lines_[pointer] = line_;
  if (pos_ >= text_.size()) return;
  const char c = text_[pos_];
  if (c == '{') {
    ++pos_;
    SkipSpace();
    if (pos_ < text_.size() && text_[pos_] == '}') {
      ++pos_;
      return;
    }
    while (pos_ < text_.size()) {
      SkipSpace();
      const std::string key = String();
      SkipSpace();
      ++pos_;  // ':'
      SkipSpace();
      Value(pointer + "/" + key);
      SkipSpace();
      if (pos_ < text_.size() && text_[pos_++] == '}') return;
    }
  } else if (c == '[') {
    ++pos_;
    SkipSpace();
    if (pos_ < text_.size() && text_[pos_] == ']') {
      ++pos_;
      return;
    }
    for (int i = 0; pos_ < text_.size(); ++i) {
      SkipSpace();
      Value(pointer + "/" + std::to_string(i));
      SkipSpace();
      if (pos_ < text_.size() && text_[pos_++] == ']') return;
    }
  } else if (c == '"') {
    String();
  } else {
    const std::size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != ',' && text_[pos_] != '}' && text_[pos_] != ']' &&
           text_[pos_] != ' ' && text_[pos_] != '\n' && text_[pos_] != '\r' && text_[pos_] != '\t')
      ++pos_;
    literals_.emplace_back(std::string(text_.substr(start, pos_ - start)), pointer);
  }
}

std::string JsonLines::PointerOfLiteral(const std::string& literal) const {
  for (const auto& [text, pointer] : literals_)
    if (text == literal) return pointer;
  return "";
}

std::string JsonLines::Dotted(const std::string& pointer) {
  std::string out;
  std::size_t i = 1;
  while (i <= pointer.size() && !pointer.empty()) {
    std::size_t end = pointer.find('/', i);
    if (end == std::string::npos) end = pointer.size();
    const std::string token = pointer.substr(i, end - i);
    const bool index = !token.empty() && token.find_first_not_of("0123456789") == std::string::npos;
    out += index ? "[" + token + "]" : (out.empty() ? "" : ".") + token;
    i = end + 1;
  }
  return out.empty() ? "(root)" : out;
}

}  // namespace pliant::calibration::internal
