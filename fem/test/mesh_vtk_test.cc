// VTK legacy unstructured-grid loader: 4.2 and 5.1 layouts, round trip, every error message.
#include <gtest/gtest.h>

#include "mesh_test_util.h"
#include "pliant/fem/mesh_io.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::fem {
namespace {

using testing::DataDir;
using testing::InputErrorOf;
using testing::ReadText;
using testing::Replace;

void ExpectTwoTets(const TetMesh& m) {
  ASSERT_EQ(m.points.size(), 5u);
  EXPECT_EQ(m.points[2], Vec3(0, 1, 0));
  EXPECT_EQ(m.points[4], Vec3(1, 1, 1));
  EXPECT_TRUE(m.node_tags.empty()) << "VTK has no node tags";
  EXPECT_EQ(m.tetrahedra, (std::vector<Tetra>{{0, 1, 2, 3}, {1, 2, 3, 4}}));
  EXPECT_EQ(m.triangles, (std::vector<Triangle>{{0, 2, 1}, {0, 1, 3}}));
}

TEST(MeshVtk, Legacy42) {
  MeshLoadReport report;
  const TetMesh m = LoadVtkMesh(DataDir() / "two_tets_42.vtk", {}, &report);
  EXPECT_EQ(report.format, "vtk 4.2 ascii");
  ExpectTwoTets(m);
  EXPECT_EQ(report.skipped_elements, 1);  // the vertex cell
  EXPECT_EQ(report.reoriented_triangles, std::vector<int>{1});
  EXPECT_EQ(NodeTagMap(m).At(5), 4) << "implied tags are index + 1";
}

TEST(MeshVtk, Vtk51OffsetsConnectivity) {
  MeshLoadReport report;
  const TetMesh m = LoadVtkMesh(DataDir() / "two_tets_51.vtk", {}, &report);
  EXPECT_EQ(report.format, "vtk 5.1 ascii");
  ExpectTwoTets(m);
}

TEST(MeshVtk, DispatchByExtension) {
  ExpectTwoTets(LoadTetMesh(DataDir() / "two_tets_42.vtk"));
  EXPECT_EQ(LoadTetMesh(DataDir() / "two_tets_22.msh").node_tags.size(), 5u);
  EXPECT_EQ(InputErrorOf([] { LoadTetMesh("mesh.off"); }),
            "mesh.off: error: unknown volume mesh extension '.off' (supported: .msh Gmsh "
            "2.2/4.1, .vtk legacy VTK)");
}

TEST(MeshVtk, RoundTripRecordingMesh) {
  TetMesh original = LoadGmshMesh(testing::RecordingsDir() / "control-cylinder" / "object.msh");
  const auto file = testing::ScratchDir("vtk_round_trip") / "object.vtk";
  WriteVtkMesh(original, file);
  const TetMesh back = LoadVtkMesh(file);
  original.node_tags.clear();
  testing::ExpectSameMesh(back, original);
}

class MeshVtkErrors : public ::testing::Test {
 protected:
  std::string good_ = ReadText(DataDir() / "two_tets_42.vtk");
  std::string good51_ = ReadText(DataDir() / "two_tets_51.vtk");
  static std::string Error(const std::string& text) {
    return InputErrorOf([&] { ParseVtkMesh(text, "bad.vtk"); });
  }
};

TEST_F(MeshVtkErrors, MissingFile) {
  EXPECT_EQ(InputErrorOf([] { LoadVtkMesh("/nonexistent/a.vtk"); }),
            "/nonexistent/a.vtk: error: cannot open mesh file: No such file or directory");
}

TEST_F(MeshVtkErrors, NotVtk) {
  EXPECT_EQ(Error(Replace(good_, "# vtk DataFile", "# VTK file")),
            "bad.vtk:1: error: expected '# vtk DataFile Version x.y' as the first line of a VTK "
            "file");
}

TEST_F(MeshVtkErrors, UnsupportedVersion) {
  EXPECT_EQ(Error(Replace(good_, "Version 4.2", "Version 6.0")),
            "bad.vtk:1: error: unsupported VTK file version '6.0' (supported: 1.0 to 4.2 and "
            "5.1)");
}

TEST_F(MeshVtkErrors, Binary) {
  EXPECT_EQ(Error(Replace(good_, "ASCII", "BINARY")),
            "bad.vtk:3: error: binary legacy VTK is not supported: save the file as ASCII");
}

TEST_F(MeshVtkErrors, NotUnstructuredGrid) {
  EXPECT_EQ(Error(Replace(good_, "UNSTRUCTURED_GRID", "POLYDATA")),
            "bad.vtk:4: error: only DATASET UNSTRUCTURED_GRID is supported, got POLYDATA");
}

TEST_F(MeshVtkErrors, PointCountTooLarge) {
  EXPECT_EQ(Error(Replace(good_, "POINTS 5", "POINTS 6")),
            "bad.vtk:9: error: POINTS declares 6 points but CELLS follows after 5");
}

TEST_F(MeshVtkErrors, NonNumericCoordinate) {
  EXPECT_EQ(Error(Replace(good_, "0 1 0\n", "0 x 0\n")),
            "bad.vtk:7: error: expected a number for coordinate y of point 2, got 'x'");
}

TEST_F(MeshVtkErrors, CellListSize) {
  EXPECT_EQ(Error(Replace(good_, "CELLS 5 20", "CELLS 5 21")),
            "bad.vtk:9: error: CELLS declares a list size of 21 but its 5 cells use 20");
}

TEST_F(MeshVtkErrors, CellCountTooLarge) {
  EXPECT_EQ(Error(Replace(good_, "CELLS 5 20", "CELLS 6 20")),
            "bad.vtk:15: error: CELLS declares 6 cells but CELL_TYPES follows after 5");
}

TEST_F(MeshVtkErrors, CellTypeCount) {
  EXPECT_EQ(Error(Replace(good_, "CELL_TYPES 5\n10 10 5 5 1", "CELL_TYPES 4\n10 10 5 5")),
            "bad.vtk:15: error: CELL_TYPES lists 4 types but CELLS has 5 cells");
}

TEST_F(MeshVtkErrors, PointIndexOutOfRange) {
  EXPECT_EQ(Error(Replace(good_, "4 1 2 3 4", "4 1 2 3 7")),
            "bad.vtk:11: error: cell 1 refers to point 7, but POINTS has 5 points (indices 0 to "
            "4)");
}

TEST_F(MeshVtkErrors, UnsupportedCellType) {
  EXPECT_EQ(Error(Replace(good_, "10 10 5 5 1", "24 10 5 5 1")),
            "bad.vtk:10: error: cell 0 is a quadratic tetrahedron (VTK type 24): only tetrahedra "
            "(10) and triangles (5) are supported");
}

TEST_F(MeshVtkErrors, WrongPointCountForType) {
  EXPECT_EQ(Error(Replace(good_, "10 10 5 5 1", "10 10 10 5 1")),
            "bad.vtk:12: error: cell 2 (tetrahedron) has 3 points, expected 4");
}

TEST_F(MeshVtkErrors, MissingSections) {
  const size_t types = good_.find("CELL_TYPES"), data = good_.find("POINT_DATA");
  EXPECT_EQ(Error(good_.substr(0, types) + good_.substr(data)),
            "bad.vtk: error: no CELL_TYPES section in the file");
  EXPECT_EQ(Error(good_.substr(0, good_.find("CELLS"))),
            "bad.vtk: error: no CELLS section in the file");
  const size_t points = good_.find("POINTS"), cells = good_.find("CELLS");
  EXPECT_EQ(Error(good_.substr(0, points) + good_.substr(cells)),
            "bad.vtk: error: no POINTS section in the file");
}

TEST_F(MeshVtkErrors, UnexpectedKeyword) {
  EXPECT_EQ(Error(Replace(good_, "CELLS 5 20", "LINES 5 20")),
            "bad.vtk:9: error: unexpected keyword 'LINES' in an UNSTRUCTURED_GRID (expected "
            "POINTS, CELLS, CELL_TYPES, POINT_DATA or CELL_DATA)");
}

TEST_F(MeshVtkErrors, InvertedCell) {
  EXPECT_EQ(Error(Replace(good_, "4 1 2 3 4", "4 1 3 2 4")),
            "bad.vtk:11: error: cell 1 (tetrahedron 1) is inverted: signed volume -0.333333 m^3 "
            "< 0 (vertices must satisfy det[p1 - p0, p2 - p0, p3 - p0] > 0); load with "
            "orientation = fix to reorder its vertices");
}

TEST_F(MeshVtkErrors, HeaderLines) {
  EXPECT_EQ(Error("# vtk DataFile Version 4.2\n"),
            "bad.vtk:2: error: the file ends before the title line");
  EXPECT_EQ(Error(Replace(good_, "ASCII", "ascii")),
            "bad.vtk:3: error: expected ASCII on line 3, got 'ascii'");
  EXPECT_EQ(Error(Replace(good_, "DATASET UNSTRUCTURED_GRID", "DATA UNSTRUCTURED_GRID")),
            "bad.vtk:4: error: expected DATASET, got 'DATA'");
}

TEST_F(MeshVtkErrors, PointsSection) {
  EXPECT_EQ(Error(Replace(good_, "POINTS 5 double", "POINTS 5 quad")),
            "bad.vtk:5: error: unknown POINTS data type 'quad'");
  const size_t cells = good_.find("CELLS");
  EXPECT_EQ(Error(good_.substr(0, cells) + good_.substr(good_.find("POINTS"))),
            "bad.vtk:9: error: second POINTS section");
  const std::string e = Error(Replace(good_, "POINTS 5", "POINTS 500"));
  EXPECT_EQ(e.rfind("bad.vtk:5: error: the point count = 500 is more than the rest of the file "
                    "can hold (",
                    0),
            0u)
      << e;
}

TEST_F(MeshVtkErrors, FieldData) {
  // A dataset-level FIELD block (e.g. TIME) is skipped; a truncated one is an error.
  const std::string field = "DATASET UNSTRUCTURED_GRID\nFIELD FieldData 1\nTIME 1 1 double\n";
  ExpectTwoTets(
      ParseVtkMesh(Replace(good_, "DATASET UNSTRUCTURED_GRID\n", field + "0.5\n"), "field.vtk"));
  EXPECT_EQ(Error(good_.substr(0, good_.find("DATASET")) + field),
            "bad.vtk:7: error: the file ends where a field value was expected");
}

TEST_F(MeshVtkErrors, CellPointCount) {
  EXPECT_EQ(Error(Replace(good_, "CELLS 5 20\n4 0 1 2 3", "CELLS 5 20\n0 0 1 2 3")),
            "bad.vtk:10: error: cell 0 has 0 points");
}

TEST_F(MeshVtkErrors, Vtk51Layout) {
  EXPECT_EQ(Error(Replace(good51_, "0 4 8 11 14", "0 8 4 11 14")),
            "bad.vtk:10: error: OFFSETS decrease at cell 1");
  EXPECT_EQ(Error(Replace(good51_, "CONNECTIVITY vtktypeint64", "CONNECT vtktypeint64")),
            "bad.vtk:13: error: expected CONNECTIVITY, got 'CONNECT'");
}

TEST_F(MeshVtkErrors, Vtk51Offsets) {
  EXPECT_EQ(Error(Replace(good51_, "0 4 8 11 14", "0 4 8 11 13")),
            "bad.vtk:12: error: OFFSETS must start at 0 and end at the connectivity size 14, got "
            "0 and 13");
  EXPECT_EQ(Error(Replace(good51_, "OFFSETS vtktypeint64", "OFFSET vtktypeint64")),
            "bad.vtk:11: error: expected OFFSETS, got 'OFFSET'");
}

TEST(MeshVtkRobustness, TruncatedAndCorruptedFiles) {
  unsigned state = 777;
  const auto next = [&] { return state = state * 1103515245u + 12345u; };
  for (const char* name : {"two_tets_42.vtk", "two_tets_51.vtk"}) {
    const std::string text = ReadText(DataDir() / name);
    for (size_t n = 0; n <= text.size(); ++n) {
      for (int variant = 0; variant < 4; ++variant) {
        std::string damaged = text.substr(0, n);
        if (variant > 0 && !damaged.empty()) {
          damaged[next() % damaged.size()] = "9-x\n$ 1e999"[next() % 11];
        }
        try {
          ParseVtkMesh(damaged, "damaged.vtk");
        } catch (const core::InputError& e) {
          EXPECT_EQ(std::string(e.what()).rfind("damaged.vtk", 0), 0u) << e.what();
        } catch (const std::exception& e) {
          ADD_FAILURE() << name << " cut at " << n << ": not an InputError: " << e.what();
        }
      }
    }
  }
}

}  // namespace
}  // namespace pliant::fem
