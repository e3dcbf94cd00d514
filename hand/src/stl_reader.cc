#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>

#include "pliant/core/error.h"
#include "stl_reader_internal.h"

namespace pliant::hand::internal {
namespace {

using core::SourceLocation;

std::vector<Eigen::Vector3d> ParseAscii(const std::string& text, const std::string& path) {
  std::vector<Eigen::Vector3d> vertices;
  std::istringstream in(text);
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    std::istringstream words(line);
    std::string word;
    if (!(words >> word) || word != "vertex") continue;
    Eigen::Vector3d v;
    PLIANT_CHECK_INPUT(static_cast<bool>(words >> v.x() >> v.y() >> v.z()),
                       (SourceLocation{path, line_number}), "STL 'vertex' needs three numbers: '",
                       line, "'");
    vertices.push_back(v);
  }
  PLIANT_CHECK_INPUT(!vertices.empty() && vertices.size() % 3 == 0, SourceLocation{path},
                     "ASCII STL has ", vertices.size(),
                     " vertices; expected a positive multiple of 3");
  return vertices;
}

}  // namespace

std::vector<Eigen::Vector3d> ReadStlVertices(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  PLIANT_CHECK_INPUT(file.good(), SourceLocation{path}, "cannot open STL mesh file");
  const std::string data((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  if (data.size() >= 84) {
    std::uint32_t count = 0;
    std::memcpy(&count, data.data() + 80, 4);
    if (data.size() == 84 + 50ull * count) {  // binary: the size formula is exact
      PLIANT_CHECK_INPUT(count > 0, SourceLocation{path}, "binary STL has no triangles");
      std::vector<Eigen::Vector3d> vertices;
      vertices.reserve(3ull * count);
      for (std::uint32_t t = 0; t < count; ++t) {
        const char* facet = data.data() + 84 + 50ull * t + 12;  // skip the normal
        for (int c = 0; c < 3; ++c) {
          float xyz[3];
          std::memcpy(xyz, facet + 12 * c, 12);
          vertices.emplace_back(xyz[0], xyz[1], xyz[2]);
        }
      }
      return vertices;
    }
  }
  PLIANT_CHECK_INPUT(data.rfind("solid", 0) == 0, SourceLocation{path},
                     "not an STL file: neither the binary size (84 + 50 * triangles = ",
                     data.size(), " bytes) nor an ASCII 'solid' header matches");
  return ParseAscii(data, path);
}

}  // namespace pliant::hand::internal
