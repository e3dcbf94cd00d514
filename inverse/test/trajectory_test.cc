// Waypoint interpolation and the CSV reader's diagnostics.
#include "pliant/inverse/trajectory.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace pliant::inverse {
namespace {

std::string WriteFile(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / name;
  std::ofstream(path) << text;
  return path.string();
}

TEST(Trajectory, LinearBetweenWaypointsHeldOutside) {
  Waypoints w;
  w.times = {0.0, 1.0, 3.0};
  w.points = {{Eigen::Vector3d(0, 0, 0)}, {Eigen::Vector3d(1, 2, 3)}, {Eigen::Vector3d(1, 0, 3)}};
  EXPECT_TRUE(Interpolate(w, -1)[0].isApprox(Eigen::Vector3d(0, 0, 0)));
  EXPECT_TRUE(Interpolate(w, 0.25)[0].isApprox(Eigen::Vector3d(0.25, 0.5, 0.75)));
  EXPECT_TRUE(Interpolate(w, 1.0)[0].isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_TRUE(Interpolate(w, 2.5)[0].isApprox(Eigen::Vector3d(1, 0.5, 3)));
  EXPECT_TRUE(Interpolate(w, 9.0)[0].isApprox(Eigen::Vector3d(1, 0, 3)));
}

TEST(Trajectory, CsvWithHeaderAndComments) {
  const std::string path = WriteFile("pliant_traj_ok.csv",
                                     "t,x0,y0,z0,x1,y1,z1\n# comment\n0, 0 0 0, 1 1 1\n"
                                     "2, 2 0 0, 1 1 3\n");
  const Waypoints w = ReadWaypointsCsv(path);
  ASSERT_EQ(w.times.size(), 2u);
  EXPECT_EQ(w.points_per_waypoint(), 2);
  EXPECT_TRUE(Interpolate(w, 1.0)[1].isApprox(Eigen::Vector3d(1, 1, 2)));
}

TEST(Trajectory, BadCsvNamesFileAndLine) {
  auto message = [](const std::string& text) {
    const std::string path = WriteFile("pliant_traj_bad.csv", text);
    try {
      ReadWaypointsCsv(path);
    } catch (const core::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("0 0 0 0\n1 1 1 x\n").find("pliant_traj_bad.csv:2: error: waypoint"),
            std::string::npos)
      << message("0 0 0 0\n1 1 1 x\n");
  EXPECT_NE(message("0 0 0 0\n1 1 1\n").find(":2: error: waypoint has 3 columns"),
            std::string::npos)
      << message("0 0 0 0\n1 1 1\n");
  EXPECT_NE(message("0 0 0 0\n0 1 1 1\n").find(":2: error: waypoint time 0 does not increase"),
            std::string::npos)
      << message("0 0 0 0\n0 1 1 1\n");
  EXPECT_NE(message("# nothing\n").find("has no waypoint"), std::string::npos);
  try {
    ReadWaypointsCsv("/nonexistent/traj.csv");
    FAIL();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot read waypoint file"), std::string::npos);
  }
}

}  // namespace
}  // namespace pliant::inverse
