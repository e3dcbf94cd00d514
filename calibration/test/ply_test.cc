// PLY reader: against PCL's reader (an independent implementation) on the example clouds and on
// files written here with extra properties, faces and lists; the writer round trip; and the
// message of every malformed header and body.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstring>
#include <fstream>
#include <sstream>

#include "pliant/calibration/clouds.h"
#include "pliant/calibration/recording.h"
#include "pliant/core/error.h"

namespace pliant::calibration {
namespace {

namespace fs = std::filesystem;

fs::path Temp(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("pliant_ply_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

void Write(const fs::path& f, const std::string& bytes) {
  std::ofstream out(f, std::ios::binary);
  out << bytes;
}

template <typename T>
void Put(std::string* s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  s->append(b, sizeof(T));
}

std::string ErrorOf(const fs::path& f) {
  try {
    ReadPlyCloud(f);
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Ply, AgreesWithPclOnTheExampleClouds) {
  for (const std::string name : {"control-cylinder/rest.ply", "gravity-box/press-2.ply",
                                 "patch-cylinder/press-4.ply"}) {
    SCOPED_TRACE(name);
    const fs::path f = fs::path(PLIANT_DATA_DIR) / "example-recordings" / name;
    const Cloud ours = ReadPlyCloud(f), pcl = ReadPlyWithPcl(f);
    ASSERT_EQ(ours.size(), pcl.size());
    ASSERT_GT(ours.size(), 1000u);
    for (std::size_t i = 0; i < ours.size(); ++i) ASSERT_EQ(ours[i], pcl[i]) << i;  // float -> double exact
  }
}

// x, y, z as doubles among uchar/short/float properties; a face element with a list and an edge
// element, before (faces_first) or after the vertices.
std::string MixedBinary(bool faces_first, const double (&xyz)[3][3]) {
  const std::string face_header =
      "element face 2\nproperty list uchar int vertex_indices\nproperty short flags\n";
  const std::string vertex_header =
      "element vertex 3\nproperty uchar label8\nproperty double x\nproperty float confidence\n"
      "property double y\nproperty short id\nproperty double z\n";
  std::string s = "ply\nformat binary_little_endian 1.0\ncomment made by hand\nobj_info test\n" +
                  (faces_first ? face_header + vertex_header : vertex_header + face_header) +
                  "element edge 1\nproperty int a\nproperty int b\nend_header\n";
  std::string faces, vertices;
  Put<uint8_t>(&faces, 3);
  Put<int32_t>(&faces, 0), Put<int32_t>(&faces, 1), Put<int32_t>(&faces, 2);
  Put<int16_t>(&faces, 7);
  Put<uint8_t>(&faces, 4);
  for (int k = 0; k < 4; ++k) Put<int32_t>(&faces, k);
  Put<int16_t>(&faces, -1);
  for (int i = 0; i < 3; ++i) {
    Put<uint8_t>(&vertices, 200);
    Put<double>(&vertices, xyz[i][0]);
    Put<float>(&vertices, 0.5f);
    Put<double>(&vertices, xyz[i][1]);
    Put<int16_t>(&vertices, static_cast<int16_t>(i));
    Put<double>(&vertices, xyz[i][2]);
  }
  s += faces_first ? faces + vertices : vertices + faces;
  Put<int32_t>(&s, 0), Put<int32_t>(&s, 1);
  return s;
}

TEST(Ply, BinaryWithOtherPropertiesFacesAndLists) {
  const double xyz[3][3] = {{0.1, -0.2, 0.3}, {1e-3, 2e-3, 3e-3}, {-5, 6, 7.25}};
  for (bool faces_first : {false, true}) {
    SCOPED_TRACE(faces_first);
    const fs::path f = Temp("mixed.ply");
    Write(f, MixedBinary(faces_first, xyz));
    const Cloud c = ReadPlyCloud(f);
    ASSERT_EQ(c.size(), 3u);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(c[i], Vec3(xyz[i][0], xyz[i][1], xyz[i][2]));
    // PCL agrees (note: PCL packs properties named red/green/blue into rgb; none here).
    {
      const Cloud p = ReadPlyWithPcl(f);
      ASSERT_EQ(p.size(), 3u);
      for (int i = 0; i < 3; ++i) EXPECT_EQ(p[i], c[i]);
    }
  }
}

TEST(Ply, AsciiWithCrlfAndExtraProperties) {
  const fs::path f = Temp("ascii.ply");
  Write(f,
        "ply\r\nformat ascii 1.0\r\nelement vertex 2\r\nproperty float nx\r\nproperty float x\r\n"
        "property float y\r\nproperty float z\r\nproperty uchar alpha\r\nelement face 1\r\n"
        "property list uchar int vertex_index\r\nend_header\r\n"
        "9 0.5 1.5 -2.5 255\r\n9 1e-3 2E-3 3 0\r\n3 0 1 1\r\n");
  const Cloud c = ReadPlyCloud(f);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0], Vec3(0.5, 1.5, -2.5));
  EXPECT_EQ(c[1], Vec3(1e-3, 2e-3, 3.0));  // ascii text read as double (strtod), not rounded to float
}

TEST(Ply, WriterRoundTripsExactly) {
  const Cloud c = {{0.1, 0.2, 0.3}, {-1.0 / 3, 2.0 / 7, 1e-17}, {123.456, -0.0, 5e300}};
  for (bool binary : {true, false}) {
    const fs::path f = Temp(binary ? "rt_bin.ply" : "rt_ascii.ply");
    WritePlyCloud(f, c, binary);
    EXPECT_EQ(ReadPlyCloud(f), c);
    EXPECT_EQ(ReadPlyWithPcl(f).size(), c.size());
  }
}

TEST(PlyBadInput, HeaderErrorsNameTheLine) {
  const std::string vertex = "element vertex 1\nproperty float x\nproperty float y\nproperty float z\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"plx\n", ":1: error: not a PLY file (the first line is not 'ply')"},
      {"ply\nformat binary_big_endian 1.0\n" + vertex + "end_header\n",
       ":2: error: format 'binary_big_endian' is not supported (ascii or binary_little_endian)"},
      {"ply\nformat ascii 2.0\n" + vertex + "end_header\n", ":2: error: PLY version '2.0' is not 1.0"},
      {"ply\nformat ascii 1.0\nelement vertex many\nend_header\n",
       ":3: error: 'element vertex many' is not 'element <name> <count>'"},
      {"ply\nformat ascii 1.0\nproperty float x\nend_header\n", ":3: error: property before any element"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float64x x\nend_header\n",
       ":4: error: 'property float64x x' is not 'property <type> <name>' with a PLY type"},
      {"ply\nformat ascii 1.0\n" + vertex + "bogus line\nend_header\n",
       ":7: error: unknown header keyword 'bogus'"},
      {"ply\nformat ascii 1.0\n" + vertex, ":6: error: the header has no end_header line"},
      {"ply\n" + vertex + "end_header\n", ":6: error: the header has no format line"},
      {"ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int i\nend_header\n3 0 1 2\n",
       ":5: error: no 'vertex' element"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n",
       ":3: error: the vertex element has no z property"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty int x\nproperty float y\nproperty float "
       "z\nend_header\n0 0 0\n",
       ":4: error: vertex property x must be float or double"},
      {"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float "
       "z\nend_header\n",
       ":3: error: empty cloud: 0 vertices"},
  };
  for (const auto& [text, message] : cases) {
    const fs::path f = Temp("bad.ply");
    Write(f, text);
    EXPECT_EQ(ErrorOf(f), f.string() + message) << text;
  }
  EXPECT_EQ(ErrorOf(Temp("missing.ply")), Temp("missing.ply").string() + ": error: cannot open the PLY file");
}

TEST(PlyBadInput, BodyErrors) {
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty "
      "float z\nend_header\n";
  const fs::path f = Temp("body.ply");
  Write(f, header + "0 0 0\n1 1\n");
  EXPECT_EQ(ErrorOf(f), f.string() + ":9: error: truncated ascii data: vertex 1 of 2, property z is missing");
  Write(f, header + "0 0 0\n1 x 1\n");
  EXPECT_EQ(ErrorOf(f), f.string() + ":9: error: vertex 1 of 2, property y: 'x' is not a number");
  Write(f, header + "0 0 0\n1 nan 1\n");
  EXPECT_EQ(ErrorOf(f), f.string() + ":9: error: vertex 1 of 2, property y is not finite (nan)");
  // Binary: a list count that runs past the end of the file.
  std::string s = "ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list uchar int i\n"
                  "element vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  Put<uint8_t>(&s, 200);
  Put<int32_t>(&s, 1);
  Write(f, s);
  EXPECT_EQ(ErrorOf(f), f.string() + ": error: truncated binary data: face 0 of 1, property i is past "
                                     "the end of the file");
}

}  // namespace
}  // namespace pliant::calibration
