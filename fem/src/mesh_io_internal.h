// Shared by the mesh loaders: a cursor over a file's bytes that knows its line, number parsing
// with located errors, and the validation every loader ends with.
#pragma once

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "pliant/core/error.h"
#include "pliant/fem/mesh_io.h"

namespace pliant::fem::internal {

/// Reads a whole file; InputError naming the file when it cannot be opened.
std::string ReadFileBytes(const std::filesystem::path& file);

/// A cursor over the bytes of a file. Lines are counted as an editor counts them (every '\n'
/// consumed, in text or in binary data, advances the line).
class Cursor {
 public:
  Cursor(std::string_view data, std::string file) : data_(data), file_(std::move(file)) {}

  bool AtEnd() const { return pos_ >= data_.size(); }
  size_t remaining() const { return data_.size() - pos_; }
  int line() const { return line_; }
  size_t pos() const { return pos_; }
  const std::string& file() const { return file_; }
  core::SourceLocation Here() const { return {file_, line_}; }
  core::SourceLocation At(int line) const { return {file_, line}; }

  /// The next line without its '\n' / "\r\n" and with surrounding blanks trimmed; false at end.
  /// `line_of` receives the line number of the returned line.
  bool NextLine(std::string_view* out, int* line_of = nullptr);
  /// The next non-blank line; false at end.
  bool NextNonBlankLine(std::string_view* out, int* line_of = nullptr);

  /// Raw bytes (binary formats). InputError "truncated" when fewer remain.
  std::string_view Bytes(size_t n, std::string_view what);
  template <typename T>
  T Binary(std::string_view what) {
    T value;
    std::memcpy(&value, Bytes(sizeof(T), what).data(), sizeof(T));
    return value;
  }

  /// Next whitespace-separated token (any line); empty at end. `line_of` gets its line.
  std::string_view NextToken(int* line_of = nullptr);

 private:
  std::string_view data_;
  std::string file_;
  size_t pos_ = 0;
  int line_ = 1;
};

/// Splits a line into blank-separated tokens.
std::vector<std::string_view> Tokens(std::string_view line);

/// Parses the whole token as an integer / a finite double; InputError at `where` naming `what`
/// and quoting the token otherwise ("expected an integer for the node count, got 'x7'").
long ParseInt(std::string_view token, const core::SourceLocation& where, std::string_view what);
double ParseDouble(std::string_view token, const core::SourceLocation& where,
                   std::string_view what);

/// Refuses a declared count that the rest of the file cannot hold (`min_bytes` per item), so
/// that a corrupt count is an InputError rather than a huge allocation.
void CheckCountFits(long count, size_t min_bytes, const Cursor& cursor,
                    const core::SourceLocation& where, std::string_view what);

/// Where each tetrahedron / triangle came from, for error messages naming the element.
struct ElementOrigin {
  long id = 0;   ///< the file's element tag (Gmsh) or cell index (VTK)
  int line = 0;  ///< line in the file
};

/// Ends every loader: checks there is at least one tetrahedron, rejects (or with kFix re-orients)
/// inverted tetrahedra and rejects degenerate ones, orients boundary triangles outward, drops
/// unused nodes if asked. `element_word` is "element" (Gmsh) or "cell" (VTK) for the messages.
void FinishTetMesh(const std::string& file, const MeshLoadOptions& options,
                   const std::vector<ElementOrigin>& tet_origins, const char* element_word,
                   TetMesh* mesh, MeshLoadReport* report);

}  // namespace pliant::fem::internal
