// Recording v1 reader and writer (spec/recording-v1.md). Every rule of the spec is checked here
// before anything is returned; messages name the file, the line and the field path
// (`rec/recording.json:42: error: frames[1].loads[0].node: node tag 99999 is not in object.msh`).
#include "pliant/calibration/recording.h"

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "pliant/core/atomic_file.h"
#include "pliant/core/error.h"
#include "pliant/fem/mesh_io.h"
#include "recording_json_lines.h"

namespace pliant::calibration {

namespace fs = std::filesystem;
using core::InputError;
using core::SourceLocation;
using core::StrCat;
using nlohmann::json;

int Recording::RestFrame() const {
  for (std::size_t i = 0; i < frames.size(); ++i)
    if (frames[i].loads.empty()) return static_cast<int>(i);
  return -1;
}

namespace {

// Tolerances of the manifest's geometric consistency checks.
constexpr double kUnitNormalTolerance = 1e-3;   // | |n| - 1 | above this: not a unit normal
constexpr double kRotationTolerance = 1e-4;     // |R^T R - I|_max above this: not a rotation
constexpr double kLastRowTolerance = 1e-9;      // world_from_camera's row 4 must be 0 0 0 1
constexpr double kPointTolerance = 1e-6;        // m, plus 1e-6 of the mesh's bounding-box size

const char* TypeName(const json& j) {
  switch (j.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return "a boolean";
    case json::value_t::string: return "a string";
    case json::value_t::array: return "an array";
    case json::value_t::object: return "an object";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned: return "an integer";
    case json::value_t::number_float: return "a number";
    default: return "an unknown value";
  }
}

// A position in the manifest: JSON pointer for the line, dotted path for the message.
struct Path {
  std::string pointer;  // "/frames/1/loads/0/node"
  std::string dotted;   // "frames[1].loads[0].node"
  Path Key(const std::string& key) const {
    return {pointer + "/" + key, dotted.empty() ? key : dotted + "." + key};
  }
  Path Index(std::size_t i) const {
    return {pointer + "/" + std::to_string(i), StrCat(dotted, "[", i, "]")};
  }
};

class Manifest {
 public:
  Manifest(std::string file, std::string_view text) : file_(std::move(file)), lines_(text) {}

  SourceLocation Where(const Path& p) const { return {file_, lines_.Line(p.pointer)}; }
  [[noreturn]] void Fail(const Path& p, const std::string& message) const {
    throw InputError(Where(p), StrCat(p.dotted, ": ", message));
  }

  const json& Object(const json& parent, const Path& p, const std::string& key,
                     const std::set<std::string>& known) const {
    const json& j = Member(parent, p, key);
    ExpectObject(j, p.Key(key), known);
    return j;
  }
  void ExpectObject(const json& j, const Path& p, const std::set<std::string>& known) const {
    if (!j.is_object()) Fail(p, StrCat("expected an object, got ", TypeName(j)));
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (known.count(it.key())) continue;
      std::string list;
      for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
      Fail(p.Key(it.key()), StrCat("unknown field (v1 has: ", list, ")"));
    }
  }
  const json& Member(const json& parent, const Path& p, const std::string& key) const {
    auto it = parent.find(key);
    if (it == parent.end()) Fail(p.Key(key), "required field is missing");
    return *it;
  }
  std::string String(const json& j, const Path& p) const {
    if (!j.is_string()) Fail(p, StrCat("expected a string, got ", TypeName(j)));
    return j.get<std::string>();
  }
  double Number(const json& j, const Path& p) const {
    if (!j.is_number()) Fail(p, StrCat("expected a number, got ", TypeName(j)));
    const double v = j.get<double>();
    if (!std::isfinite(v)) Fail(p, StrCat("expected a finite number, got ", v));
    return v;
  }
  long Integer(const json& j, const Path& p) const {
    if (!j.is_number_integer()) Fail(p, StrCat("expected an integer, got ", TypeName(j)));
    return j.get<long>();
  }
  const json& Array(const json& j, const Path& p) const {
    if (!j.is_array()) Fail(p, StrCat("expected an array, got ", TypeName(j)));
    return j;
  }
  Vec3 Vector3(const json& j, const Path& p) const {
    if (!j.is_array() || j.size() != 3)
      Fail(p, StrCat("expected an array of 3 numbers, got ",
                     j.is_array() ? StrCat("an array of ", j.size()) : std::string(TypeName(j))));
    return {Number(j[0], p.Index(0)), Number(j[1], p.Index(1)), Number(j[2], p.Index(2))};
  }
  /// A file named relative to the recording directory; must exist.
  fs::path File(const json& j, const Path& p, const fs::path& dir) const {
    const std::string name = String(j, p);
    if (name.empty()) Fail(p, "empty file name");
    if (fs::path(name).is_absolute())
      Fail(p, StrCat("'", name, "' is absolute; v1 names files relative to the recording"));
    const fs::path full = fs::absolute(dir / name).lexically_normal();
    std::error_code ec;
    if (!fs::is_regular_file(full, ec)) Fail(p, StrCat("file '", name, "' does not exist in ", dir.string()));
    return full;
  }

