// Parts shared by every loader (cursor, numbers, final validation), the tag map, the writers.
#include "pliant/fem/mesh_io.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <sstream>
#include <unordered_map>

#include "mesh_io_internal.h"
#include "pliant/core/atomic_file.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::fem {
namespace internal {
namespace {

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsBlank(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsBlank(s.back())) s.remove_suffix(1);
  return s;
}

std::string Quote(std::string_view token) {
  constexpr size_t kMax = 40;
  std::string s(token.substr(0, kMax));
  if (token.size() > kMax) s += "...";
  return "'" + s + "'";
}

}  // namespace

std::string ReadFileBytes(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  PLIANT_CHECK_INPUT(in.good(), (core::SourceLocation{file.string(), 0}),
                     "cannot open mesh file: ", std::strerror(errno));
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

bool Cursor::NextLine(std::string_view* out, int* line_of) {
  if (AtEnd()) return false;
  const size_t end = data_.find('\n', pos_);
  const size_t stop = end == std::string_view::npos ? data_.size() : end;
  *out = Trim(data_.substr(pos_, stop - pos_));
  if (line_of != nullptr) *line_of = line_;
  pos_ = end == std::string_view::npos ? data_.size() : end + 1;
  if (end != std::string_view::npos) ++line_;
  return true;
}

bool Cursor::NextNonBlankLine(std::string_view* out, int* line_of) {
  while (NextLine(out, line_of)) {
    if (!out->empty()) return true;
  }
  return false;
}

std::string_view Cursor::Bytes(size_t n, std::string_view what) {
  PLIANT_CHECK_INPUT(n <= data_.size() - pos_, Here(), "truncated binary data: ", what, " needs ",
                     n, " bytes at byte ", pos_, " but the file has ", data_.size() - pos_,
                     " left");
  const std::string_view bytes = data_.substr(pos_, n);
  line_ += static_cast<int>(std::count(bytes.begin(), bytes.end(), '\n'));
  pos_ += n;
  return bytes;
}

std::string_view Cursor::NextToken(int* line_of) {
  while (pos_ < data_.size() && (IsBlank(data_[pos_]) || data_[pos_] == '\n')) {
    if (data_[pos_] == '\n') ++line_;
    ++pos_;
  }
  const size_t start = pos_;
  while (pos_ < data_.size() && !IsBlank(data_[pos_]) && data_[pos_] != '\n') ++pos_;
  if (line_of != nullptr) *line_of = line_;
  return data_.substr(start, pos_ - start);
}

std::vector<std::string_view> Tokens(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && IsBlank(line[i])) ++i;
    const size_t start = i;
    while (i < line.size() && !IsBlank(line[i])) ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

long ParseInt(std::string_view token, const core::SourceLocation& where, std::string_view what) {
  PLIANT_CHECK_INPUT(!token.empty(), where, "expected an integer for ", what,
                     ", got the end of the line");
  long value = 0;
  const char* first = token.data();
  if (*first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, token.data() + token.size(), value);
  PLIANT_CHECK_INPUT(ec == std::errc() && ptr == token.data() + token.size(), where,
                     "expected an integer for ", what, ", got ", Quote(token));
  return value;
}

double ParseDouble(std::string_view token, const core::SourceLocation& where,
                   std::string_view what) {
  PLIANT_CHECK_INPUT(!token.empty(), where, "expected a number for ", what,
                     ", got the end of the line");
  double value = 0.0;
  const char* first = token.data();
  if (*first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, token.data() + token.size(), value);
  PLIANT_CHECK_INPUT(ec == std::errc() && ptr == token.data() + token.size(), where,
                     "expected a number for ", what, ", got ", Quote(token));
  PLIANT_CHECK_INPUT(std::isfinite(value), where, what, " is not finite: ", Quote(token));
  return value;
}

void CheckCountFits(long count, size_t min_bytes, const Cursor& cursor,
                    const core::SourceLocation& where, std::string_view what) {
  PLIANT_CHECK_INPUT(count >= 0 && static_cast<size_t>(count) <= cursor.remaining() / min_bytes,
                     where, what, " = ", count, " is more than the rest of the file can hold (",
                     cursor.remaining(), " bytes)");
}

void FinishTetMesh(const std::string& file, const MeshLoadOptions& options,
                   const std::vector<ElementOrigin>& tet_origins, const char* element_word,
                   TetMesh* mesh, MeshLoadReport* report) {
  PLIANT_ASSERT(tet_origins.size() == mesh->tetrahedra.size());
  PLIANT_CHECK_INPUT(!mesh->tetrahedra.empty(), (core::SourceLocation{file, 0}),
                     "the file has no tetrahedra");
  PLIANT_CHECK_INPUT(options.degenerate_ratio >= 0.0, (core::SourceLocation{file, 0}),
                     "degenerate_ratio = ", options.degenerate_ratio, " must be >= 0");
  const auto node_name = [&](int v) {
    return mesh->node_tags.empty() ? core::StrCat("point ", v)
                                   : core::StrCat("node ", mesh->node_tags[v]);
  };
  const double kRegular = 1.0 / (6.0 * std::sqrt(2.0));  // volume of the unit regular tet
  for (size_t t = 0; t < mesh->tetrahedra.size(); ++t) {
    Tetra& tet = mesh->tetrahedra[t];
    const core::SourceLocation where{file, tet_origins[t].line};
    const std::string name =
        core::StrCat(element_word, " ", tet_origins[t].id, " (tetrahedron ", t, ")");
    for (int a = 0; a < 4; ++a) {
      for (int b = a + 1; b < 4; ++b) {
        PLIANT_CHECK_INPUT(tet[a] != tet[b], where, name, " is degenerate: it uses ",
                           node_name(tet[a]), " twice");
      }
    }
    const Vec3* p[4] = {&mesh->points[tet[0]], &mesh->points[tet[1]], &mesh->points[tet[2]],
                        &mesh->points[tet[3]]};
    double longest = 0.0;
    for (int a = 0; a < 4; ++a) {
      for (int b = a + 1; b < 4; ++b) longest = std::max(longest, (*p[a] - *p[b]).norm());
    }
    const double volume = SignedVolume(*p[0], *p[1], *p[2], *p[3]);
    const double reference = kRegular * longest * longest * longest;
    PLIANT_CHECK_INPUT(
        std::abs(volume) >= options.degenerate_ratio * reference && longest > 0.0, where, name,
        " is degenerate: volume ", volume, " m^3 is below ", options.degenerate_ratio,
        " times that of the regular tetrahedron on its longest edge (", longest, " m)");
    if (volume < 0.0) {
      PLIANT_CHECK_INPUT(options.orientation == TetOrientation::kFix, where, name,
                         " is inverted: signed volume ", volume,
                         " m^3 < 0 (vertices must satisfy det[p1 - p0, p2 - p0, p3 - p0] > 0); "
                         "load with orientation = fix to reorder its vertices");
      std::swap(tet[1], tet[2]);
      if (report != nullptr) report->flipped_tetrahedra.push_back(static_cast<int>(t));
    }
  }

  if (!mesh->triangles.empty()) {
    BoundarySurface boundary;
    try {
      boundary = ExtractBoundary(*mesh);
    } catch (const core::InputError& e) {
      throw core::InputError({file, 0}, e.message());
    }
    std::unordered_map<long long, int> face_of;  // key of the sorted triple -> boundary face
    const long long n = static_cast<long long>(mesh->points.size());
    const auto key = [n](Triangle tri) {
      std::sort(tri.begin(), tri.end());
      return (static_cast<long long>(tri[0]) * n + tri[1]) * n + tri[2];
    };
    for (size_t f = 0; f < boundary.triangles.size(); ++f) {
      face_of.emplace(key(boundary.triangles[f]), static_cast<int>(f));
    }
    for (size_t i = 0; i < mesh->triangles.size(); ++i) {
      Triangle& tri = mesh->triangles[i];
      const auto it = face_of.find(key(tri));
      if (it == face_of.end()) continue;
      const Triangle& out = boundary.triangles[it->second];
      const bool same = (tri[0] == out[0] && tri[1] == out[1]) ||
                        (tri[0] == out[1] && tri[1] == out[2]) ||
                        (tri[0] == out[2] && tri[1] == out[0]);
      if (!same) {
        std::swap(tri[1], tri[2]);
        if (report != nullptr) report->reoriented_triangles.push_back(static_cast<int>(i));
      }
    }
  }

  if (options.unused_nodes == UnusedNodes::kDrop) {
    std::vector<int> remap(mesh->points.size(), -1);
    for (const Tetra& t : mesh->tetrahedra) {
      for (int v : t) remap[v] = 0;
    }
    for (const Triangle& t : mesh->triangles) {
      for (int v : t) remap[v] = 0;
    }
    std::vector<Vec3> points;
    std::vector<long> tags;
    for (size_t v = 0; v < remap.size(); ++v) {
      if (remap[v] < 0) continue;
      remap[v] = static_cast<int>(points.size());
      points.push_back(mesh->points[v]);
      tags.push_back(mesh->node_tags.empty() ? static_cast<long>(v) + 1 : mesh->node_tags[v]);
    }
    const int dropped = static_cast<int>(mesh->points.size() - points.size());
    if (dropped > 0) {
      for (Tetra& t : mesh->tetrahedra) {
        for (int& v : t) v = remap[v];
      }
      for (Triangle& t : mesh->triangles) {
        for (int& v : t) v = remap[v];
      }
      mesh->points = std::move(points);
      mesh->node_tags = std::move(tags);
    }
    if (report != nullptr) report->dropped_nodes = dropped;
  }
}

}  // namespace internal

