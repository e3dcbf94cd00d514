#include "pliant/core/xml_syntax.h"

#include <algorithm>
#include <cstdio>
#include <optional>
#include <vector>

namespace pliant::core {

namespace {

struct Place {
  int line = 1;
  int column = 1;
};

struct Tag {
  std::string name;
  Place at;
};

// What the scan of the tags found wrong first, if anything.
struct TagScan {
  std::optional<Place> control_byte;  // a byte that text has not (NUL, other control codes)
  unsigned char byte = 0;
  std::optional<Tag> mismatch_open, mismatch_close;  // </close> while <open> was the open one
  std::optional<Tag> stray_close;                    // </close> with nothing open
  std::vector<Tag> unclosed;                         // open at the end, outermost first
  Place end;                                         // the end of the text
};

bool IsNameChar(char c) {
  return c != '>' && c != '/' && c != ' ' && c != '\t' && c != '\n' && c != '\r' && c != '=';
}

// A scan of the text, tag by tag (comments, CDATA, declarations and quoted attribute values
// skipped), keeping the stack of open elements with their places.
TagScan ScanTags(std::string_view text) {
  TagScan scan;
  Place here;
  std::size_t i = 0;
  auto advance_to = [&](std::size_t to) {
    for (; i < to && i < text.size(); ++i) {
      if (text[i] == '\n') {
        ++here.line;
        here.column = 1;
      } else {
        ++here.column;
      }
    }
  };
  auto skip_past = [&](std::string_view terminator) {
    const std::size_t at = text.find(terminator, i);
    advance_to(at == std::string_view::npos ? text.size() : at + terminator.size());
  };
  auto read_name = [&](std::size_t from) {
    std::size_t to = from;
    while (to < text.size() && IsNameChar(text[to])) ++to;
    return std::string(text.substr(from, to - from));
  };
  for (std::size_t k = 0; k < text.size(); ++k) {
    const unsigned char c = static_cast<unsigned char>(text[k]);
    if (c < 0x20 && c != '\t' && c != '\n' && c != '\r') {
      advance_to(k);
      scan.control_byte = here;
      scan.byte = c;
      return scan;
    }
  }
  while (i < text.size()) {
    if (text[i] != '<') {
      advance_to(i + 1);
      continue;
    }
    const std::string_view rest = text.substr(i);
    const Place at = here;
    if (rest.starts_with("<!--")) {
      skip_past("-->");
    } else if (rest.starts_with("<![CDATA[")) {
      skip_past("]]>");
    } else if (rest.starts_with("<?")) {
      skip_past("?>");
    } else if (rest.starts_with("<!")) {
      skip_past(">");
    } else if (rest.starts_with("</")) {
      const Tag close{read_name(i + 2), at};
      skip_past(">");
      if (scan.unclosed.empty()) {
        scan.stray_close = close;
        break;
      }
      if (scan.unclosed.back().name != close.name) {
        scan.mismatch_open = scan.unclosed.back();
        scan.mismatch_close = close;
        break;
      }
      scan.unclosed.pop_back();
    } else {
      Tag open{read_name(i + 1), at};
      char quote = 0;
      std::size_t j = i + 1;
      for (; j < text.size(); ++j) {
        if (quote != 0) {
          if (text[j] == quote) quote = 0;
        } else if (text[j] == '"' || text[j] == '\'') {
          quote = text[j];
        } else if (text[j] == '>') {
          break;
        }
      }
      const bool self_closing = j < text.size() && text[j - 1] == '/';
      advance_to(j + 1);
      if (!self_closing) scan.unclosed.push_back(std::move(open));
    }
  }
  advance_to(text.size());
  scan.end = here;
  return scan;
}

std::string Where(const Place& p) { return StrCat("line ", p.line, ", column ", p.column); }

// tinyxml2's error names in words.
std::string InWords(std::string_view name) {
  if (name == "XML_ERROR_PARSING_ELEMENT") return "malformed element";
  if (name == "XML_ERROR_PARSING_ATTRIBUTE")
    return "malformed attribute (write name=\"value\" or name='value', each name once)";
  if (name == "XML_ERROR_PARSING_TEXT") return "malformed text";
  if (name == "XML_ERROR_PARSING_CDATA") return "unterminated CDATA section";
  if (name == "XML_ERROR_PARSING_COMMENT") return "unterminated comment (<!-- without -->)";
  if (name == "XML_ERROR_PARSING_DECLARATION") return "malformed declaration (<?...?>)";
  if (name == "XML_ERROR_PARSING_UNKNOWN") return "malformed <!...> section";
  if (name == "XML_ERROR_MISMATCHED_ELEMENT") return "a close tag does not match the open element";
  if (name == "XML_ERROR_ELEMENT_DEPTH_EXCEEDED") return "elements nested too deeply";
  return "malformed XML";
}

}  // namespace

void CheckCloseTags(const std::string& file, std::string_view text) {
  const TagScan scan = ScanTags(text);
  if (scan.stray_close) {
    throw InputError({file, scan.stray_close->at.line},
                     StrCat("XML syntax error: </", scan.stray_close->name, "> at ",
                            Where(scan.stray_close->at), " closes no open element"));
  }
}

InputError XmlSyntaxError(const std::string& file, std::string_view text,
                          std::string_view error_name, int error_line,
                          std::string_view error_str) {
  const std::string tinyxml = StrCat(" (tinyxml2: ", error_str, ")");
  const TagScan scan = ScanTags(text);
  if (scan.control_byte) {
    char hex[8];
    std::snprintf(hex, sizeof hex, "0x%02x", scan.byte);
    return InputError({file, scan.control_byte->line},
                      StrCat("XML syntax error: control byte ", hex, " at ",
                             Where(*scan.control_byte),
                             ": this is not a text file (is it the XML file you meant?)",
                             tinyxml));
  }
  if (error_name == "XML_ERROR_EMPTY_DOCUMENT") {
    return InputError({file, 1}, StrCat("XML syntax error: the file has no element (empty or "
                                        "only blanks and comments)",
                                        tinyxml));
  }
  const bool structural = error_name == "XML_ERROR_MISMATCHED_ELEMENT" ||
                          error_name == "XML_ERROR_PARSING" ||
                          error_name == "XML_ERROR_PARSING_ELEMENT";
  if (structural && scan.mismatch_open) {
    return InputError({file, scan.mismatch_open->at.line},
                      StrCat("XML syntax error: <", scan.mismatch_open->name, "> opened at ",
                             Where(scan.mismatch_open->at), " is closed by </",
                             scan.mismatch_close->name, "> at ", Where(scan.mismatch_close->at),
                             tinyxml));
  }
  if (structural && scan.stray_close) {
    return InputError({file, scan.stray_close->at.line},
                      StrCat("XML syntax error: </", scan.stray_close->name, "> at ",
                             Where(scan.stray_close->at), " closes no open element", tinyxml));
  }
  if (structural && !scan.unclosed.empty()) {
    const Tag& inner = scan.unclosed.back();
    std::string outer;
    for (std::size_t k = scan.unclosed.size() - 1; k-- > 0;) {
      outer += StrCat(outer.empty() ? " (nor is <" : ", <", scan.unclosed[k].name, "> opened at ",
                      Where(scan.unclosed[k].at));
    }
    if (!outer.empty()) outer += ")";
    return InputError({file, inner.at.line},
                      StrCat("XML syntax error: <", inner.name, "> opened at ", Where(inner.at),
                             " is never closed", outer, ": the file ends at line ",
                             scan.end.line, " (close it with </", inner.name,
                             "> or write it <", inner.name, " .../>)", tinyxml));
  }
  return InputError({file, std::max(1, error_line)},
                    StrCat("XML syntax error: ", InWords(error_name), tinyxml));
}

}  // namespace pliant::core
