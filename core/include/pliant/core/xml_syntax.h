// Messages for XML text that does not parse. tinyxml2 gives an error name and a line only (an
// unclosed root element is "XML_ERROR_PARSING" at line 1, no column); a small scan of the text
// for its open and close tags adds the element left open and the line and column of each tag.
#pragma once

#include <string>
#include <string_view>

#include "pliant/core/error.h"

namespace pliant::core {

/// The error for `text`, read from `file`, which tinyxml2 refused: `error_name`, `error_line` and
/// `error_str` are its XMLDocument::ErrorName(), ErrorLineNum() and ErrorStr(). The message
/// starts "XML syntax error: ", says what is wrong in words (for an element left open, where it
/// was opened; for a mismatched close tag, both tags), and ends with tinyxml2's own text.
InputError XmlSyntaxError(const std::string& file, std::string_view text,
                          std::string_view error_name, int error_line, std::string_view error_str);

/// Throws the XML syntax error for a close tag that closes no open element, which tinyxml2
/// accepts after the root element (`<Node/>\n</Node>`). For text tinyxml2 parsed.
void CheckCloseTags(const std::string& file, std::string_view text);

}  // namespace pliant::core
