// The hand drawn by the renderer from its kinematics (the hand's visual model): scenes/hand/
// hand_visual.xml at two motor configurations, each compared with its reference picture, and
// the two pictures must differ where the fingers moved. Refresh the references on purpose with
// PLIANT_UPDATE_REFERENCES=1 (then look at them).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "pliant/render/image_compare.h"
#include "pliant/render/image_io.h"

namespace {

namespace fs = std::filesystem;

std::string Snapshot(const std::string& name, const std::string& motors) {
  const fs::path out = fs::path(::testing::TempDir()) / (name + ".png");
  const std::string command = std::string(PLIANT_EXECUTABLE) + " run " PLIANT_SOURCE_DIR
                              "/scenes/hand/hand_visual.xml --steps 1 -q --set "
                              "'svh.motorPositions=" + motors + "' --snapshot " + out.string();
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  return out.string();
}

TEST(HandSnapshotTest, TwoConfigurationsMatchTheirReferencesAndDifferFromEachOther) {
  const std::string open = Snapshot("hand_open", "0 0 0 0 0 0 0 0 0");
  const std::string grasp = Snapshot("hand_grasp", "0.6 0.4 0.5 0.3 0.6 0.4 0.5 0.5 0.2");
  const auto a = pliant::render::ReadPng(open), b = pliant::render::ReadPng(grasp);
  const std::string refs = PLIANT_SOURCE_DIR "/tests/reference/images/";
  const auto ca = pliant::render::CheckAgainstReference(a, refs + "hand_open.png", ::testing::TempDir());
  EXPECT_TRUE(ca.passed) << ca.summary;
  const auto cb = pliant::render::CheckAgainstReference(b, refs + "hand_grasp.png", ::testing::TempDir());
  EXPECT_TRUE(cb.passed) << cb.summary;
  // Closing the hand moves the fingers over a large part of the picture.
  const auto between = pliant::render::CompareImages(a, b);
  EXPECT_GT(between.differing_fraction, 0.05) << between.summary;
}

}  // namespace
