// Gmsh MSH 2.2 and 4.1 reader, ASCII and binary. Format reference: Gmsh manual, section
// "MSH file format" (4.1) and "Legacy formats" (2.2).
#include <cmath>
#include <cstdint>
#include <string>
#include <unordered_map>

#include "mesh_io_internal.h"
#include "pliant/fem/mesh_io.h"

namespace pliant::fem {
namespace {

using core::SourceLocation;
using core::StrCat;
using internal::Cursor;
using internal::ElementOrigin;

struct ElementType {
  int nodes;  // 0: unknown type
  int dim;
  const char* name;
};

// Gmsh element types 1..31 (the ones a mesher writes).
ElementType TypeInfo(long type) {
  switch (type) {
    case 1:
      return {2, 1, "2-node line"};
    case 2:
      return {3, 2, "3-node triangle"};
    case 3:
      return {4, 2, "4-node quadrangle"};
    case 4:
      return {4, 3, "4-node tetrahedron"};
    case 5:
      return {8, 3, "8-node hexahedron"};
    case 6:
      return {6, 3, "6-node prism"};
    case 7:
      return {5, 3, "5-node pyramid"};
    case 8:
      return {3, 1, "3-node line"};
    case 9:
      return {6, 2, "6-node triangle"};
    case 10:
      return {9, 2, "9-node quadrangle"};
    case 11:
      return {10, 3, "10-node tetrahedron"};
    case 12:
      return {27, 3, "27-node hexahedron"};
    case 13:
      return {18, 3, "18-node prism"};
    case 14:
      return {14, 3, "14-node pyramid"};
    case 15:
      return {1, 0, "1-node point"};
    case 16:
      return {8, 2, "8-node quadrangle"};
    case 17:
      return {20, 3, "20-node hexahedron"};
    case 18:
      return {15, 3, "15-node prism"};
    case 19:
      return {13, 3, "13-node pyramid"};
    case 20:
      return {9, 2, "9-node triangle"};
    case 21:
      return {10, 2, "10-node triangle"};
    case 22:
      return {12, 2, "12-node triangle"};
    case 23:
      return {15, 2, "15-node triangle"};
    case 24:
      return {15, 2, "15-node triangle"};
    case 25:
      return {21, 2, "21-node triangle"};
    case 26:
      return {4, 1, "4-node line"};
    case 27:
      return {5, 1, "5-node line"};
    case 28:
      return {6, 1, "6-node line"};
    case 29:
      return {20, 3, "20-node tetrahedron"};
    case 30:
      return {35, 3, "35-node tetrahedron"};
    case 31:
      return {56, 3, "56-node tetrahedron"};
    default:
      return {0, -1, "unknown"};
  }
}

// Reads numbers from an ASCII or a binary Gmsh file through one interface, so that the 4.1
// sections share their code between the two encodings.
class GmshReader {
 public:
  GmshReader(Cursor* cursor, bool binary) : c_(*cursor), binary_(binary) {}

  bool binary() const { return binary_; }
  Cursor& cursor() { return c_; }
  // Line of the last number read (for messages about it).
  SourceLocation Last() const { return c_.At(last_line_); }

  long Int(std::string_view what) {  // int32 in binary files
    if (binary_) {
      last_line_ = c_.line();
      return c_.Binary<std::int32_t>(what);
    }
    return internal::ParseInt(Token(what), Last(), what);
  }
  long Size(std::string_view what) {  // size_t (data-size 8) in binary MSH 4.1
    if (binary_) {
      last_line_ = c_.line();
      const std::uint64_t v = c_.Binary<std::uint64_t>(what);
      PLIANT_CHECK_INPUT(v < (std::uint64_t{1} << 62), Last(), what, " = ", v, " is not valid");
      return static_cast<long>(v);
    }
    return internal::ParseInt(Token(what), Last(), what);
  }
  double Real(std::string_view what) {
    if (binary_) {
      last_line_ = c_.line();
      const double v = c_.Binary<double>(what);
      PLIANT_CHECK_INPUT(std::isfinite(v), Last(), what, " is not finite");
      return v;
    }
    return internal::ParseDouble(Token(what), Last(), what);
  }
  // ASCII count on its own (also used in binary MSH 2.2, whose counts are text).
  long TextInt(std::string_view what) { return internal::ParseInt(Token(what), Last(), what); }
  // A count that must not be negative, read with `read` (TextInt or Size).
  long Count(long (GmshReader::*read)(std::string_view), std::string_view what,
             std::string_view name) {
    const long n = (this->*read)(what);
    PLIANT_CHECK_INPUT(n >= 0, Last(), name, " = ", n, " must not be negative");
    return n;
  }

