// The S5FH's index finger closing on the soft cylinder (scenes/contact/finger_cylinder.xml),
// drawn by the renderer before the finger touches and after it has pressed for 0.5 s: each
// picture against its reference, and the two must differ where the finger and the cylinder
// moved. The whole hand closed on the longer cylinder (hand_cylinder.xml) after 1 s. The references are change detectors (made by this code, looked at, not computed
// independently). Refresh them on purpose with PLIANT_UPDATE_REFERENCES=1.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "pliant/render/image_compare.h"
#include "pliant/render/image_io.h"

namespace {

namespace fs = std::filesystem;

std::string Snapshot(const std::string& name, int steps,
                     const std::string& scene = "finger_cylinder.xml") {
  const fs::path dir = fs::path(::testing::TempDir()) / "contact_snapshot";
  fs::create_directories(dir);
  const fs::path out = dir / (name + ".png");
  // From a folder of its own: the scene writes its CSV where it runs.
  const std::string command = "cd '" + dir.string() + "' && " + std::string(PLIANT_EXECUTABLE) +
                              " run " PLIANT_SOURCE_DIR "/scenes/contact/" + scene +
                              " --steps " + std::to_string(steps) + " -q --snapshot " +
                              out.string() + " 2>/dev/null";
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  return out.string();
}

TEST(ContactSnapshotTest, TheFingerPressingTheCylinderMatchesItsReferences) {
  const std::string before = Snapshot("finger_cylinder_start", 1);
  const std::string after = Snapshot("finger_cylinder_pressed", 20);
  const auto a = pliant::render::ReadPng(before), b = pliant::render::ReadPng(after);
  const std::string refs = PLIANT_SOURCE_DIR "/tests/reference/images/";
  const auto ca =
      pliant::render::CheckAgainstReference(a, refs + "finger_cylinder_start.png", ::testing::TempDir());
  EXPECT_TRUE(ca.passed) << ca.summary;
  const auto cb =
      pliant::render::CheckAgainstReference(b, refs + "finger_cylinder_pressed.png", ::testing::TempDir());
  EXPECT_TRUE(cb.passed) << cb.summary;
  const auto between = pliant::render::CompareImages(a, b);
  EXPECT_GT(between.differing_fraction, 0.02) << between.summary;
}

TEST(ContactSnapshotTest, TheWholeHandClosedOnTheCylinderMatchesItsReference) {
  const std::string closed = Snapshot("hand_cylinder_closed", 40, "hand_cylinder.xml");
  const auto c = pliant::render::CheckAgainstReference(
      pliant::render::ReadPng(closed),
      PLIANT_SOURCE_DIR "/tests/reference/images/hand_cylinder_closed.png", ::testing::TempDir());
  EXPECT_TRUE(c.passed) << c.summary;
}

}  // namespace
