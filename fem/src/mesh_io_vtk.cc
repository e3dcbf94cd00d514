// VTK legacy unstructured-grid reader (ASCII). Reference: "VTK File Formats", legacy section,
// including the 5.1 OFFSETS / CONNECTIVITY layout of CELLS.
#include <string>
#include <vector>

#include "mesh_io_internal.h"
#include "pliant/fem/mesh_io.h"

namespace pliant::fem {
namespace {

using core::SourceLocation;
using core::StrCat;
using internal::Cursor;

const char* VtkCellName(long type) {
  switch (type) {
    case 1:
      return "vertex";
    case 2:
      return "poly-vertex";
    case 3:
      return "line";
    case 4:
      return "poly-line";
    case 5:
      return "triangle";
    case 6:
      return "triangle strip";
    case 7:
      return "polygon";
    case 8:
      return "pixel";
    case 9:
      return "quad";
    case 10:
      return "tetrahedron";
    case 11:
      return "voxel";
    case 12:
      return "hexahedron";
    case 13:
      return "wedge";
    case 14:
      return "pyramid";
    case 21:
      return "quadratic edge";
    case 22:
      return "quadratic triangle";
    case 23:
      return "quadratic quad";
    case 24:
      return "quadratic tetrahedron";
    case 25:
      return "quadratic hexahedron";
    default:
      return "unknown";
  }
}

class VtkReader {
 public:
  explicit VtkReader(Cursor* c) : c_(*c) {}

  std::string_view Word(std::string_view what, int* line = nullptr) {
    int at = 0;
    const std::string_view t = c_.NextToken(&at);
    last_ = at;
    if (line != nullptr) *line = at;
    PLIANT_CHECK_INPUT(!t.empty(), c_.At(at), "the file ends where ", what, " was expected");
    return t;
  }
  long Int(std::string_view what) { return internal::ParseInt(Word(what), Last(), what); }
  long Count(std::string_view what) {
    const long n = Int(what);
    PLIANT_CHECK_INPUT(n >= 0, Last(), what, " = ", n, " must not be negative");
    return n;
  }
  double Real(std::string_view what) { return internal::ParseDouble(Word(what), Last(), what); }
  SourceLocation Last() const { return c_.At(last_); }
  Cursor& cursor() { return c_; }

