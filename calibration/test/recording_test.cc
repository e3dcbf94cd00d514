// Recording v1 reader/writer: the three example recordings made by CalculiX (checked against
// their truth.json, which is an independent description of the same data), a write/read round
// trip, and one test per bad-input rule of spec/recording-v1.md with its message and line.
#include <gtest/gtest.h>

#include <unistd.h>

#include <fstream>
#include <functional>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "pliant/calibration/recording.h"
#include "pliant/core/error.h"
#include "pliant/fem/mesh_io.h"

namespace pliant::calibration {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path Examples() { return fs::path(PLIANT_DATA_DIR) / "example-recordings"; }

json ReadJson(const fs::path& f) {
  std::ifstream in(f);
  return json::parse(in);
}

std::string ReadText(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void WriteText(const fs::path& f, const std::string& text) {
  std::ofstream out(f, std::ios::binary);
  out << text;
}

// A writable copy of an example recording in a fresh temporary directory.
fs::path CopyExample(const std::string& name) {
  static int counter = 0;
  const fs::path dir = fs::temp_directory_path() /
                       ("pliant_recording_test_" + std::to_string(::getpid()) + "_" +
                        std::to_string(counter++)) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  for (const auto& e : fs::directory_iterator(Examples() / name)) {
    fs::copy_file(e.path(), dir / e.path().filename());
    fs::permissions(dir / e.path().filename(), fs::perms::owner_write, fs::perm_options::add);
  }
  return dir;
}

// Edits the copy's manifest (written with one value per line, as the examples are).
fs::path Edited(const std::function<void(json&)>& edit, const std::string& name = "control-cylinder") {
  const fs::path dir = CopyExample(name);
  json j = ReadJson(dir / "recording.json");
  edit(j);
  WriteText(dir / "recording.json", j.dump(1));
  return dir;
}

std::string ErrorOf(const fs::path& dir) {
  try {
    LoadRecording(dir);
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

// 1-based line of the first line of `dir/recording.json` that contains `needle`.
int LineOf(const fs::path& dir, const std::string& needle) {
  std::istringstream in(ReadText(dir / "recording.json"));
  std::string line;
  for (int n = 1; std::getline(in, line); ++n)
    if (line.find(needle) != std::string::npos) return n;
  return -1;
}

std::string Manifest(const fs::path& dir) { return (dir / "recording.json").string(); }

TEST(Recording, LoadsTheExamplesAsTheirTruthDescribesThem) {
  for (const std::string name : {"control-cylinder", "gravity-box", "patch-cylinder"}) {
    SCOPED_TRACE(name);
    const Recording rec = LoadRecording(Examples() / name);
    const json truth = ReadJson(Examples() / (name + ".truth.json"));
    EXPECT_EQ(rec.mesh.points.size(), truth["meshes"]["coarse"]["nodes"].get<std::size_t>());
    EXPECT_EQ(rec.mesh.tetrahedra.size(), truth["meshes"]["coarse"]["elements"].get<std::size_t>());
    ASSERT_EQ(rec.frames.size(), truth["frames"].size());
    EXPECT_EQ(rec.RestFrame(), 0);
    EXPECT_EQ(rec.gravity, Vec3(0, 0, -9.81));
    ASSERT_TRUE(rec.support.has_value());
    EXPECT_EQ(rec.support->normal, Vec3::UnitZ());
    ASSERT_TRUE(rec.camera.has_value());
    EXPECT_EQ(rec.camera->width, 640);
    EXPECT_EQ(rec.camera->fx, 525.0);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c)
        EXPECT_NEAR(rec.camera->X_WC.matrix()(r, c),
                    truth["camera"]["world_from_camera_true"][r][c].get<double>(), 1e-12);
    for (std::size_t i = 0; i < rec.frames.size(); ++i) {
      const Frame& f = rec.frames[i];
      const json& tf = truth["frames"][i];
      EXPECT_EQ(f.name, tf["name"].get<std::string>());
      EXPECT_EQ(f.time, tf["time"].get<double>());
      EXPECT_EQ(f.cloud.size(), tf["cloud"]["points"].get<std::size_t>());
      ASSERT_TRUE(f.cloud_file.has_value());
      EXPECT_TRUE(f.cloud_file->is_absolute());
      EXPECT_EQ(f.markers.size(), 3u);
      const double force = tf["force_N"].get<double>();
      if (force == 0) {
        EXPECT_TRUE(f.loads.empty());
        continue;
      }
      ASSERT_EQ(f.loads.size(), 1u);
      EXPECT_NEAR(f.loads[0].force.norm(), force, 1e-12 * force);
      EXPECT_EQ(f.loads[0].node_tag, truth["load"]["node_coarse"].get<long>());
      // The index maps back to the same tag, and the vertex is where the truth puts the load.
      EXPECT_EQ(rec.mesh.node_tags[f.loads[0].node], f.loads[0].node_tag);
      const json& lp = truth["load"]["point"];
      EXPECT_LT((rec.mesh.points[f.loads[0].node] -
                 Vec3(lp[0].get<double>(), lp[1].get<double>(), lp[2].get<double>()))
                    .norm(),
                1e-8);
    }
    // The clouds lie in the truth's crop box, mostly (outliers are shifted along the rays).
    const json& box = truth["camera"]["crop_box"];
    int inside = 0;
    for (const Vec3& p : rec.frames[0].cloud) {
      bool in = true;
      for (int a = 0; a < 3; ++a)
        in = in && p[a] >= box[0][a].get<double>() - 1e-6 && p[a] <= box[1][a].get<double>() + 1e-6;
      inside += in;
    }
    EXPECT_GT(inside, 0.98 * rec.frames[0].cloud.size());
  }
}

TEST(Recording, WriteThenLoadGivesTheSameData) {
  const Recording a = LoadRecording(Examples() / "control-cylinder");
  for (bool binary : {true, false}) {
    const fs::path dir = fs::temp_directory_path() /
                         ("pliant_recording_roundtrip_" + std::to_string(::getpid()) +
                          (binary ? "_bin" : "_ascii"));
    fs::remove_all(dir);
    WriteRecording(a, dir, binary);
    const Recording b = LoadRecording(dir);
    EXPECT_EQ(b.mesh.points, a.mesh.points);
    EXPECT_EQ(b.mesh.tetrahedra, a.mesh.tetrahedra);
    EXPECT_EQ(b.mesh.node_tags, a.mesh.node_tags);
    EXPECT_EQ(b.description, a.description);
    EXPECT_EQ(b.gravity, a.gravity);
    EXPECT_EQ(b.support->point, a.support->point);
    EXPECT_EQ(b.camera->X_WC.matrix(), a.camera->X_WC.matrix());
    ASSERT_TRUE(b.surface_file.has_value());
    ASSERT_EQ(b.frames.size(), a.frames.size());
    for (std::size_t i = 0; i < a.frames.size(); ++i) {
      EXPECT_EQ(b.frames[i].name, a.frames[i].name);
      EXPECT_EQ(b.frames[i].time, a.frames[i].time);
      EXPECT_EQ(b.frames[i].cloud, a.frames[i].cloud);  // bit-exact: doubles, %.17g
      ASSERT_EQ(b.frames[i].loads.size(), a.frames[i].loads.size());
      for (std::size_t k = 0; k < a.frames[i].loads.size(); ++k) {
        EXPECT_EQ(b.frames[i].loads[k].node, a.frames[i].loads[k].node);
        EXPECT_EQ(b.frames[i].loads[k].node_tag, a.frames[i].loads[k].node_tag);
        EXPECT_EQ(b.frames[i].loads[k].force, a.frames[i].loads[k].force);
      }
      ASSERT_EQ(b.frames[i].markers.size(), a.frames[i].markers.size());
      EXPECT_EQ(b.frames[i].markers[0].position, a.frames[i].markers[0].position);
    }
    fs::remove_all(dir);
  }
}

// ---- bad input: one test per rule, checking the file, the line and the field in the message.

TEST(RecordingBadInput, MissingDirectoryAndManifest) {
  EXPECT_EQ(ErrorOf("/nonexistent/rec"),
            "/nonexistent/rec: error: not a recording directory (it does not exist or is not a "
            "directory)");
  const fs::path dir = CopyExample("control-cylinder");
  fs::remove(dir / "recording.json");
  EXPECT_EQ(ErrorOf(dir), Manifest(dir) + ": error: missing: a v1 recording has its manifest in "
                                          "recording.json");
}

TEST(RecordingBadInput, InvalidJsonGivesTheLine) {
  const fs::path dir = CopyExample("control-cylinder");
  std::string text = ReadText(dir / "recording.json");
  const std::size_t at = text.find("\"time\": 10.0");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 12, "\"time\": 10.0.0");
  WriteText(dir / "recording.json", text);
  const int line = LineOf(dir, "10.0.0");
  EXPECT_NE(ErrorOf(dir).find(Manifest(dir) + ":" + std::to_string(line) + ": error: not valid JSON"),
            std::string::npos)
      << ErrorOf(dir);
}

TEST(RecordingBadInput, Format) {
  const fs::path dir = Edited([](json& j) { j["format"] = "pliant.recording/2"; });
  EXPECT_EQ(ErrorOf(dir), Manifest(dir) + ":" + std::to_string(LineOf(dir, "\"format\"")) +
                              ": error: format: 'pliant.recording/2' is not 'pliant.recording/1'");
  const fs::path dir2 = Edited([](json& j) { j.erase("format"); });
  EXPECT_EQ(ErrorOf(dir2), Manifest(dir2) + ":1: error: format: required field is missing");
}

TEST(RecordingBadInput, UnknownFieldIsNotIgnored) {
  // A misspelt optional field would silently drop data.
  const fs::path dir = Edited([](json& j) { j["frames"][1]["marker"] = j["frames"][1]["markers"]; });
  EXPECT_EQ(ErrorOf(dir), Manifest(dir) + ":" + std::to_string(LineOf(dir, "\"marker\":")) +
                              ": error: frames[1].marker: unknown field (v1 has: cloud, loads, "
                              "markers, name, time)");
}

TEST(RecordingBadInput, WrongTypes) {
  {
    const fs::path dir = Edited([](json& j) { j["frames"][2]["time"] = "20"; });
    EXPECT_EQ(ErrorOf(dir), Manifest(dir) + ":" + std::to_string(LineOf(dir, "\"20\"")) +
                                ": error: frames[2].time: expected a number, got a string");
  }
  {
    const fs::path dir = Edited([](json& j) { j["frames"][1]["loads"][0]["node"] = 1.5; });
    EXPECT_EQ(ErrorOf(dir), Manifest(dir) + ":" + std::to_string(LineOf(dir, "1.5")) +
                                ": error: frames[1].loads[0].node: expected an integer, got a "
                                "number");
  }
  {
    const fs::path dir = Edited([](json& j) { j["world"]["gravity"] = {0, -9.81}; });
    EXPECT_EQ(ErrorOf(dir), Manifest(dir) + ":" + std::to_string(LineOf(dir, "\"gravity\"")) +
                                ": error: world.gravity: expected an array of 3 numbers, got an "
                                "array of 2");
  }
  {
    const fs::path dir = Edited([](json& j) { j["frames"] = json::object(); });
    EXPECT_NE(ErrorOf(dir).find("error: frames: expected an array, got an object"), std::string::npos);
  }
}

TEST(RecordingBadInput, RequiredFields) {
  const std::vector<std::pair<std::function<void(json&)>, std::string>> cases = {
      {[](json& j) { j["object"].erase("mesh"); }, "object.mesh: required field is missing"},
      {[](json& j) { j["world"].erase("gravity"); }, "world.gravity: required field is missing"},
      {[](json& j) { j.erase("frames"); }, "frames: required field is missing"},
      {[](json& j) { j["frames"] = json::array(); }, "frames: a recording needs at least one frame"},
      {[](json& j) { j["frames"][0].erase("loads"); }, "frames[0].loads: required field is missing"},
      {[](json& j) { j["frames"][3].erase("name"); }, "frames[3].name: required field is missing"},
      {[](json& j) { j["frames"][1]["loads"][0].erase("force"); },
       "frames[1].loads[0].force: required field is missing"},
      {[](json& j) { j["camera"].erase("fy"); }, "camera.fy: required field is missing"},
      {[](json& j) { j["world"]["support"].erase("normal"); },
       "world.support.normal: required field is missing"},
  };
  for (const auto& [edit, message] : cases) {
    const fs::path dir = Edited(edit);
    const std::string error = ErrorOf(dir);
    EXPECT_EQ(error.rfind(Manifest(dir) + ":", 0), 0u) << error;
    EXPECT_NE(error.find(": error: " + message), std::string::npos) << error;
  }
}

TEST(RecordingBadInput, NonFiniteNumber) {
  // JSON has no NaN literal; an overflowing literal is how a non-finite number reaches a reader.
  const fs::path dir = CopyExample("control-cylinder");
  std::string text = ReadText(dir / "recording.json");
  const std::size_t at = text.find("-0.042283916561216515");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 21, "-1e999");
  WriteText(dir / "recording.json", text);
  EXPECT_EQ(ErrorOf(dir), Manifest(dir) + ":" + std::to_string(LineOf(dir, "-1e999")) +
                              ": error: frames[1].loads[0].force[2]: expected a finite number, got "
                              "-1e999");
}

TEST(RecordingBadInput, UnknownNodeTag) {
  const fs::path dir = Edited([](json& j) { j["frames"][1]["loads"][0]["node"] = 99999; });
  EXPECT_EQ(ErrorOf(dir), Manifest(dir) + ":" + std::to_string(LineOf(dir, "99999")) +
                              ": error: frames[1].loads[0].node: node tag 99999 is not in "
                              "object.msh");
  const fs::path dir2 = Edited([](json& j) { j["frames"][2]["markers"][1]["node"] = 0; });
  EXPECT_NE(ErrorOf(dir2).find("error: frames[2].markers[1].node: node tag 0 is not in object.msh"),
            std::string::npos);
}

TEST(RecordingBadInput, LoadPointMustBeTheNodesRestPosition) {
  const fs::path dir = Edited([](json& j) {
    j["frames"][1]["loads"][0]["point"][2] = j["frames"][1]["loads"][0]["point"][2].get<double>() - 0.001;
  });
  const std::string error = ErrorOf(dir);
  EXPECT_NE(error.find("error: frames[1].loads[0].point: "), std::string::npos) << error;
  EXPECT_NE(error.find("is not the rest position of node 1 in object.msh"), std::string::npos) << error;
  EXPECT_NE(error.find("0.001 m away"), std::string::npos) << error;
}

TEST(RecordingBadInput, FrameNamesUniqueAndTimesOrdered) {
  const fs::path dir = Edited([](json& j) { j["frames"][3]["name"] = "press-1"; });
  EXPECT_NE(ErrorOf(dir).find("error: frames[3].name: 'press-1' is already the name of frames[1]"),
            std::string::npos);
  const fs::path dir2 = Edited([](json& j) { j["frames"][2]["time"] = 5.0; });
  EXPECT_NE(ErrorOf(dir2).find("error: frames[2].time: frames must be in time order: 5 s is before "
                               "frames[1] at 10 s"),
            std::string::npos)
      << ErrorOf(dir2);
  const fs::path dir3 = Edited([](json& j) { j["frames"][0]["time"] = -1.0; });
  EXPECT_NE(ErrorOf(dir3).find("error: frames[0].time: must be >= 0 s"), std::string::npos);
  // Equal times are allowed: the same load observed twice.
  const fs::path dir4 = Edited([](json& j) { j["frames"][2]["time"] = 10.0; });
  EXPECT_NO_THROW(LoadRecording(dir4));
}

TEST(RecordingBadInput, SupportPlane) {
  const fs::path dir = Edited([](json& j) { j["world"]["support"]["normal"] = {0, 0, 2}; });
  EXPECT_EQ(ErrorOf(dir), Manifest(dir) + ":" + std::to_string(LineOf(dir, "\"normal\"")) +
                              ": error: world.support.normal: must be a unit vector, its length "
                              "is 2");
  const fs::path dir2 = Edited([](json& j) { j["world"]["support"]["type"] = "mesh"; });
  EXPECT_NE(ErrorOf(dir2).find("error: world.support.type: 'mesh' is not 'plane'"), std::string::npos);
  // A normal unit to within rounding is accepted (and made exactly unit).
  const fs::path dir3 = Edited([](json& j) { j["world"]["support"]["normal"] = {0, 0.6, 0.8000001}; });
  EXPECT_NEAR(LoadRecording(dir3).support->normal.norm(), 1.0, 1e-15);
}

TEST(RecordingBadInput, Camera) {
  const fs::path dir = Edited([](json& j) { j["camera"]["fx"] = -525.0; });
  EXPECT_EQ(ErrorOf(dir), Manifest(dir) + ":" + std::to_string(LineOf(dir, "\"fx\"")) +
                              ": error: camera.fx: must be > 0 (pixels), got -525");
  const fs::path dir2 = Edited([](json& j) { j["camera"]["width"] = 0; });
  EXPECT_NE(ErrorOf(dir2).find("error: camera.width: must be a positive pixel count, got 0"),
            std::string::npos);
  const fs::path dir3 = Edited([](json& j) { j["camera"]["world_from_camera"][0][0] = 1.1; });
  EXPECT_NE(ErrorOf(dir3).find("error: camera.world_from_camera: the upper-left 3x3 block is not a "
                               "rotation"),
            std::string::npos)
      << ErrorOf(dir3);
  const fs::path dir4 = Edited([](json& j) { j["camera"]["world_from_camera"][3][3] = 2.0; });
  EXPECT_NE(ErrorOf(dir4).find("error: camera.world_from_camera[3]: the last row of a rigid "
                               "transform must be [0, 0, 0, 1]"),
            std::string::npos);
  // A reflection is orthonormal but not a rotation.
  const fs::path dir5 = Edited([](json& j) {
    for (int c = 0; c < 3; ++c)
      j["camera"]["world_from_camera"][0][c] = -j["camera"]["world_from_camera"][0][c].get<double>();
  });
  EXPECT_NE(ErrorOf(dir5).find("det R = -1"), std::string::npos) << ErrorOf(dir5);
  const fs::path dir6 = Edited([](json& j) { j["camera"]["world_from_camera"][1].erase(3); });
  EXPECT_NE(ErrorOf(dir6).find("error: camera.world_from_camera[1]: expected 4 numbers, got 3"),
            std::string::npos);
}

TEST(RecordingBadInput, MissingFiles) {
  const fs::path dir = Edited([](json& j) { j["frames"][2]["cloud"] = "nope.ply"; });
  EXPECT_EQ(ErrorOf(dir), Manifest(dir) + ":" + std::to_string(LineOf(dir, "nope.ply")) +
                              ": error: frames[2].cloud: file 'nope.ply' does not exist in " +
                              dir.string());
  const fs::path dir2 = Edited([](json& j) { j["object"]["surface"] = "object.obj"; });
  EXPECT_NE(ErrorOf(dir2).find("error: object.surface: file 'object.obj' does not exist"),
            std::string::npos);
  const fs::path dir3 = Edited([](json& j) { j["object"]["mesh"] = "/etc/passwd"; });
  EXPECT_NE(ErrorOf(dir3).find("error: object.mesh: '/etc/passwd' is absolute"), std::string::npos);
}

TEST(RecordingBadInput, EmptyOrUnreadableCloud) {
  const fs::path dir = CopyExample("control-cylinder");
  WritePlyCloud(dir / "press-2.ply", {}, true);
  const std::string error = ErrorOf(dir);
  EXPECT_EQ(error.rfind(Manifest(dir) + ":" + std::to_string(LineOf(dir, "press-2.ply")) +
                            ": error: frames[2].cloud: " + (dir / "press-2.ply").string() +
                            ":4: error: empty cloud: 0 vertices",
                        0),
            0u)
      << error;
  // Truncated binary data.
  const fs::path dir2 = CopyExample("control-cylinder");
  const std::string ply = ReadText(dir2 / "press-3.ply");
  WriteText(dir2 / "press-3.ply", ply.substr(0, ply.size() - 5));
  EXPECT_NE(ErrorOf(dir2).find("truncated binary data: vertex 8991 of 8992, property y is past "
                               "the end of the file"),
            std::string::npos)
      << ErrorOf(dir2);
}

TEST(RecordingBadInput, InvertedTetrahedronNamesTheElement) {
  const fs::path dir = CopyExample("control-cylinder");
  fem::TetMesh mesh = fem::LoadGmshMesh(dir / "object.msh");
  std::swap(mesh.tetrahedra[17][1], mesh.tetrahedra[17][2]);
  fem::WriteGmshMesh(mesh, dir / "object.msh");
  const std::string error = ErrorOf(dir);
  EXPECT_EQ(error.rfind((dir / "object.msh").string() + ":", 0), 0u) << error;
  EXPECT_NE(error.find("invert"), std::string::npos) << error;
}

TEST(RecordingBadInput, DegenerateTetrahedron) {
  const fs::path dir = CopyExample("control-cylinder");
  fem::TetMesh mesh = fem::LoadGmshMesh(dir / "object.msh");
  mesh.tetrahedra[3][3] = mesh.tetrahedra[3][0];
  fem::WriteGmshMesh(mesh, dir / "object.msh");
  const std::string error = ErrorOf(dir);
  EXPECT_EQ(error.rfind((dir / "object.msh").string() + ":", 0), 0u) << error;
  EXPECT_NE(error.find("degenerate"), std::string::npos) << error;
}

}  // namespace
}  // namespace pliant::calibration
