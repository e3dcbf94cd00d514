// PLY point clouds: our own reader (header with line numbers, ascii and binary_little_endian,
// x/y/z float or double anywhere among other vertex properties of any type, other elements and
// list properties skipped) and writer. Checked against PCL's reader in clouds_test.
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>

#include "pliant/calibration/recording.h"
#include "pliant/core/atomic_file.h"
#include "pliant/core/error.h"

namespace pliant::calibration {

namespace fs = std::filesystem;
using core::InputError;
using core::SourceLocation;
using core::StrCat;

namespace {

static_assert(std::endian::native == std::endian::little, "the PLY reader assumes a little-endian host");

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

bool ParseType(const std::string& s, PlyType* t) {
  static const std::pair<const char*, PlyType> kTypes[] = {
      {"char", PlyType::kInt8},     {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},   {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16}, {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},   {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32}, {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  for (const auto& [name, type] : kTypes)
    if (s == name) {
      *t = type;
      return true;
    }
  return false;
}

int Size(PlyType t) {
  switch (t) {
    case PlyType::kInt8: case PlyType::kUint8: return 1;
    case PlyType::kInt16: case PlyType::kUint16: return 2;
    case PlyType::kInt32: case PlyType::kUint32: case PlyType::kFloat32: return 4;
    case PlyType::kFloat64: return 8;
  }
  return 0;
}

struct Property {
  std::string name;
  PlyType type = PlyType::kFloat32;
  bool list = false;
  PlyType count_type = PlyType::kUint8;
};

struct Element {
  std::string name;
  long long count = 0;
  int line = 0;
  std::vector<Property> properties;
};

double Decode(const unsigned char* p, PlyType t) {
  switch (t) {
    case PlyType::kInt8: { int8_t v; std::memcpy(&v, p, 1); return v; }
    case PlyType::kUint8: { uint8_t v; std::memcpy(&v, p, 1); return v; }
    case PlyType::kInt16: { int16_t v; std::memcpy(&v, p, 2); return v; }
    case PlyType::kUint16: { uint16_t v; std::memcpy(&v, p, 2); return v; }
    case PlyType::kInt32: { int32_t v; std::memcpy(&v, p, 4); return v; }
    case PlyType::kUint32: { uint32_t v; std::memcpy(&v, p, 4); return v; }
    case PlyType::kFloat32: { float v; std::memcpy(&v, p, 4); return v; }
    case PlyType::kFloat64: { double v; std::memcpy(&v, p, 8); return v; }
  }
  return 0;
}

// Reads the body after the header, ascii (whitespace-separated tokens, lines counted) or binary.
class Body {
 public:
  Body(const std::string& data, std::size_t pos, int line, bool binary, std::string file)
      : data_(data), pos_(pos), line_(line), last_line_(line - 1), binary_(binary), file_(std::move(file)) {}

  /// Next value of type `t`; `what` names it for the truncation message.
  double Next(PlyType t, const std::string& what) {
    if (binary_) {
      const int n = Size(t);
      if (pos_ + n > data_.size())
        throw InputError({file_, 0}, StrCat("truncated binary data: ", what, " is past the end of the file"));
      const double v = Decode(reinterpret_cast<const unsigned char*>(data_.data()) + pos_, t);
      pos_ += n;
      return v;
    }
    while (pos_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos_]))) {
      line_ += data_[pos_] == '\n';
      ++pos_;
    }
    if (pos_ >= data_.size())  // at the end: name the line of the last value read
      throw InputError({file_, last_line_}, StrCat("truncated ascii data: ", what, " is missing"));
    last_line_ = line_;
    const std::size_t start = pos_;
    while (pos_ < data_.size() && !std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
    const std::string token = data_.substr(start, pos_ - start);
    char* end = nullptr;
    const double v = std::strtod(token.c_str(), &end);
    if (end != token.c_str() + token.size())
      throw InputError({file_, line_}, StrCat(what, ": '", token, "' is not a number"));
    return v;
  }
  int line() const { return binary_ ? 0 : line_; }

 private:
  const std::string& data_;
  std::size_t pos_;
  int line_;
  int last_line_ = 0;
  bool binary_;
  std::string file_;
};

}  // namespace

Cloud ReadPlyCloud(const fs::path& path) {
  const std::string file = path.string();
  std::ifstream in(path, std::ios::binary);
  PLIANT_CHECK_INPUT(in.good(), (SourceLocation{file, 0}), "cannot open the PLY file");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  const std::string data = buffer.str();

  // Header: one keyword line at a time, until end_header.
  std::size_t pos = 0;
  int line = 0;
  auto next_line = [&](std::string* out) {
    if (pos >= data.size()) return false;
    std::size_t end = data.find('\n', pos);
    if (end == std::string::npos) end = data.size();
    *out = data.substr(pos, end - pos);
    if (!out->empty() && out->back() == '\r') out->pop_back();
    pos = std::min(end + 1, data.size());
    ++line;
    return true;
  };
  std::string text;
  PLIANT_CHECK_INPUT(next_line(&text) && text == "ply", (SourceLocation{file, 1}),
                     "not a PLY file (the first line is not 'ply')");
  bool have_format = false, binary = false, ended = false;
  std::vector<Element> elements;
  while (next_line(&text)) {
    std::istringstream words(text);
    std::string key;
    words >> key;
    const SourceLocation here{file, line};
    if (key.empty() || key == "comment" || key == "obj_info") continue;
    if (key == "end_header") {
      ended = true;
      break;
    }
    if (key == "format") {
      std::string kind, version;
      words >> kind >> version;
      PLIANT_CHECK_INPUT(kind == "ascii" || kind == "binary_little_endian", here, "format '", kind,
                         "' is not supported (ascii or binary_little_endian)");
      PLIANT_CHECK_INPUT(version == "1.0", here, "PLY version '", version, "' is not 1.0");
      binary = kind != "ascii";
      have_format = true;
    } else if (key == "element") {
      Element e;
      std::string count;
      words >> e.name >> count;
      char* end = nullptr;
      e.count = std::strtoll(count.c_str(), &end, 10);
      PLIANT_CHECK_INPUT(!e.name.empty() && !count.empty() && *end == '\0' && e.count >= 0, here,
                         "'", text, "' is not 'element <name> <count>'");
      e.line = line;
      elements.push_back(e);
    } else if (key == "property") {
      PLIANT_CHECK_INPUT(!elements.empty(), here, "property before any element");
      Property p;
      std::string type;
      words >> type;
      if (type == "list") {
        std::string count_type, item_type;
        words >> count_type >> item_type >> p.name;
        p.list = true;
        PLIANT_CHECK_INPUT(ParseType(count_type, &p.count_type) && ParseType(item_type, &p.type) &&
                               !p.name.empty(),
                           here, "'", text, "' is not 'property list <count type> <type> <name>'");
      } else {
        words >> p.name;
        PLIANT_CHECK_INPUT(ParseType(type, &p.type) && !p.name.empty(), here, "'", text,
                           "' is not 'property <type> <name>' with a PLY type");
      }
      elements.back().properties.push_back(p);
    } else {
      throw InputError(here, StrCat("unknown header keyword '", key, "'"));
    }
  }
  PLIANT_CHECK_INPUT(ended, (SourceLocation{file, line}), "the header has no end_header line");
  PLIANT_CHECK_INPUT(have_format, (SourceLocation{file, line}), "the header has no format line");

  int vertex = -1;
  for (std::size_t i = 0; i < elements.size(); ++i)
    if (elements[i].name == "vertex") vertex = static_cast<int>(i);
  PLIANT_CHECK_INPUT(vertex >= 0, (SourceLocation{file, line}), "no 'vertex' element");
  const Element& ve = elements[vertex];
  int axis_of[3] = {-1, -1, -1};
  for (std::size_t k = 0; k < ve.properties.size(); ++k) {
    const Property& p = ve.properties[k];
    const int a = p.name == "x" ? 0 : p.name == "y" ? 1 : p.name == "z" ? 2 : -1;
    if (a < 0) continue;
    PLIANT_CHECK_INPUT(!p.list && (p.type == PlyType::kFloat32 || p.type == PlyType::kFloat64),
                       (SourceLocation{file, ve.line + 1 + static_cast<int>(k)}), "vertex property ",
                       p.name, " must be float or double");
    PLIANT_CHECK_INPUT(axis_of[a] < 0, (SourceLocation{file, ve.line + 1 + static_cast<int>(k)}),
                       "vertex property ", p.name, " given twice");
    axis_of[a] = static_cast<int>(k);
  }
  for (int a = 0; a < 3; ++a)
    PLIANT_CHECK_INPUT(axis_of[a] >= 0, (SourceLocation{file, ve.line}), "the vertex element has no ",
                       "xyz"[a], " property");
  PLIANT_CHECK_INPUT(ve.count > 0, (SourceLocation{file, ve.line}), "empty cloud: 0 vertices");

  Body body(data, pos, line + 1, binary, file);
  Cloud cloud;
  for (int ei = 0; ei <= vertex; ++ei) {
    const Element& e = elements[ei];
    const bool keep = ei == vertex;
    if (keep) cloud.reserve(e.count);
    for (long long i = 0; i < e.count; ++i) {
      Vec3 p = Vec3::Zero();
      for (std::size_t k = 0; k < e.properties.size(); ++k) {
        const Property& prop = e.properties[k];
        const std::string what = StrCat(e.name, " ", i, " of ", e.count, ", property ", prop.name);
        if (prop.list) {
          const double n = body.Next(prop.count_type, what);
          PLIANT_CHECK_INPUT(n >= 0 && n == std::floor(n), (SourceLocation{file, body.line()}), what,
                             ": bad list count ", n);
          for (long long j = 0; j < static_cast<long long>(n); ++j) body.Next(prop.type, what);
          continue;
        }
        const double v = body.Next(prop.type, what);
        if (!keep) continue;
        for (int a = 0; a < 3; ++a)
          if (axis_of[a] == static_cast<int>(k)) {
            PLIANT_CHECK_INPUT(std::isfinite(v), (SourceLocation{file, body.line()}), what,
                               " is not finite (", v, ")");
            p[a] = v;
          }
      }
      if (keep) cloud.push_back(p);
    }
  }
  return cloud;
}

void WritePlyCloud(const fs::path& path, const Cloud& cloud, bool binary) {
  core::AtomicOutputFile file(path.string());
  std::ostream& out = file.stream();
  out << "ply\nformat " << (binary ? "binary_little_endian" : "ascii") << " 1.0\n"
      << "comment pliant point cloud, world frame, metres\n"
      << "element vertex " << cloud.size() << "\nproperty double x\nproperty double y\n"
      << "property double z\nend_header\n";
  if (binary) {
    for (const Vec3& p : cloud) out.write(reinterpret_cast<const char*>(p.data()), 3 * sizeof(double));
  } else {
    char buf[96];
    for (const Vec3& p : cloud) {
      std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g\n", p.x(), p.y(), p.z());
      out << buf;
    }
  }
  file.Commit();
}

}  // namespace pliant::calibration