 private:
  std::string file_;
  internal::JsonLines lines_;
};

std::string ReadText(const fs::path& file, const SourceLocation& where) {
  std::ifstream in(file, std::ios::binary);
  PLIANT_CHECK_INPUT(in.good(), where, "cannot read ", file.string());
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

int NodeIndex(const Manifest& m, const json& j, const Path& p, const fem::NodeTagMap& tags,
              const std::string& mesh_name) {
  const long tag = m.Integer(j, p);
  const int index = tags.Find(tag);
  if (index < 0) m.Fail(p, StrCat("node tag ", tag, " is not in ", mesh_name));
  return index;
}

}  // namespace

Recording LoadRecording(const fs::path& dir_in) {
  Recording rec;
  rec.dir = fs::absolute(dir_in).lexically_normal();
  const fs::path manifest_file = dir_in / "recording.json";
  const std::string file = manifest_file.string();
  std::error_code ec;
  PLIANT_CHECK_INPUT(fs::is_directory(dir_in, ec), (SourceLocation{dir_in.string(), 0}),
                     "not a recording directory (it does not exist or is not a directory)");
  PLIANT_CHECK_INPUT(fs::is_regular_file(manifest_file, ec), (SourceLocation{file, 0}),
                     "missing: a v1 recording has its manifest in recording.json");
  const std::string text = ReadText(manifest_file, {file, 0});
  json root;
  try {
    root = json::parse(text);
  } catch (const json::parse_error& e) {
    throw InputError({file, internal::JsonLines::LineOfByte(text, e.byte == 0 ? 0 : e.byte - 1)},
                     StrCat("not valid JSON: ", e.what()));
  } catch (const json::out_of_range& e) {
    // A number literal out of double range (e.g. 1e999): the only way a JSON text holds a
    // non-finite number. Name the field that holds it.
    const internal::JsonLines lines(text);
    const std::string what = e.what();
    const std::size_t q = what.find('\''), q2 = what.rfind('\'');
    const std::string literal = q < q2 ? what.substr(q + 1, q2 - q - 1) : std::string();
    const std::string pointer = literal.empty() ? "" : lines.PointerOfLiteral(literal);
    throw InputError({file, lines.Line(pointer)},
                     StrCat(internal::JsonLines::Dotted(pointer), ": expected a finite number, got ",
                            literal.empty() ? what : literal));
  }
  const Manifest m(file, text);
  const Path top;
  m.ExpectObject(root, top, {"format", "description", "object", "world", "camera", "frames"});
  if (!root.is_object()) m.Fail({"", "(root)"}, "expected an object");

  // format, description
  const std::string format = m.String(m.Member(root, top, "format"), top.Key("format"));
  if (format != kRecordingFormat)
    m.Fail(top.Key("format"), StrCat("'", format, "' is not '", kRecordingFormat, "'"));
  if (root.contains("description"))
    rec.description = m.String(root["description"], top.Key("description"));

  // object: the mesh (fem's loader refuses inverted and degenerate tetrahedra, naming them)
  const Path po = top.Key("object");
  const json& object = m.Object(root, top, "object", {"mesh", "surface"});
  rec.mesh_file = m.File(m.Member(object, po, "mesh"), po.Key("mesh"), rec.dir);
  const std::string mesh_name = rec.mesh_file.filename().string();
  if (rec.mesh_file.extension() != ".msh")
    m.Fail(po.Key("mesh"), StrCat("'", mesh_name, "' is not a Gmsh .msh file"));
  rec.mesh = fem::LoadGmshMesh(rec.mesh_file);
  if (rec.mesh.tetrahedra.empty())
    m.Fail(po.Key("mesh"), StrCat(mesh_name, " has no tetrahedra (element type 4)"));
  if (object.contains("surface"))
    rec.surface_file = m.File(object["surface"], po.Key("surface"), rec.dir);
  const fem::NodeTagMap tags(rec.mesh);
  Eigen::AlignedBox3d box;
  for (const Vec3& p : rec.mesh.points) box.extend(p);
  const double point_tolerance = kPointTolerance * (1 + box.diagonal().norm());

  // world
  const Path pw = top.Key("world");
  const json& world = m.Object(root, top, "world", {"gravity", "support"});
  rec.gravity = m.Vector3(m.Member(world, pw, "gravity"), pw.Key("gravity"));
  if (world.contains("support")) {
    const Path ps = pw.Key("support");
    const json& s = m.Object(world, pw, "support", {"type", "point", "normal"});
    const std::string type = m.String(m.Member(s, ps, "type"), ps.Key("type"));
    if (type != "plane") m.Fail(ps.Key("type"), StrCat("'", type, "' is not 'plane' (the only v1 support)"));
    Support support;
    support.point = m.Vector3(m.Member(s, ps, "point"), ps.Key("point"));
    const Vec3 n = m.Vector3(m.Member(s, ps, "normal"), ps.Key("normal"));
    if (std::abs(n.norm() - 1) > kUnitNormalTolerance)
      m.Fail(ps.Key("normal"), StrCat("must be a unit vector, its length is ", n.norm()));
    support.normal = n.normalized();
    rec.support = support;
  }

  // camera
  if (root.contains("camera")) {
    const Path pc = top.Key("camera");
    const json& c = m.Object(root, top, "camera",
                             {"width", "height", "fx", "fy", "cx", "cy", "world_from_camera"});
    CameraInfo cam;
    auto positive_int = [&](const char* key) {
      const long v = m.Integer(m.Member(c, pc, key), pc.Key(key));
      if (v <= 0 || v > 100000) m.Fail(pc.Key(key), StrCat("must be a positive pixel count, got ", v));
      return static_cast<int>(v);
    };
    auto positive = [&](const char* key) {
      const double v = m.Number(m.Member(c, pc, key), pc.Key(key));
      if (!(v > 0)) m.Fail(pc.Key(key), StrCat("must be > 0 (pixels), got ", v));
      return v;
    };
    cam.width = positive_int("width");
    cam.height = positive_int("height");
    cam.fx = positive("fx");
    cam.fy = positive("fy");
    cam.cx = m.Number(m.Member(c, pc, "cx"), pc.Key("cx"));
    cam.cy = m.Number(m.Member(c, pc, "cy"), pc.Key("cy"));
    const Path pm = pc.Key("world_from_camera");
    const json& mj = m.Array(m.Member(c, pc, "world_from_camera"), pm);
    if (mj.size() != 4) m.Fail(pm, StrCat("expected 4 rows of 4 numbers, got ", mj.size(), " rows"));
    Eigen::Matrix4d X;
    for (int r = 0; r < 4; ++r) {
      const json& row = m.Array(mj[r], pm.Index(r));
      if (row.size() != 4) m.Fail(pm.Index(r), StrCat("expected 4 numbers, got ", row.size()));
      for (int k = 0; k < 4; ++k) X(r, k) = m.Number(row[k], pm.Index(r).Index(k));
    }
    if ((X.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > kLastRowTolerance)
      m.Fail(pm.Index(3), "the last row of a rigid transform must be [0, 0, 0, 1]");
    const Eigen::Matrix3d R = X.topLeftCorner<3, 3>();
    const double orthonormality = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (orthonormality > kRotationTolerance || R.determinant() < 0)
      m.Fail(pm, StrCat("the upper-left 3x3 block is not a rotation (max |R^T R - I| = ",
                        orthonormality, ", det R = ", R.determinant(), ")"));
    // A rotation written with few digits is re-orthonormalised (nearest rotation, SVD) so that
    // downstream code gets an isometry; one exact to round-off is kept bit for bit.
    cam.X_WC.linear() = R;
    if (orthonormality > 1e-12) {
      Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
      cam.X_WC.linear() = svd.matrixU() * svd.matrixV().transpose();
    }
    cam.X_WC.translation() = X.topRightCorner<3, 1>();
    rec.camera = cam;
  }

  // frames
  const Path pf = top.Key("frames");
  const json& frames = m.Array(m.Member(root, top, "frames"), pf);
  if (frames.empty()) m.Fail(pf, "a recording needs at least one frame");
  std::map<std::string, std::size_t> names;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const Path p = pf.Index(i);
    const json& fj = frames[i];
    m.ExpectObject(fj, p, {"name", "time", "cloud", "loads", "markers"});
    Frame f;
    f.name = m.String(m.Member(fj, p, "name"), p.Key("name"));
    if (f.name.empty()) m.Fail(p.Key("name"), "empty frame name");
    if (auto [it, fresh] = names.emplace(f.name, i); !fresh)
      m.Fail(p.Key("name"), StrCat("'", f.name, "' is already the name of frames[", it->second, "]"));
    f.time = m.Number(m.Member(fj, p, "time"), p.Key("time"));
    if (f.time < 0) m.Fail(p.Key("time"), StrCat("must be >= 0 s (since the start), got ", f.time));
    if (i > 0 && f.time < rec.frames.back().time)
      m.Fail(p.Key("time"), StrCat("frames must be in time order: ", f.time, " s is before frames[",
                                   i - 1, "] at ", rec.frames.back().time, " s"));
    const json& loads = m.Array(m.Member(fj, p, "loads"), p.Key("loads"));
    for (std::size_t k = 0; k < loads.size(); ++k) {
      const Path pl = p.Key("loads").Index(k);
      m.ExpectObject(loads[k], pl, {"node", "point", "force"});
      PointLoad load;
      load.node = NodeIndex(m, m.Member(loads[k], pl, "node"), pl.Key("node"), tags, mesh_name);
      load.node_tag = loads[k]["node"].get<long>();
      load.point = m.Vector3(m.Member(loads[k], pl, "point"), pl.Key("point"));
      load.force = m.Vector3(m.Member(loads[k], pl, "force"), pl.Key("force"));
      const Vec3& rest = rec.mesh.points[load.node];
      if ((load.point - rest).norm() > point_tolerance)
        m.Fail(pl.Key("point"),
               StrCat("[", load.point.transpose(), "] is not the rest position of node ",
                      load.node_tag, " in ", mesh_name, " ([", rest.transpose(), "], ",
                      (load.point - rest).norm(), " m away)"));
      f.loads.push_back(load);
    }
    if (fj.contains("markers")) {
      const json& markers = m.Array(fj["markers"], p.Key("markers"));
      for (std::size_t k = 0; k < markers.size(); ++k) {
        const Path pk = p.Key("markers").Index(k);
        m.ExpectObject(markers[k], pk, {"node", "position"});
        Marker mk;
        mk.node = NodeIndex(m, m.Member(markers[k], pk, "node"), pk.Key("node"), tags, mesh_name);
        mk.node_tag = markers[k]["node"].get<long>();
        mk.position = m.Vector3(m.Member(markers[k], pk, "position"), pk.Key("position"));
        f.markers.push_back(mk);
      }
    }
    if (fj.contains("cloud")) {
      f.cloud_file = m.File(fj["cloud"], p.Key("cloud"), rec.dir);
      try {
        f.cloud = ReadPlyCloud(*f.cloud_file);
      } catch (const InputError& e) {
        // Name both: the manifest field and the PLY's own diagnostic.
        m.Fail(p.Key("cloud"), e.what());
      }
    }
    rec.frames.push_back(std::move(f));
  }
  return rec;
}

namespace {

std::string PlyName(const std::string& frame, std::set<std::string>* used) {
  std::string base;
  for (char c : frame)
    base += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.') ? c : '_';
  std::string name = base + ".ply";
  for (int k = 2; used->count(name); ++k) name = StrCat(base, "-", k, ".ply");
  used->insert(name);
  return name;
}

json Vec(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

}  // namespace

void WriteRecording(const Recording& rec, const fs::path& dir, bool binary_ply) {
  const SourceLocation where{dir.string(), 0};
  std::error_code ec;
  fs::create_directories(dir, ec);
  PLIANT_CHECK_INPUT(!ec && fs::is_directory(dir), where, "cannot create the directory: ", ec.message());
  auto tag_of = [&](int index) {
    PLIANT_CHECK_INPUT(index >= 0 && index < static_cast<int>(rec.mesh.points.size()), where,
                       "node index ", index, " is outside the mesh (", rec.mesh.points.size(),
                       " nodes)");
    return rec.mesh.node_tags.empty() ? static_cast<long>(index) + 1 : rec.mesh.node_tags[index];
  };

  json root;
  root["format"] = kRecordingFormat;
  if (!rec.description.empty()) root["description"] = rec.description;
  fem::WriteGmshMesh(rec.mesh, dir / "object.msh");
  root["object"]["mesh"] = "object.msh";
  if (rec.surface_file) {
    const std::string name = "object" + rec.surface_file->extension().string();
    fs::copy_file(*rec.surface_file, dir / name, fs::copy_options::overwrite_existing, ec);
    PLIANT_CHECK_INPUT(!ec, where, "cannot copy ", rec.surface_file->string(), ": ", ec.message());
    root["object"]["surface"] = name;
  }
  root["world"]["gravity"] = Vec(rec.gravity);
  if (rec.support) {
    root["world"]["support"] = {{"type", "plane"},
                                {"point", Vec(rec.support->point)},
                                {"normal", Vec(rec.support->normal)}};
  }
  if (rec.camera) {
    const CameraInfo& c = *rec.camera;
    json X = json::array();
    const Eigen::Matrix4d M = c.X_WC.matrix();
    for (int r = 0; r < 4; ++r) X.push_back({M(r, 0), M(r, 1), M(r, 2), M(r, 3)});
    root["camera"] = {{"width", c.width}, {"height", c.height}, {"fx", c.fx}, {"fy", c.fy},
                      {"cx", c.cx},       {"cy", c.cy},         {"world_from_camera", X}};
  }
  json frames = json::array();
  std::set<std::string> used;
  for (const Frame& f : rec.frames) {
    json fj;
    fj["name"] = f.name;
    fj["time"] = f.time;
    if (!f.cloud.empty()) {
      const std::string name = PlyName(f.name, &used);
      WritePlyCloud(dir / name, f.cloud, binary_ply);
      fj["cloud"] = name;
    }
    fj["loads"] = json::array();
    for (const PointLoad& l : f.loads)
      fj["loads"].push_back({{"node", tag_of(l.node)}, {"point", Vec(l.point)}, {"force", Vec(l.force)}});
    if (!f.markers.empty()) {
      fj["markers"] = json::array();
      for (const Marker& mk : f.markers)
        fj["markers"].push_back({{"node", tag_of(mk.node)}, {"position", Vec(mk.position)}});
    }
    frames.push_back(fj);
  }
  root["frames"] = frames;
  core::WriteFileAtomically((dir / "recording.json").string(), root.dump(1) + "\n");
}

}  // namespace pliant::calibration