TetMesh LoadTetMesh(const std::filesystem::path& file, const MeshLoadOptions& options,
                    MeshLoadReport* report) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".msh") return LoadGmshMesh(file, options, report);
  if (ext == ".vtk") return LoadVtkMesh(file, options, report);
  throw core::InputError({file.string(), 0},
                         core::StrCat("unknown volume mesh extension '", ext,
                                      "' (supported: .msh Gmsh 2.2/4.1, .vtk legacy VTK)"));
}

NodeTagMap::NodeTagMap(const TetMesh& mesh) {
  const int n = static_cast<int>(mesh.points.size());
  index_.reserve(n);
  for (int v = 0; v < n; ++v) {
    const long tag = mesh.node_tags.empty() ? v + 1L : mesh.node_tags[v];
    index_.emplace(tag, v);
  }
}

int NodeTagMap::Find(long tag) const {
  const auto it = index_.find(tag);
  return it == index_.end() ? -1 : it->second;
}

int NodeTagMap::At(long tag, const core::SourceLocation& where) const {
  const int v = Find(tag);
  PLIANT_CHECK_INPUT(v >= 0, where, "unknown node tag ", tag, " (the mesh has ", size(), " nodes)");
  return v;
}

namespace {

// A mesh file written through stdio to a temporary file that replaces `file` on Close(), so
// that an interrupted write never leaves a truncated mesh under the file's name.
class MeshFileWriter {
 public:
  explicit MeshFileWriter(const std::filesystem::path& file)
      : file_(file), out_(file.string()), f_(std::fopen(out_.temp_path().c_str(), "wb")) {
    PLIANT_CHECK_INPUT(f_ != nullptr, (core::SourceLocation{file_.string(), 0}),
                       "cannot write mesh file: ", std::strerror(errno));
  }
  ~MeshFileWriter() {
    if (f_ != nullptr) std::fclose(f_);
  }
  MeshFileWriter(const MeshFileWriter&) = delete;
  MeshFileWriter& operator=(const MeshFileWriter&) = delete;