  // True when the next token of an ASCII file starts a section marker ('$...'). In a binary file
  // there is no such test: running out of data gives a "truncated" error instead.
  bool AtMarker() {
    if (binary_) return false;
    Cursor copy = c_;
    return copy.NextToken(&marker_line_).starts_with('$');
  }
  // Where the marker found by the last AtMarker() is.
  SourceLocation MarkerAt() const { return c_.At(marker_line_); }

  // True when an ASCII file has another token on `line` (used to check element line lengths).
  bool MoreOnLine(int line) {
    Cursor copy = c_;
    int at = 0;
    return !copy.NextToken(&at).empty() && at == line;
  }

  // Expects `$End<section>` next; otherwise "more data than declared".
  void ExpectEnd(std::string_view section, const std::string& declared) {
    int line = 0;
    const std::string_view token = c_.NextToken(&line);
    const std::string end = StrCat("$End", section);
    PLIANT_CHECK_INPUT(!token.empty(), c_.At(line), "section $", section, " is not closed by ", end,
                       " (the file ends)");
    PLIANT_CHECK_INPUT(token == end, c_.At(line), "expected ", end, " after ", declared, ", got '",
                       token.substr(0, 40),
                       "': the count in the section header is wrong"
                       " or the section is not closed");
  }

 private:
  std::string_view Token(std::string_view what) {
    const std::string_view t = c_.NextToken(&last_line_);
    PLIANT_CHECK_INPUT(!t.empty(), Last(), "the file ends where ", what, " was expected");
    return t;
  }
  Cursor& c_;
  bool binary_;
  int last_line_ = 0;
  int marker_line_ = 0;
};

struct Parsed {
  TetMesh mesh;
  std::unordered_map<long, int> tag_to_index;
  std::vector<ElementOrigin> tet_origins;
  bool have_nodes = false;
  bool have_elements = false;
  int skipped = 0;
};

void AddNode(Parsed& p, long tag, const Vec3& x, const SourceLocation& where) {
  const auto [it, inserted] = p.tag_to_index.emplace(tag, static_cast<int>(p.mesh.points.size()));
  PLIANT_CHECK_INPUT(inserted, where, "node tag ", tag, " is defined twice in $Nodes");
  p.mesh.points.push_back(x);
  p.mesh.node_tags.push_back(tag);
}

// One element: checks its type and its node tags and stores it when it is a tetrahedron or a
// triangle. `nodes` are the file's node tags.
void AddElement(Parsed& p, long id, long type, const long* nodes, int num_nodes,
                const SourceLocation& where) {
  const ElementType info = TypeInfo(type);
  PLIANT_CHECK_INPUT(info.nodes > 0, where, "element ", id, " has unknown element type ", type);
  if (info.dim <= 1) {
    ++p.skipped;
    return;
  }
  PLIANT_CHECK_INPUT(type == 4 || type == 2, where, "element ", id, " is a ", info.name, " (type ",
                     type,
                     "): only linear tetrahedra (type 4) and triangles (type 2) "
                     "are supported; mesh with Mesh.ElementOrder = 1 and tetrahedra only");
  PLIANT_ASSERT(num_nodes == info.nodes);
  int index[4];
  for (int k = 0; k < num_nodes; ++k) {
    const auto it = p.tag_to_index.find(nodes[k]);
    PLIANT_CHECK_INPUT(it != p.tag_to_index.end(), where, "element ", id, " refers to node tag ",
                       nodes[k], ", which is not in $Nodes");
    index[k] = it->second;
  }
  if (type == 4) {
    p.mesh.tetrahedra.push_back({index[0], index[1], index[2], index[3]});
    p.tet_origins.push_back({id, where.line});
  } else {
    p.mesh.triangles.push_back({index[0], index[1], index[2]});
  }
}

long CheckedCount(long n, const SourceLocation& where, std::string_view what) {
  PLIANT_CHECK_INPUT(n >= 0, where, what, " = ", n, " must not be negative");
  return n;
}

// ---- MSH 2.2 ----

void ReadNodes22(GmshReader& r, Parsed& p) {
  const long n = r.Count(&GmshReader::TextInt, "the node count of $Nodes", "node count");
  const std::string declared = StrCat("the ", n, " nodes declared by $Nodes");
  internal::CheckCountFits(n, r.binary() ? 28 : 8, r.cursor(), r.Last(), "node count");
  if (r.binary()) r.cursor().Bytes(1, "the end of the node count line");  // its '\n'
  p.mesh.points.reserve(n);
  for (long i = 0; i < n; ++i) {
    PLIANT_CHECK_INPUT(!r.AtMarker(), r.MarkerAt(), "$Nodes declares ", n,
                       " nodes but the section ends after ", i);
    const long tag = r.Int("a node tag");
    const SourceLocation where = r.Last();
    const std::string name = StrCat(" of node ", tag);
    const double x = r.Real(StrCat("the x coordinate", name));
    const double y = r.Real(StrCat("the y coordinate", name));
    const double z = r.Real(StrCat("the z coordinate", name));
    AddNode(p, tag, Vec3(x, y, z), where);
  }
  r.ExpectEnd("Nodes", declared);
}

void ReadElements22(GmshReader& r, Parsed& p) {
  const long n = r.Count(&GmshReader::TextInt, "the element count of $Elements", "element count");
  const std::string declared = StrCat("the ", n, " elements declared by $Elements");
  std::vector<long> nodes;
  if (!r.binary()) {
    for (long i = 0; i < n; ++i) {
      PLIANT_CHECK_INPUT(!r.AtMarker(), r.MarkerAt(), "$Elements declares ", n,
                         " elements but the section ends after ", i);
      const long id = r.Int("an element tag");
      const SourceLocation where = r.Last();
      const long type = r.Int(StrCat("the type of element ", id));
      const ElementType info = TypeInfo(type);
      PLIANT_CHECK_INPUT(info.nodes > 0, where, "element ", id, " has unknown element type ", type);
      const long ntags = r.Int(StrCat("the number of tags of element ", id));
      PLIANT_CHECK_INPUT(ntags >= 0 && ntags < 100, where, "element ", id, " has ", ntags, " tags");
      for (long k = 0; k < ntags; ++k) r.Int(StrCat("tag ", k + 1, " of element ", id));
      nodes.resize(info.nodes);
      for (int k = 0; k < info.nodes; ++k) {
        PLIANT_CHECK_INPUT(r.MoreOnLine(where.line), where, "element ", id, " (", info.name,
                           ") lists ", k, " nodes, expected ", info.nodes);
        nodes[k] = r.Int(StrCat("node ", k + 1, " of element ", id));
      }
      PLIANT_CHECK_INPUT(!r.MoreOnLine(where.line), where, "element ", id, " (", info.name,
                         ") lists more than ", info.nodes, " nodes");
      AddElement(p, id, type, nodes.data(), info.nodes, where);
    }
  } else {
    r.cursor().Bytes(1, "the end of the element count line");
    long read = 0;
    while (read < n) {
      const long type = r.Int("an element-type header");
      const SourceLocation where = r.Last();
      const long follow = r.Int("the element count of a header");
      const long ntags = r.Int("the number of tags of a header");
      const ElementType info = TypeInfo(type);
      PLIANT_CHECK_INPUT(info.nodes > 0, where, "binary element header has unknown element type ",
                         type);
      PLIANT_CHECK_INPUT(follow > 0 && follow <= n - read && ntags >= 0 && ntags < 100, where,
                         "bad binary element header: ", follow, " elements with ", ntags,
                         " tags, with ", n - read, " of the declared ", n, " elements left");
      nodes.resize(info.nodes);
      for (long e = 0; e < follow; ++e) {
        const long id = r.Int("an element tag");
        const SourceLocation at = r.Last();
        for (long k = 0; k < ntags; ++k) r.Int("an element tag value");
        for (int k = 0; k < info.nodes; ++k) nodes[k] = r.Int("an element node");
        AddElement(p, id, type, nodes.data(), info.nodes, at);
      }
      read += follow;
    }
  }
  r.ExpectEnd("Elements", declared);
}

// ---- MSH 4.1 ----

void ReadNodes41(GmshReader& r, Parsed& p) {
  const long blocks =
      r.Count(&GmshReader::Size, "the entity block count of $Nodes", "entity block count");
  const SourceLocation header = r.Last();
  const long n = r.Count(&GmshReader::Size, "the node count of $Nodes", "node count");
  internal::CheckCountFits(n, r.binary() ? 32 : 8, r.cursor(), header, "node count");
  r.Size("the minimum node tag");
  r.Size("the maximum node tag");
  p.mesh.points.reserve(n);
  long total = 0;
  std::vector<long> tags;
  for (long b = 0; b < blocks; ++b) {
    PLIANT_CHECK_INPUT(!r.AtMarker(), r.MarkerAt(), "$Nodes declares ", blocks,
                       " entity blocks but the section ends after ", b);
    const long dim = r.Int("the entity dimension of a node block");
    const SourceLocation where = r.Last();
    r.Int("the entity tag of a node block");
    const long parametric = r.Int("the parametric flag of a node block");
    const long count =
        CheckedCount(r.Size("the node count of a node block"), where, "node block count");
    PLIANT_CHECK_INPUT(dim >= 0 && dim <= 3 && (parametric == 0 || parametric == 1), where,
                       "bad node block header: entity dimension ", dim, ", parametric ",
                       parametric);
    PLIANT_CHECK_INPUT(total + count <= n, where, "$Nodes declares ", n,
                       " nodes but its blocks hold more");
    tags.resize(count);
    for (long i = 0; i < count; ++i) {
      PLIANT_CHECK_INPUT(!r.AtMarker(), r.MarkerAt(), "node block declares ", count,
                         " nodes but the section ends after ", i, " tags");
      tags[i] = r.Size("a node tag");
    }
    for (long i = 0; i < count; ++i) {
      PLIANT_CHECK_INPUT(!r.AtMarker(), r.MarkerAt(), "node block declares ", count,
                         " nodes but the section ends after ", i, " coordinates");
      const std::string name = StrCat(" of node ", tags[i]);
      const double x = r.Real(StrCat("the x coordinate", name));
      const SourceLocation at = r.Last();
      const double y = r.Real(StrCat("the y coordinate", name));
      const double z = r.Real(StrCat("the z coordinate", name));
      for (long k = 0; k < (parametric ? dim : 0); ++k) r.Real("a parametric coordinate");
      AddNode(p, tags[i], Vec3(x, y, z), at);
    }
    total += count;
  }
  PLIANT_CHECK_INPUT(total == n, header, "$Nodes declares ", n, " nodes but its ", blocks,
                     " blocks hold ", total);
  r.ExpectEnd("Nodes", StrCat("the ", blocks, " node blocks declared by $Nodes"));
}

void ReadElements41(GmshReader& r, Parsed& p) {
  const long blocks =
      r.Count(&GmshReader::Size, "the entity block count of $Elements", "entity block count");
  const SourceLocation header = r.Last();
  const long n = r.Count(&GmshReader::Size, "the element count of $Elements", "element count");
  r.Size("the minimum element tag");
  r.Size("the maximum element tag");
  long total = 0;
  std::vector<long> nodes;
  for (long b = 0; b < blocks; ++b) {
    PLIANT_CHECK_INPUT(!r.AtMarker(), r.MarkerAt(), "$Elements declares ", blocks,
                       " entity blocks but the section ends after ", b);
    r.Int("the entity dimension of an element block");
    const SourceLocation where = r.Last();
    r.Int("the entity tag of an element block");
    const long type = r.Int("the element type of an element block");
    const long count =
        CheckedCount(r.Size("the element count of an element block"), where, "element block count");
    const ElementType info = TypeInfo(type);
    PLIANT_CHECK_INPUT(info.nodes > 0, where, "element block has unknown element type ", type);
    PLIANT_CHECK_INPUT(total + count <= n, where, "$Elements declares ", n,
                       " elements but its blocks hold more");
    nodes.resize(info.nodes);
    for (long e = 0; e < count; ++e) {
      PLIANT_CHECK_INPUT(!r.AtMarker(), r.MarkerAt(), "element block declares ", count,
                         " elements but the section ends after ", e);
      const long id = r.Size("an element tag");
      const SourceLocation at = r.Last();
      for (int k = 0; k < info.nodes; ++k) {
        if (!r.binary()) {
          PLIANT_CHECK_INPUT(r.MoreOnLine(at.line), at, "element ", id, " (", info.name, ") lists ",
                             k, " nodes, expected ", info.nodes);
        }
        nodes[k] = r.Size(StrCat("node ", k + 1, " of element ", id));
      }
      AddElement(p, id, type, nodes.data(), info.nodes, at);
    }
    total += count;
  }
  PLIANT_CHECK_INPUT(total == n, header, "$Elements declares ", n, " elements but its ", blocks,
                     " blocks hold ", total);
  r.ExpectEnd("Elements", StrCat("the ", blocks, " element blocks declared by $Elements"));
}

// Skips an unread section up to its end marker.
void SkipSection(Cursor& c, std::string_view name, int start_line, bool binary) {
  const std::string end = StrCat("$End", name);
  // In binary files ($Entities, $Periodic, ...) the payload has no text structure: the marker is
  // looked for at the start of a line; those payloads are small and do not hold it in practice.
  (void)binary;
  std::string_view line;
  while (c.NextLine(&line)) {
    if (line == end) return;
  }
  throw core::InputError(c.At(start_line), StrCat("section $", name, " is not closed by ", end));
}

}  // namespace

TetMesh ParseGmshMesh(std::string_view contents, const std::string& source_name,
                      const MeshLoadOptions& options, MeshLoadReport* report) {
  Cursor c(contents, source_name);
  std::string_view line;
  int ln = 1;
  const bool any = c.NextNonBlankLine(&line, &ln);
  PLIANT_CHECK_INPUT(any, c.At(1), "empty file: expected a Gmsh mesh starting with $MeshFormat");
  PLIANT_CHECK_INPUT(line == "$MeshFormat", c.At(ln),
                     "expected $MeshFormat as the first line of a Gmsh file, got '",
                     line.substr(0, 40), "'");
  PLIANT_CHECK_INPUT(c.NextLine(&line, &ln), c.At(ln), "the file ends inside $MeshFormat");
  const std::vector<std::string_view> fmt = internal::Tokens(line);
  PLIANT_CHECK_INPUT(fmt.size() == 3, c.At(ln),
                     "expected 'version file-type data-size' in $MeshFormat, got '", line, "'");
  const std::string version(fmt[0]);
  const int major = version == "2" || version == "2.0" || version == "2.1" || version == "2.2"
                        ? 2
                        : (version == "4.1" ? 4 : 0);
  PLIANT_CHECK_INPUT(major != 0, c.At(ln), "unsupported MSH version ", version,
                     " (supported: 2.2 and 4.1; re-save with gmsh -save -format msh41)");
  const long file_type = internal::ParseInt(fmt[1], c.At(ln), "the MSH file-type");
  PLIANT_CHECK_INPUT(file_type == 0 || file_type == 1, c.At(ln), "MSH file-type ", file_type,
                     " must be 0 (ASCII) or 1 (binary)");
  const long data_size = internal::ParseInt(fmt[2], c.At(ln), "the MSH data-size");
  PLIANT_CHECK_INPUT(data_size == 8, c.At(ln), "MSH data-size ", data_size,
                     " is not supported (only 8)");
  const bool binary = file_type == 1;
  if (binary) {
    const int one_line = c.line();
    const std::int32_t one = c.Binary<std::int32_t>("the binary endianness check");
    PLIANT_CHECK_INPUT(one == 1, c.At(one_line),
                       one == 0x01000000 ? "big-endian binary MSH files are not supported"
                                         : "bad endianness check in a binary MSH file");
  }
  {
    const std::string_view end = c.NextToken(&ln);
    PLIANT_CHECK_INPUT(end == "$EndMeshFormat", c.At(ln), "expected $EndMeshFormat, got '",
                       end.substr(0, 40), "'");
  }
  if (report != nullptr) {
    report->format = StrCat("msh ", major == 2 ? "2.2" : "4.1", binary ? " binary" : " ascii");
  }

  Parsed p;
  GmshReader reader(&c, binary);
  int nodes_line = 0;
  while (true) {
    const std::string_view marker = c.NextToken(&ln);
    if (marker.empty()) break;
    PLIANT_CHECK_INPUT(marker.starts_with('$'), c.At(ln),
                       "expected a section marker such as $Nodes, got '", marker.substr(0, 40),
                       "'");
    const std::string_view name = marker.substr(1);
    if (name == "Nodes") {
      PLIANT_CHECK_INPUT(!p.have_nodes, c.At(ln), "second $Nodes section (first at line ",
                         nodes_line, ")");
      nodes_line = ln;
      if (major == 2) {
        ReadNodes22(reader, p);
      } else {
        if (binary) c.Bytes(1, "the end of the $Nodes line");
        ReadNodes41(reader, p);
      }
      p.have_nodes = true;
    } else if (name == "Elements") {
      PLIANT_CHECK_INPUT(p.have_nodes, c.At(ln), "$Elements comes before $Nodes");
      PLIANT_CHECK_INPUT(!p.have_elements, c.At(ln), "second $Elements section");
      if (major == 2) {
        ReadElements22(reader, p);
      } else {
        if (binary) c.Bytes(1, "the end of the $Elements line");
        ReadElements41(reader, p);
      }
      p.have_elements = true;
    } else {
      PLIANT_CHECK_INPUT(!name.starts_with("End"), c.At(ln), "unexpected ", marker,
                         " without a matching section start");
      SkipSection(c, name, ln, binary);
    }
  }
  PLIANT_CHECK_INPUT(p.have_nodes, c.At(0), "no $Nodes section in the file");
  PLIANT_CHECK_INPUT(p.have_elements, c.At(0), "no $Elements section in the file");
  if (report != nullptr) report->skipped_elements = p.skipped;
  internal::FinishTetMesh(source_name, options, p.tet_origins, "element", &p.mesh, report);
  return std::move(p.mesh);
}

TetMesh LoadGmshMesh(const std::filesystem::path& file, const MeshLoadOptions& options,
                     MeshLoadReport* report) {
  const std::string bytes = internal::ReadFileBytes(file);
  return ParseGmshMesh(bytes, file.string(), options, report);
}

}  // namespace pliant::fem
