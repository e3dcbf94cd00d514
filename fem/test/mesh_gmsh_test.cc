// Gmsh MSH 2.2 / 4.1 loader: hand-written files, files written by Gmsh 4.8 (ASCII and binary),
// the example recordings' meshes, round trips through the writer, and every error message.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "mesh_test_util.h"
#include "pliant/fem/mesh_io.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::fem {
namespace {

using testing::DataDir;
using testing::InputErrorOf;
using testing::ReadText;
using testing::Replace;

// The mesh in data/two_tets_*.msh: two positive tetrahedra sharing the face (20, 30, 40), a
// point and a line element (skipped), and two boundary triangles, the second one given inward.
void ExpectTwoTets(const TetMesh& m, const MeshLoadReport& report) {
  ASSERT_EQ(m.points.size(), 5u);
  EXPECT_EQ(m.points[4], Vec3(1, 1, 1));
  EXPECT_EQ(m.points[1], Vec3(1, 0, 0));
  EXPECT_EQ(m.node_tags, (std::vector<long>{10, 20, 30, 40, 50}));
  EXPECT_EQ(m.tetrahedra, (std::vector<Tetra>{{0, 1, 2, 3}, {1, 2, 3, 4}}));
  // (10, 30, 20) faces -z as given; (10, 40, 20) faced into the solid and is reversed.
  EXPECT_EQ(m.triangles, (std::vector<Triangle>{{0, 2, 1}, {0, 1, 3}}));
  EXPECT_EQ(report.reoriented_triangles, std::vector<int>{1});
  EXPECT_EQ(report.skipped_elements, 2);
  EXPECT_TRUE(report.flipped_tetrahedra.empty());
  EXPECT_DOUBLE_EQ(SignedVolume(m, 0), 1.0 / 6.0);
  EXPECT_DOUBLE_EQ(SignedVolume(m, 1), 1.0 / 3.0);
}

TEST(MeshGmsh, HandWritten22) {
  MeshLoadReport report;
  const TetMesh m = LoadGmshMesh(DataDir() / "two_tets_22.msh", {}, &report);
  EXPECT_EQ(report.format, "msh 2.2 ascii");
  ExpectTwoTets(m, report);
}

TEST(MeshGmsh, HandWritten41) {
  MeshLoadReport report;
  const TetMesh m = LoadGmshMesh(DataDir() / "two_tets_41.msh", {}, &report);
  EXPECT_EQ(report.format, "msh 4.1 ascii");
  ExpectTwoTets(m, report);
}

TEST(MeshGmsh, NodeTagsMapToIndices) {
  const TetMesh m = LoadGmshMesh(DataDir() / "two_tets_22.msh");
  const NodeTagMap tags(m);
  EXPECT_EQ(tags.size(), 5);
  EXPECT_EQ(tags.At(10), 0);
  EXPECT_EQ(tags.At(50), 4);
  EXPECT_EQ(tags.Find(11), -1);
  EXPECT_EQ(InputErrorOf([&] {
              tags.At(11, {"scene.xml", 7});
            }),
            "scene.xml:7: error: unknown node tag 11 (the mesh has 5 nodes)");
}

TEST(MeshGmsh, CrlfLineEndings) {
  std::string text = ReadText(DataDir() / "two_tets_22.msh");
  std::string crlf;
  for (char c : text) {
    if (c == '\n') crlf += '\r';
    crlf += c;
  }
  MeshLoadReport report;
  ExpectTwoTets(ParseGmshMesh(crlf, "crlf.msh", {}, &report), report);
}

// Gmsh 4.8 wrote the same cylinder in the four encodings: all must give the same mesh.
TEST(MeshGmsh, GmshWrittenAsciiAndBinaryAgree) {
  MeshLoadReport r22a, r22b, r41a, r41b;
  const TetMesh a22 = LoadGmshMesh(DataDir() / "gmsh_cylinder_22_ascii.msh", {}, &r22a);
  const TetMesh b22 = LoadGmshMesh(DataDir() / "gmsh_cylinder_22_binary.msh", {}, &r22b);
  const TetMesh a41 = LoadGmshMesh(DataDir() / "gmsh_cylinder_41_ascii.msh", {}, &r41a);
  const TetMesh b41 = LoadGmshMesh(DataDir() / "gmsh_cylinder_41_binary.msh", {}, &r41b);
  EXPECT_EQ(r22b.format, "msh 2.2 binary");
  EXPECT_EQ(r41b.format, "msh 4.1 binary");
  ASSERT_GT(a22.tetrahedra.size(), 50u);
  // ASCII holds 16 significant digits, binary the exact doubles.
  testing::ExpectSameMesh(a22, b22, 1e-15);
  testing::ExpectSameMesh(a41, b41, 1e-15);
  testing::ExpectSameMesh(a22, a41, 1e-15);
  // The cylinder r = 0.025 m, h = 0.06 m: the faceted volume is slightly below pi r^2 h.
  const MeshQualityStats stats = ComputeQualityStats(b41);
  const double exact = M_PI * 0.025 * 0.025 * 0.06;
  EXPECT_LT(stats.total_volume, exact);
  EXPECT_GT(stats.total_volume, 0.9 * exact);
  EXPECT_EQ(stats.num_inverted, 0);
  // Gmsh's surface triangles are exactly the boundary of its tetrahedra.
  const BoundarySurface boundary = ExtractBoundary(b41);
  EXPECT_EQ(boundary.triangles.size(), b41.triangles.size());
}

// The real meshes handed over with the example recordings (Gmsh 4.8, MSH 2.2).
TEST(MeshGmsh, ExampleRecordingMeshes) {
  struct Expected {
    const char* name;
    size_t nodes, tets, triangles;
  };
  for (const Expected& e :
       {Expected{"control-cylinder", 799, 3077, 1102}, Expected{"gravity-box", 876, 3312, 1248},
        Expected{"patch-cylinder", 778, 3046, 1040}}) {
    SCOPED_TRACE(e.name);
    MeshLoadReport report;
    const TetMesh m = LoadGmshMesh(testing::RecordingsDir() / e.name / "object.msh", {}, &report);
    EXPECT_EQ(report.format, "msh 2.2 ascii");
    EXPECT_EQ(m.points.size(), e.nodes);
    EXPECT_EQ(m.tetrahedra.size(), e.tets);
    EXPECT_EQ(m.triangles.size(), e.triangles);
    EXPECT_TRUE(report.flipped_tetrahedra.empty());
    EXPECT_TRUE(report.reoriented_triangles.empty()) << "Gmsh's triangles already face out";
    const MeshQualityStats stats = ComputeQualityStats(m);
    EXPECT_EQ(stats.num_inverted, 0);
    EXPECT_GT(stats.min_quality, 0.05);
    // The file's surface is the boundary of its tetrahedra, with the same orientation.
    const BoundarySurface boundary = ExtractBoundary(m);
    ASSERT_EQ(boundary.triangles.size(), m.triangles.size());
    // Closed surface: the divergence theorem gives the volume back from the boundary.
    double v = 0.0;
    for (const Triangle& t : m.triangles) {
      v += m.points[t[0]].dot(m.points[t[1]].cross(m.points[t[2]])) / 6.0;
    }
    EXPECT_NEAR(v, stats.total_volume, 1e-12 * std::abs(stats.total_volume));
  }
  // The cylinder meshes: radius and height from the nodes (the file is in metres).
  const TetMesh m = LoadGmshMesh(testing::RecordingsDir() / "control-cylinder" / "object.msh");
  double rmax = 0.0, zmin = 1e9, zmax = -1e9;
  for (const Vec3& p : m.points) {
    rmax = std::max(rmax, std::hypot(p.x(), p.y()));
    zmin = std::min(zmin, p.z());
    zmax = std::max(zmax, p.z());
  }
  EXPECT_NEAR(rmax, 0.0483059752, 1e-9);
  EXPECT_NEAR(zmin, 0.0, 1e-12);
  EXPECT_NEAR(zmax, 0.061565262, 1e-9);
}

TEST(MeshGmsh, RoundTripThroughWriter) {
  const TetMesh original = LoadGmshMesh(DataDir() / "gmsh_cylinder_41_binary.msh");
  const auto dir = testing::ScratchDir("gmsh_round_trip");
  for (GmshFormat format : {GmshFormat::kMsh22Ascii, GmshFormat::kMsh41Ascii}) {
    const auto file = dir / (format == GmshFormat::kMsh22Ascii ? "c22.msh" : "c41.msh");
    WriteGmshMesh(original, file, format);
    testing::ExpectSameMesh(LoadGmshMesh(file), original);  // %.17g: exact
  }
}

// Interoperability: Gmsh itself reads what WriteGmshMesh writes (4.1 and 2.2) and re-saves it;
// loading Gmsh's file gives the same mesh back.
TEST(MeshGmsh, GmshReadsTheWriterOutput) {
  if (std::system("command -v gmsh > /dev/null 2>&1") != 0) GTEST_SKIP() << "gmsh missing";
  const TetMesh original = LoadGmshMesh(DataDir() / "gmsh_cylinder_41_binary.msh");
  const auto dir = testing::ScratchDir("gmsh_interop");
  for (GmshFormat format : {GmshFormat::kMsh22Ascii, GmshFormat::kMsh41Ascii}) {
    WriteGmshMesh(original, dir / "ours.msh", format);
    const std::string command = "gmsh '" + (dir / "ours.msh").string() + "' -0 -o '" +
                                (dir / "theirs.msh").string() +
                                "' -format msh41 -bin > /dev/null 2>&1";
    ASSERT_EQ(std::system(command.c_str()), 0);
    testing::ExpectSameMesh(LoadGmshMesh(dir / "theirs.msh"), original);
  }
}

TEST(MeshGmsh, UnusedNodesKeptOrDropped) {
  const std::string text =
      Replace(ReadText(DataDir() / "two_tets_22.msh"), "5\n10 0 0 0", "6\n10 0 0 0\n77 5 5 5");
  EXPECT_EQ(ParseGmshMesh(text, "unused.msh").points.size(), 6u);
  MeshLoadOptions options;
  options.unused_nodes = UnusedNodes::kDrop;
  MeshLoadReport report;
  const TetMesh m = ParseGmshMesh(text, "unused.msh", options, &report);
  EXPECT_EQ(report.dropped_nodes, 1);
  EXPECT_EQ(m.node_tags, (std::vector<long>{10, 20, 30, 40, 50}));
  EXPECT_EQ(m.tetrahedra, (std::vector<Tetra>{{0, 1, 2, 3}, {1, 2, 3, 4}}));
  EXPECT_EQ(NodeTagMap(m).At(50), 4);
}

TEST(MeshGmsh, InvertedTetrahedronFixedOnlyOnRequest) {
  const std::string text = Replace(ReadText(DataDir() / "two_tets_22.msh"), "6 4 2 8 1 20 30 40 50",
                                   "6 4 2 8 1 20 40 30 50");
  EXPECT_EQ(InputErrorOf([&] { ParseGmshMesh(text, "bad.msh"); }),
            "bad.msh:24: error: element 6 (tetrahedron 1) is inverted: signed volume -0.333333 "
            "m^3 < 0 (vertices must satisfy det[p1 - p0, p2 - p0, p3 - p0] > 0); load with "
            "orientation = fix to reorder its vertices");
  MeshLoadOptions options;
  options.orientation = TetOrientation::kFix;
  MeshLoadReport report;
  const TetMesh m = ParseGmshMesh(text, "bad.msh", options, &report);
  EXPECT_EQ(report.flipped_tetrahedra, std::vector<int>{1});
  EXPECT_EQ(m.tetrahedra[1], (Tetra{1, 2, 3, 4}));
  EXPECT_DOUBLE_EQ(SignedVolume(m, 1), 1.0 / 3.0);
}

// ---- one test per error message ----

class MeshGmshErrors : public ::testing::Test {
 protected:
  std::string good22_ = ReadText(DataDir() / "two_tets_22.msh");
  std::string good41_ = ReadText(DataDir() / "two_tets_41.msh");
  static std::string Error(const std::string& text) {
    return InputErrorOf([&] { ParseGmshMesh(text, "bad.msh"); });
  }
};

TEST_F(MeshGmshErrors, MissingFile) {
  EXPECT_EQ(InputErrorOf([] { LoadGmshMesh("/nonexistent/object.msh"); }),
            "/nonexistent/object.msh: error: cannot open mesh file: No such file or directory");
}

TEST_F(MeshGmshErrors, EmptyFile) {
  EXPECT_EQ(Error("\n\n"),
            "bad.msh:1: error: empty file: expected a Gmsh mesh starting with $MeshFormat");
}

TEST_F(MeshGmshErrors, MissingMeshFormat) {
  EXPECT_EQ(Error(good22_.substr(good22_.find("$Nodes"))),
            "bad.msh:1: error: expected $MeshFormat as the first line of a Gmsh file, got "
            "'$Nodes'");
}

TEST_F(MeshGmshErrors, UnsupportedVersion) {
  EXPECT_EQ(Error(Replace(good22_, "2.2 0 8", "3.0 0 8")),
            "bad.msh:2: error: unsupported MSH version 3.0 (supported: 2.2 and 4.1; re-save "
            "with gmsh -save -format msh41)");
  EXPECT_EQ(Error(Replace(good41_, "4.1 0 8", "4 0 8")),
            "bad.msh:2: error: unsupported MSH version 4 (supported: 2.2 and 4.1; re-save "
            "with gmsh -save -format msh41)");
}

TEST_F(MeshGmshErrors, BadFileTypeAndDataSize) {
  EXPECT_EQ(Error(Replace(good22_, "2.2 0 8", "2.2 2 8")),
            "bad.msh:2: error: MSH file-type 2 must be 0 (ASCII) or 1 (binary)");
  EXPECT_EQ(Error(Replace(good22_, "2.2 0 8", "2.2 0 4")),
            "bad.msh:2: error: MSH data-size 4 is not supported (only 8)");
  EXPECT_EQ(Error(Replace(good22_, "2.2 0 8", "2.2 0")),
            "bad.msh:2: error: expected 'version file-type data-size' in $MeshFormat, got "
            "'2.2 0'");
}

TEST_F(MeshGmshErrors, MissingEndMeshFormat) {
  EXPECT_EQ(Error(Replace(good22_, "$EndMeshFormat\n", "")),
            "bad.msh:3: error: expected $EndMeshFormat, got '$PhysicalNames'");
}

TEST_F(MeshGmshErrors, MissingNodesSection) {
  const size_t a = good22_.find("$Nodes"), b = good22_.find("$Elements");
  EXPECT_EQ(Error(good22_.substr(0, a) + good22_.substr(b)),
            "bad.msh:9: error: $Elements comes before $Nodes");
  EXPECT_EQ(Error(good22_.substr(0, a)), "bad.msh: error: no $Nodes section in the file");
}

TEST_F(MeshGmshErrors, MissingElementsSection) {
  EXPECT_EQ(Error(good22_.substr(0, good22_.find("$Elements"))),
            "bad.msh: error: no $Elements section in the file");
}

TEST_F(MeshGmshErrors, NodeCountTooLarge) {
  EXPECT_EQ(Error(Replace(good22_, "$Nodes\n5\n", "$Nodes\n6\n")),
            "bad.msh:16: error: $Nodes declares 6 nodes but the section ends after 5");
}

TEST_F(MeshGmshErrors, NodeCountTooSmall) {
  EXPECT_EQ(Error(Replace(good22_, "$Nodes\n5\n", "$Nodes\n4\n")),
            "bad.msh:15: error: expected $EndNodes after the 4 nodes declared by $Nodes, got "
            "'50': the count in the section header is wrong or the section is not closed");
}

TEST_F(MeshGmshErrors, NegativeCount) {
  EXPECT_EQ(Error(Replace(good22_, "$Nodes\n5\n", "$Nodes\n-5\n")),
            "bad.msh:10: error: node count = -5 must not be negative");
}

TEST_F(MeshGmshErrors, ElementCountTooLarge) {
  EXPECT_EQ(Error(Replace(good22_, "$Elements\n6\n", "$Elements\n7\n")),
            "bad.msh:25: error: $Elements declares 7 elements but the section ends after 6");
}

TEST_F(MeshGmshErrors, MissingEndNodes) {
  EXPECT_EQ(Error(Replace(good22_, "$EndNodes\n", "")),
            "bad.msh:16: error: expected $EndNodes after the 5 nodes declared by $Nodes, got "
            "'$Elements': the count in the section header is wrong or the section is not "
            "closed");
}

TEST_F(MeshGmshErrors, FileEndsInsideSection) {
  EXPECT_EQ(Error(Replace(good22_, "$EndElements\n", "")),
            "bad.msh:25: error: section $Elements is not closed by $EndElements (the file ends)");
}

TEST_F(MeshGmshErrors, UnclosedSkippedSection) {
  EXPECT_EQ(Error(Replace(good22_, "$EndPhysicalNames\n", "")),
            "bad.msh:4: error: section $PhysicalNames is not closed by $EndPhysicalNames");
}

TEST_F(MeshGmshErrors, NonNumericCoordinate) {
  EXPECT_EQ(Error(Replace(good22_, "30 0 1 0", "30 0 abc 0")),
            "bad.msh:13: error: expected a number for the y coordinate of node 30, got 'abc'");
  EXPECT_EQ(Error(Replace(good22_, "30 0 1 0", "30 0 nan 0")),
            "bad.msh:13: error: the y coordinate of node 30 is not finite: 'nan'");
}

TEST_F(MeshGmshErrors, NonNumericTag) {
  EXPECT_EQ(Error(Replace(good22_, "5 4 2 8 1 10 20 30 40", "5 4 2 8 1 10 2x 30 40")),
            "bad.msh:23: error: expected an integer for node 2 of element 5, got '2x'");
}

TEST_F(MeshGmshErrors, DuplicateNodeTag) {
  EXPECT_EQ(Error(Replace(good22_, "30 0 1 0", "20 0 1 0")),
            "bad.msh:13: error: node tag 20 is defined twice in $Nodes");
}

TEST_F(MeshGmshErrors, UnknownNodeTag) {
  EXPECT_EQ(Error(Replace(good22_, "6 4 2 8 1 20 30 40 50", "6 4 2 8 1 20 30 40 99")),
            "bad.msh:24: error: element 6 refers to node tag 99, which is not in $Nodes");
}

TEST_F(MeshGmshErrors, WrongNodeCountOnElementLine) {
  EXPECT_EQ(Error(Replace(good22_, "6 4 2 8 1 20 30 40 50", "6 4 2 8 1 20 30 40")),
            "bad.msh:24: error: element 6 (4-node tetrahedron) lists 3 nodes, expected 4");
  EXPECT_EQ(Error(Replace(good22_, "6 4 2 8 1 20 30 40 50", "6 4 2 8 1 20 30 40 50 10")),
            "bad.msh:24: error: element 6 (4-node tetrahedron) lists more than 4 nodes");
}

TEST_F(MeshGmshErrors, UnsupportedElementType) {
  EXPECT_EQ(Error(Replace(good22_, "6 4 2 8 1 20 30 40 50", "6 11 2 8 1 20 30 40 50 1 2 3 4 5 6")),
            "bad.msh:24: error: element 6 is a 10-node tetrahedron (type 11): only linear "
            "tetrahedra (type 4) and triangles (type 2) are supported; mesh with "
            "Mesh.ElementOrder = 1 and tetrahedra only");
  EXPECT_EQ(Error(Replace(good22_, "6 4 2 8 1 20 30 40 50", "6 99 2 8 1 20 30 40 50")),
            "bad.msh:24: error: element 6 has unknown element type 99");
}

TEST_F(MeshGmshErrors, NoTetrahedra) {
  std::string text = Replace(good22_, "$Elements\n6\n", "$Elements\n4\n");
  text = Replace(text, "5 4 2 8 1 10 20 30 40\n", "");
  text = Replace(text, "6 4 2 8 1 20 30 40 50\n", "");
  EXPECT_EQ(Error(text), "bad.msh: error: the file has no tetrahedra");
}

TEST_F(MeshGmshErrors, DegenerateTetrahedron) {
  EXPECT_EQ(Error(Replace(good22_, "50 1 1 1", "50 0.5 0.5 0")),
            "bad.msh:24: error: element 6 (tetrahedron 1) is degenerate: volume 0 m^3 is below "
            "1e-10 times that of the regular tetrahedron on its longest edge (1.41421 m)");
  EXPECT_EQ(Error(Replace(good22_, "6 4 2 8 1 20 30 40 50", "6 4 2 8 1 20 30 40 20")),
            "bad.msh:24: error: element 6 (tetrahedron 1) is degenerate: it uses node 20 twice");
  // Fixing orientation does not excuse a degenerate element.
  MeshLoadOptions fix;
  fix.orientation = TetOrientation::kFix;
  EXPECT_NE(InputErrorOf([&] {
              ParseGmshMesh(Replace(good22_, "50 1 1 1", "50 0.5 0.5 0"), "bad.msh", fix);
            }).find("is degenerate"),
            std::string::npos);
}

TEST_F(MeshGmshErrors, SectionMarkerExpected) {
  EXPECT_EQ(Error(Replace(good22_, "$Nodes\n", "Nodes\n")),
            "bad.msh:9: error: expected a section marker such as $Nodes, got 'Nodes'");
  EXPECT_EQ(Error(Replace(good22_, "$Nodes\n", "$EndFoo\n$Nodes\n")),
            "bad.msh:9: error: unexpected $EndFoo without a matching section start");
}

TEST_F(MeshGmshErrors, Msh41BlockCounts) {
  EXPECT_EQ(Error(Replace(good41_, "$Nodes\n2 5 10 50", "$Nodes\n2 6 10 50")),
            "bad.msh:17: error: $Nodes declares 6 nodes but its 2 blocks hold 5");
  EXPECT_EQ(Error(Replace(good41_, "$Nodes\n2 5 10 50", "$Nodes\n3 5 10 50")),
            "bad.msh:30: error: $Nodes declares 3 entity blocks but the section ends after 2");
  EXPECT_EQ(Error(Replace(good41_, "3 1 0 4\n", "3 1 0 5\n")),
            "bad.msh:21: error: $Nodes declares 5 nodes but its blocks hold more");
  EXPECT_EQ(Error(Replace(good41_, "3 1 4 2\n", "3 1 4 3\n")),
            "bad.msh:40: error: $Elements declares 6 elements but its blocks hold more");
  EXPECT_EQ(Error(Replace(good41_, "6 20 30 40 50", "6 20 30 40 51")),
            "bad.msh:42: error: element 6 refers to node tag 51, which is not in $Nodes");
}

TEST_F(MeshGmshErrors, RepeatedSections) {
  const size_t a = good22_.find("$Nodes"), b = good22_.find("$Elements");
  const std::string nodes = good22_.substr(a, b - a);
  EXPECT_EQ(Error(good22_.substr(0, b) + nodes + good22_.substr(b)),
            "bad.msh:17: error: second $Nodes section (first at line 9)");
  EXPECT_EQ(Error(good22_ + good22_.substr(b)), "bad.msh:26: error: second $Elements section");
}

TEST_F(MeshGmshErrors, FileEndsWhereANumberWasExpected) {
  EXPECT_EQ(Error(good22_.substr(0, good22_.find("$Nodes") + 7)),
            "bad.msh:10: error: the file ends where the node count of $Nodes was expected");
}

TEST_F(MeshGmshErrors, CountLargerThanTheFile) {
  const std::string e = Error(Replace(good22_, "$Nodes\n5\n", "$Nodes\n500\n"));
  EXPECT_EQ(e.rfind("bad.msh:10: error: node count = 500 is more than the rest of the file can "
                    "hold (",
                    0),
            0u)
      << e;
}

TEST_F(MeshGmshErrors, Msh41BlockHeaders) {
  EXPECT_EQ(Error(Replace(good41_, "$Elements\n4 6 1 6", "$Elements\n4 7 1 7")),
            "bad.msh:32: error: $Elements declares 7 elements but its 4 blocks hold 6");
  EXPECT_EQ(Error(Replace(good41_, "3 1 4 2\n", "3 1 99 2\n")),
            "bad.msh:40: error: element block has unknown element type 99");
  EXPECT_EQ(Error(Replace(good41_, "3 1 0 4\n", "5 1 0 4\n")),
            "bad.msh:21: error: bad node block header: entity dimension 5, parametric 0");
}

TEST_F(MeshGmshErrors, NonManifoldMesh) {
  std::string text = Replace(good22_, "$Nodes\n5\n", "$Nodes\n6\n");
  text = Replace(text, "50 1 1 1\n", "50 1 1 1\n60 0.9 0.9 0.9\n");
  text = Replace(text, "$Elements\n6\n", "$Elements\n7\n");
  text = Replace(text, "$EndElements", "7 4 2 8 1 20 30 40 60\n$EndElements");
  EXPECT_EQ(Error(text),
            "bad.msh: error: face (1, 2, 3) is shared by more than two tetrahedra (0, 2 and "
            "another): the mesh is not a manifold");
}

TEST_F(MeshGmshErrors, BadOption) {
  MeshLoadOptions options;
  options.degenerate_ratio = -1;
  EXPECT_EQ(InputErrorOf([&] { ParseGmshMesh(good22_, "bad.msh", options); }),
            "bad.msh: error: degenerate_ratio = -1 must be >= 0");
}

TEST_F(MeshGmshErrors, BadBinaryHeaders) {
  std::string bytes = ReadText(DataDir() / "gmsh_cylinder_41_binary.msh");
  const size_t at = bytes.find("4.1 1 8\n") + 8;
  bytes.replace(at, 4, std::string("\2\0\0\0", 4));
  EXPECT_EQ(Error(bytes), "bad.msh:3: error: bad endianness check in a binary MSH file");
  // MSH 2.2 binary: the first element header claims more elements than declared.
  std::string b22 = ReadText(DataDir() / "gmsh_cylinder_22_binary.msh");
  const size_t count = b22.find("$Elements\n") + 10;
  const size_t header = b22.find('\n', count) + 1;
  b22.replace(header + 4, 4, std::string("\xff\xff\xff\x7f", 4));  // num-elm-follow
  const std::string e = Error(b22);
  EXPECT_NE(e.find(": error: bad binary element header: 2147483647 elements with 2 tags, with "
                   "396 of the declared 396 elements left"),
            std::string::npos)
      << e;
}

TEST_F(MeshGmshErrors, TruncatedBinary) {
  const std::string bytes = ReadText(DataDir() / "gmsh_cylinder_41_binary.msh");
  const std::string cut = bytes.substr(0, bytes.find("$EndNodes") - 100);
  const std::string e = Error(cut);
  EXPECT_NE(e.find("bad.msh:"), std::string::npos) << e;
  EXPECT_NE(e.find(": error: truncated binary data: the "), std::string::npos) << e;
  EXPECT_NE(e.find(" coordinate of node "), std::string::npos) << e;
  const std::string bytes22 = ReadText(DataDir() / "gmsh_cylinder_22_binary.msh");
  const std::string e22 = Error(bytes22.substr(0, bytes22.find("$EndElements") - 7));
  EXPECT_NE(e22.find(": error: truncated binary data: an element node needs 4 bytes"),
            std::string::npos)
      << e22;
}

TEST_F(MeshGmshErrors, BigEndianBinary) {
  std::string bytes = ReadText(DataDir() / "gmsh_cylinder_41_binary.msh");
  const size_t at = bytes.find("4.1 1 8\n") + 8;
  bytes.replace(at, 4, std::string("\0\0\0\1", 4));
  EXPECT_EQ(Error(bytes), "bad.msh:3: error: big-endian binary MSH files are not supported");
}

// Whatever the damage, a file is either read or refused with an InputError: never a crash, a
// huge allocation or another exception. Every prefix of the small files, prefixes of the binary
// ones, and deterministic byte corruptions.
void ExpectLoadsOrInputError(const std::string& bytes, const std::string& what) {
  try {
    ParseGmshMesh(bytes, "damaged.msh");
  } catch (const core::InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("damaged.msh", 0), 0u) << what << ": " << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": not an InputError: " << e.what();
  }
}