 private:
  Cursor& c_;
  int last_ = 0;
};

struct RawCell {
  std::vector<long> points;
  int line = 0;
};

}  // namespace

TetMesh ParseVtkMesh(std::string_view contents, const std::string& source_name,
                     const MeshLoadOptions& options, MeshLoadReport* report) {
  Cursor c(contents, source_name);
  std::string_view line;
  int ln = 1;
  constexpr std::string_view kMagic = "# vtk DataFile Version";
  PLIANT_CHECK_INPUT(c.NextLine(&line, &ln) && line.starts_with(kMagic), c.At(1),
                     "expected '# vtk DataFile Version x.y' as the first line of a VTK file");
  std::string version(internal::Tokens(line.substr(kMagic.size())).empty()
                          ? std::string_view()
                          : internal::Tokens(line.substr(kMagic.size()))[0]);
  const bool known = version == "1.0" || version == "2.0" || version == "3.0" || version == "4.0" ||
                     version == "4.1" || version == "4.2" || version == "5.1";
  PLIANT_CHECK_INPUT(known, c.At(ln), "unsupported VTK file version '", version,
                     "' (supported: 1.0 to 4.2 and 5.1)");
  const bool v5 = version == "5.1";
  PLIANT_CHECK_INPUT(c.NextLine(&line, &ln), c.At(c.line()), "the file ends before the title line");
  PLIANT_CHECK_INPUT(c.NextLine(&line, &ln), c.At(c.line()), "the file ends before ASCII/BINARY");
  PLIANT_CHECK_INPUT(line != "BINARY", c.At(ln),
                     "binary legacy VTK is not supported: save the file as ASCII");
  PLIANT_CHECK_INPUT(line == "ASCII", c.At(ln), "expected ASCII on line 3, got '",
                     line.substr(0, 40), "'");
  if (report != nullptr) report->format = StrCat("vtk ", version, " ascii");

  VtkReader r(&c);
  {
    const std::string_view kw = r.Word("DATASET");
    PLIANT_CHECK_INPUT(kw == "DATASET", r.Last(), "expected DATASET, got '", kw.substr(0, 40), "'");
    const std::string_view kind = r.Word("the dataset type");
    PLIANT_CHECK_INPUT(kind == "UNSTRUCTURED_GRID", r.Last(),
                       "only DATASET UNSTRUCTURED_GRID is supported, got ", kind);
  }

  TetMesh mesh;
  std::vector<RawCell> cells;
  std::vector<long> types;
  int types_line = 0;
  bool have_points = false, have_cells = false, have_types = false;
  while (true) {
    int kw_line = 0;
    const std::string_view kw = c.NextToken(&kw_line);
    if (kw.empty() || kw == "POINT_DATA" || kw == "CELL_DATA") break;  // attributes: ignored
    const SourceLocation at = c.At(kw_line);
    if (kw == "POINTS") {
      PLIANT_CHECK_INPUT(!have_points, at, "second POINTS section");
      const long n = r.Count("the point count");
      const std::string_view type = r.Word("the point data type");
      PLIANT_CHECK_INPUT(type == "float" || type == "double" || type == "int" || type == "long" ||
                             type == "short" || type == "vtktypeint64" || type == "unsigned_int" ||
                             type == "unsigned_long",
                         r.Last(), "unknown POINTS data type '", type, "'");
      internal::CheckCountFits(n, 6, c, r.Last(), "the point count");
      mesh.points.resize(n);
      for (long i = 0; i < n; ++i) {
        for (int k = 0; k < 3; ++k) {
          const std::string_view tok = r.Word(StrCat("coordinate ", k, " of point ", i));
          PLIANT_CHECK_INPUT(!(tok[0] >= 'A' && tok[0] <= 'Z'), r.Last(), "POINTS declares ", n,
                             " points but ", tok.substr(0, 20), " follows after ", i);
          mesh.points[i][k] = internal::ParseDouble(
              tok, r.Last(), StrCat("coordinate ", "xyz"[k], " of point ", i));
        }
      }
      have_points = true;
    } else if (kw == "METADATA") {
      // Skip the METADATA block, which ends at the first blank line.
      std::string_view l;
      c.NextLine(&l);
      while (c.NextLine(&l) && !l.empty()) {
      }
    } else if (kw == "FIELD") {
      r.Word("the field name");
      const long arrays = r.Count("the field array count");
      for (long a = 0; a < arrays; ++a) {
        r.Word("a field array name");
        const long comps = r.Count("the field component count");
        const long tuples = r.Count("the field tuple count");
        r.Word("the field data type");
        for (long k = 0; k < comps * tuples; ++k) r.Word("a field value");
      }
    } else if (kw == "CELLS") {
      PLIANT_CHECK_INPUT(!have_cells, at, "second CELLS section");
      if (v5) {
        const long noff = r.Count("the offset count");
        const long nconn = r.Count("the connectivity size");
        PLIANT_CHECK_INPUT(noff >= 1, at, "CELLS offset count ", noff, " must be >= 1");
        internal::CheckCountFits(noff, 2, c, at, "the offset count");
        std::string_view w = r.Word("OFFSETS");
        PLIANT_CHECK_INPUT(w == "OFFSETS", r.Last(), "expected OFFSETS, got '", w, "'");
        r.Word("the offsets data type");
        std::vector<long> offsets(noff);
        for (long i = 0; i < noff; ++i) offsets[i] = r.Int("a cell offset");
        PLIANT_CHECK_INPUT(offsets.front() == 0 && offsets.back() == nconn, r.Last(),
                           "OFFSETS must start at 0 and end at the connectivity size ", nconn,
                           ", got ", offsets.front(), " and ", offsets.back());
        w = r.Word("CONNECTIVITY");
        PLIANT_CHECK_INPUT(w == "CONNECTIVITY", r.Last(), "expected CONNECTIVITY, got '", w, "'");
        r.Word("the connectivity data type");
        cells.resize(noff - 1);
        for (long i = 0; i + 1 < noff; ++i) {
          PLIANT_CHECK_INPUT(offsets[i + 1] >= offsets[i], at, "OFFSETS decrease at cell ", i);
          for (long k = offsets[i]; k < offsets[i + 1]; ++k) {
            cells[i].points.push_back(r.Int(StrCat("a point index of cell ", i)));
            if (k == offsets[i]) cells[i].line = r.Last().line;
          }
        }
      } else {
        const long n = r.Count("the cell count");
        const long size = r.Count("the cell list size");
        internal::CheckCountFits(n, 4, c, at, "the cell count");
        cells.resize(n);
        long used = 0;
        for (long i = 0; i < n; ++i) {
          const std::string_view tok = r.Word(StrCat("the point count of cell ", i));
          PLIANT_CHECK_INPUT(!(tok[0] >= 'A' && tok[0] <= 'Z'), r.Last(), "CELLS declares ", n,
                             " cells but ", tok.substr(0, 20), " follows after ", i);
          const long k = internal::ParseInt(tok, r.Last(), StrCat("the point count of cell ", i));
          PLIANT_CHECK_INPUT(k >= 1 && k <= 1000, r.Last(), "cell ", i, " has ", k, " points");
          cells[i].line = r.Last().line;
          for (long j = 0; j < k; ++j) {
            cells[i].points.push_back(r.Int(StrCat("point ", j + 1, " of cell ", i)));
          }
          used += k + 1;
        }
        PLIANT_CHECK_INPUT(used == size, at, "CELLS declares a list size of ", size, " but its ", n,
                           " cells use ", used);
      }
      have_cells = true;
    } else if (kw == "CELL_TYPES") {
      PLIANT_CHECK_INPUT(!have_types, at, "second CELL_TYPES section");
      types_line = kw_line;
      const long n = r.Count("the cell type count");
      internal::CheckCountFits(n, 2, c, at, "the cell type count");
      types.resize(n);
      for (long i = 0; i < n; ++i) types[i] = r.Int(StrCat("the type of cell ", i));
      have_types = true;
    } else {
      throw core::InputError(at, StrCat("unexpected keyword '", kw.substr(0, 40),
                                        "' in an UNSTRUCTURED_GRID (expected POINTS, CELLS, "
                                        "CELL_TYPES, POINT_DATA or CELL_DATA)"));
    }
  }
  const SourceLocation end = c.At(0);
  PLIANT_CHECK_INPUT(have_points, end, "no POINTS section in the file");
  PLIANT_CHECK_INPUT(have_cells, end, "no CELLS section in the file");
  PLIANT_CHECK_INPUT(have_types, end, "no CELL_TYPES section in the file");
  PLIANT_CHECK_INPUT(types.size() == cells.size(), c.At(types_line), "CELL_TYPES lists ",
                     types.size(), " types but CELLS has ", cells.size(), " cells");

  std::vector<internal::ElementOrigin> origins;
  const long np = static_cast<long>(mesh.points.size());
  int skipped = 0;
  for (size_t i = 0; i < cells.size(); ++i) {
    const RawCell& cell = cells[i];
    const SourceLocation where = c.At(cell.line);
    const long type = types[i];
    if (type >= 1 && type <= 4) {
      ++skipped;
      continue;
    }
    PLIANT_CHECK_INPUT(type == 10 || type == 5, where, "cell ", i, " is a ", VtkCellName(type),
                       " (VTK type ", type,
                       "): only tetrahedra (10) and triangles (5) are "
                       "supported");
    const size_t want = type == 10 ? 4 : 3;
    PLIANT_CHECK_INPUT(cell.points.size() == want, where, "cell ", i, " (", VtkCellName(type),
                       ") has ", cell.points.size(), " points, expected ", want);
    int idx[4];
    for (size_t k = 0; k < want; ++k) {
      PLIANT_CHECK_INPUT(cell.points[k] >= 0 && cell.points[k] < np, where, "cell ", i,
                         " refers to point ", cell.points[k], ", but POINTS has ", np,
                         " points (indices 0 to ", np - 1, ")");
      idx[k] = static_cast<int>(cell.points[k]);
    }
    if (type == 10) {
      mesh.tetrahedra.push_back({idx[0], idx[1], idx[2], idx[3]});
      origins.push_back({static_cast<long>(i), cell.line});
    } else {
      mesh.triangles.push_back({idx[0], idx[1], idx[2]});
    }
  }
  if (report != nullptr) report->skipped_elements = skipped;
  internal::FinishTetMesh(source_name, options, origins, "cell", &mesh, report);
  return mesh;
}

TetMesh LoadVtkMesh(const std::filesystem::path& file, const MeshLoadOptions& options,
                    MeshLoadReport* report) {
  const std::string bytes = internal::ReadFileBytes(file);
  return ParseVtkMesh(bytes, file.string(), options, report);
}

}  // namespace pliant::fem