  std::FILE* get() const { return f_; }
  void Close() {
    const bool ok = std::ferror(f_) == 0;
    const bool closed = std::fclose(f_) == 0;
    f_ = nullptr;
    PLIANT_CHECK_INPUT(ok && closed, (core::SourceLocation{file_.string(), 0}),
                       "error while writing mesh file");
    out_.Commit();
  }

 private:
  std::filesystem::path file_;
  core::AtomicOutputFile out_;
  std::FILE* f_;
};

long TagOf(const TetMesh& mesh, int v) {
  return mesh.node_tags.empty() ? v + 1L : mesh.node_tags[v];
}

}  // namespace

void WriteGmshMesh(const TetMesh& mesh, const std::filesystem::path& file, GmshFormat format) {
  PLIANT_ASSERT(mesh.node_tags.empty() || mesh.node_tags.size() == mesh.points.size());
  MeshFileWriter writer(file);
  std::FILE* f = writer.get();
  const size_t nv = mesh.points.size();
  const size_t nt = mesh.tetrahedra.size();
  const size_t nf = mesh.triangles.size();
  if (format == GmshFormat::kMsh22Ascii) {
    std::fprintf(f, "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n%zu\n", nv);
    for (size_t v = 0; v < nv; ++v) {
      const Vec3& p = mesh.points[v];
      std::fprintf(f, "%ld %.17g %.17g %.17g\n", TagOf(mesh, static_cast<int>(v)), p.x(), p.y(),
                   p.z());
    }
    std::fprintf(f, "$EndNodes\n$Elements\n%zu\n", nt + nf);
    size_t id = 1;
    for (const Triangle& t : mesh.triangles) {
      std::fprintf(f, "%zu 2 2 2 2 %ld %ld %ld\n", id++, TagOf(mesh, t[0]), TagOf(mesh, t[1]),
                   TagOf(mesh, t[2]));
    }
    for (const Tetra& t : mesh.tetrahedra) {
      std::fprintf(f, "%zu 4 2 1 1 %ld %ld %ld %ld\n", id++, TagOf(mesh, t[0]), TagOf(mesh, t[1]),
                   TagOf(mesh, t[2]), TagOf(mesh, t[3]));
    }
    std::fprintf(f, "$EndElements\n");
  } else {
    Vec3 lo = Vec3::Constant(0.0), hi = Vec3::Constant(0.0);
    if (nv > 0) lo = hi = mesh.points[0];
    for (const Vec3& p : mesh.points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    long min_tag = nv > 0 ? TagOf(mesh, 0) : 0, max_tag = min_tag;
    for (size_t v = 0; v < nv; ++v) {
      min_tag = std::min(min_tag, TagOf(mesh, static_cast<int>(v)));
      max_tag = std::max(max_tag, TagOf(mesh, static_cast<int>(v)));
    }
    std::fprintf(f, "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Entities\n0 0 %d 1\n", nf > 0 ? 1 : 0);
    if (nf > 0) {
      std::fprintf(f, "1 %.17g %.17g %.17g %.17g %.17g %.17g 0 0\n", lo.x(), lo.y(), lo.z(), hi.x(),
                   hi.y(), hi.z());
    }
    std::fprintf(f, "1 %.17g %.17g %.17g %.17g %.17g %.17g 0 %s\n$EndEntities\n", lo.x(), lo.y(),
                 lo.z(), hi.x(), hi.y(), hi.z(), nf > 0 ? "1 1" : "0");
    std::fprintf(f, "$Nodes\n1 %zu %ld %ld\n3 1 0 %zu\n", nv, min_tag, max_tag, nv);
    for (size_t v = 0; v < nv; ++v) std::fprintf(f, "%ld\n", TagOf(mesh, static_cast<int>(v)));
    for (const Vec3& p : mesh.points) std::fprintf(f, "%.17g %.17g %.17g\n", p.x(), p.y(), p.z());
    const size_t blocks = (nf > 0 ? 1 : 0) + (nt > 0 ? 1 : 0);
    std::fprintf(f, "$EndNodes\n$Elements\n%zu %zu 1 %zu\n", blocks, nt + nf, nt + nf);
    size_t id = 1;
    if (nf > 0) {
      std::fprintf(f, "2 1 2 %zu\n", nf);
      for (const Triangle& t : mesh.triangles) {
        std::fprintf(f, "%zu %ld %ld %ld\n", id++, TagOf(mesh, t[0]), TagOf(mesh, t[1]),
                     TagOf(mesh, t[2]));
      }
    }
    if (nt > 0) {
      std::fprintf(f, "3 1 4 %zu\n", nt);
      for (const Tetra& t : mesh.tetrahedra) {
        std::fprintf(f, "%zu %ld %ld %ld %ld\n", id++, TagOf(mesh, t[0]), TagOf(mesh, t[1]),
                     TagOf(mesh, t[2]), TagOf(mesh, t[3]));
      }
    }
    std::fprintf(f, "$EndElements\n");
  }
  writer.Close();
}

void WriteVtkMesh(const TetMesh& mesh, const std::filesystem::path& file) {
  MeshFileWriter writer(file);
  std::FILE* f = writer.get();
  const size_t nt = mesh.tetrahedra.size();
  const size_t nf = mesh.triangles.size();
  std::fprintf(f,
               "# vtk DataFile Version 4.2\npliant TetMesh\nASCII\nDATASET UNSTRUCTURED_GRID\n"
               "POINTS %zu double\n",
               mesh.points.size());
  for (const Vec3& p : mesh.points) std::fprintf(f, "%.17g %.17g %.17g\n", p.x(), p.y(), p.z());
  std::fprintf(f, "CELLS %zu %zu\n", nt + nf, 5 * nt + 4 * nf);
  for (const Tetra& t : mesh.tetrahedra) std::fprintf(f, "4 %d %d %d %d\n", t[0], t[1], t[2], t[3]);
  for (const Triangle& t : mesh.triangles) std::fprintf(f, "3 %d %d %d\n", t[0], t[1], t[2]);
  std::fprintf(f, "CELL_TYPES %zu\n", nt + nf);
  for (size_t i = 0; i < nt; ++i) std::fprintf(f, "10\n");
  for (size_t i = 0; i < nf; ++i) std::fprintf(f, "5\n");
  writer.Close();
}

}  // namespace pliant::fem