TEST(MeshGmshRobustness, TruncatedAndCorruptedFiles) {
  for (const char* name : {"two_tets_22.msh", "two_tets_41.msh"}) {
    const std::string text = ReadText(DataDir() / name);
    for (size_t n = 0; n < text.size(); ++n) {
      ExpectLoadsOrInputError(text.substr(0, n),
                              std::string(name) + " cut at " + std::to_string(n));
    }
  }
  unsigned state = 12345;  // a fixed LCG: the same corruptions on every run
  const auto next = [&] { return state = state * 1103515245u + 12345u; };
  for (const char* name : {"gmsh_cylinder_22_binary.msh", "gmsh_cylinder_41_binary.msh",
                           "gmsh_cylinder_41_ascii.msh"}) {
    const std::string bytes = ReadText(DataDir() / name);
    for (size_t n = 0; n < bytes.size(); n += 97) {
      ExpectLoadsOrInputError(bytes.substr(0, n),
                              std::string(name) + " cut at " + std::to_string(n));
    }
    for (int k = 0; k < 300; ++k) {
      std::string damaged = bytes;
      const size_t at = next() % damaged.size();
      damaged[at] = static_cast<char>(next() >> 8);
      ExpectLoadsOrInputError(damaged, std::string(name) + " byte " + std::to_string(at));
    }
  }
}

}  // namespace
}  // namespace pliant::fem
