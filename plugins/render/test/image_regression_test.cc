// A known scene renders to its reference image; a differently deformed one does not.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "pliant/render/image_compare.h"
#include "pliant/render/image_io.h"
#include "pliant/render/renderer.h"
#include "render_test_scenes.h"

namespace pliant::render {
namespace {

using testing::DataDir;
using testing::MakeReferenceCamera;
using testing::MakeReferenceScene;

constexpr double kReferenceTip = 0.02;  // metres

// No multisampling: edges then follow the GL sampling rules exactly, so llvmpipe and softpipe
// (and other CPUs) agree on them and the tolerance can stay tight.
RendererOptions RegressionOptions() { return RendererOptions{.msaa_samples = 1}; }

std::string FailureDir() { return (std::filesystem::current_path() / "render_failures").string(); }

TEST(RenderImageRegression, KnownSceneMatchesReference) {
  Renderer renderer(RegressionOptions());
  const Image8 image =
      renderer.RenderColor(MakeReferenceScene(kReferenceTip), MakeReferenceCamera());
  const ImageComparison result =
      CheckAgainstReference(image, DataDir() + "/beam_scene.png", FailureDir());
  EXPECT_TRUE(result.passed) << result.summary << "\nrenderer: " << renderer.gl_description();
}

TEST(RenderImageRegression, RenderingIsDeterministic) {
  Renderer renderer(RegressionOptions());
  const Scene scene = MakeReferenceScene(kReferenceTip);
  const Image8 a = renderer.RenderColor(scene, MakeReferenceCamera());
  const Image8 b = renderer.RenderColor(scene, MakeReferenceCamera());
  Renderer other(RegressionOptions());
  const Image8 c = other.RenderColor(scene, MakeReferenceCamera());
  EXPECT_EQ(a.pixels, b.pixels);
  EXPECT_EQ(a.pixels, c.pixels);
}

TEST(RenderImageRegression, DifferentlyDeformedSceneFailsComparison) {
  if (UpdateReferencesRequested()) GTEST_SKIP() << "references are being refreshed";
  Renderer renderer(RegressionOptions());
  const Image8 reference = ReadPng(DataDir() + "/beam_scene.png");
  // As if the Young's modulus were 2/3 of the true one: the tip deflects 1.5 times as much.
  const Image8 softer =
      renderer.RenderColor(MakeReferenceScene(1.5 * kReferenceTip), MakeReferenceCamera());
  const ImageComparison result = CompareImages(softer, reference);
  EXPECT_FALSE(result.passed) << result.summary;
  EXPECT_GT(result.differing_fraction, 0.01) << result.summary;
  // A 25% stiffer material (0.8 times the deflection) is caught too: the tolerance, which lets
  // llvmpipe and softpipe agree, is not blind to moderate changes.
  const Image8 stiffer =
      renderer.RenderColor(MakeReferenceScene(0.8 * kReferenceTip), MakeReferenceCamera());
  EXPECT_FALSE(CompareImages(stiffer, reference).passed);
}

TEST(RenderImageRegression, FailureWritesActualAndDiffImages) {
  if (UpdateReferencesRequested()) GTEST_SKIP() << "references are being refreshed";
  Renderer renderer(RegressionOptions());
  const Image8 wrong =
      renderer.RenderColor(MakeReferenceScene(1.5 * kReferenceTip), MakeReferenceCamera());
  const std::string dir = FailureDir() + "/forced";
  std::filesystem::remove_all(dir);
  const ImageComparison result = CheckAgainstReference(wrong, DataDir() + "/beam_scene.png", dir);
  ASSERT_FALSE(result.passed);
  EXPECT_TRUE(std::filesystem::exists(dir + "/beam_scene.actual.png"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/beam_scene.diff.png"));
  EXPECT_NE(result.summary.find("PLIANT_UPDATE_REFERENCES=1"), std::string::npos);
  const Image8 diff = ReadPng(dir + "/beam_scene.diff.png");
  EXPECT_EQ(diff.width, wrong.width);
}

TEST(RenderImageCompare, ThresholdAndFraction) {
  Image8 a(10, 10, 3, 100), b = a;
  EXPECT_TRUE(CompareImages(a, b).passed);
  EXPECT_EQ(CompareImages(a, b).max_difference, 0);
  b.at(3, 4)[1] = 100 + 16;  // exactly at the threshold: equal
  ImageComparison r = CompareImages(b, a, {16, 0.0});
  EXPECT_EQ(r.differing_pixels, 0);
  EXPECT_TRUE(r.passed);
  b.at(3, 4)[1] = 100 + 17;  // one pixel over: 1% differing
  r = CompareImages(b, a, {16, 0.0});
  EXPECT_EQ(r.differing_pixels, 1);
  EXPECT_DOUBLE_EQ(r.differing_fraction, 0.01);
  EXPECT_FALSE(r.passed);
  EXPECT_TRUE(CompareImages(b, a, {16, 0.01}).passed);
  // The diff marks that pixel red and no other.
  EXPECT_GT(r.diff.at(3, 4)[0], 128);
  EXPECT_EQ(r.diff.at(3, 4)[1], 0);
  EXPECT_EQ(r.diff.at(0, 0)[0], r.diff.at(0, 0)[1]);
}

TEST(RenderImageCompare, ShapeMismatchFails) {
  const ImageComparison r = CompareImages(Image8(10, 10, 3), Image8(10, 11, 3));
  EXPECT_FALSE(r.passed);
  EXPECT_FALSE(r.same_shape);
  EXPECT_NE(r.summary.find("10x11x3"), std::string::npos) << r.summary;
  EXPECT_FALSE(CompareImages(Image8(4, 4, 3), Image8(4, 4, 4)).passed);
}

TEST(RenderImageCompare, MissingReferenceSaysHowToCreateIt) {
  if (UpdateReferencesRequested()) GTEST_SKIP();
  const ImageComparison r =
      CheckAgainstReference(Image8(4, 4, 3), FailureDir() + "/does_not_exist.png", FailureDir());
  EXPECT_FALSE(r.passed);
  EXPECT_NE(r.summary.find("PLIANT_UPDATE_REFERENCES=1"), std::string::npos) << r.summary;
}

TEST(RenderImageCompare, UpdateModeWritesTheReference) {
  const std::string path = FailureDir() + "/update_mode/ref.png";
  std::filesystem::remove_all(FailureDir() + "/update_mode");
  const char* previous = std::getenv("PLIANT_UPDATE_REFERENCES");
  const std::string saved = previous ? previous : "";
  setenv("PLIANT_UPDATE_REFERENCES", "1", 1);
  Image8 image(5, 3, 3, 7);
  const ImageComparison r = CheckAgainstReference(image, path, FailureDir());
  if (previous) {
    setenv("PLIANT_UPDATE_REFERENCES", saved.c_str(), 1);
  } else {
    unsetenv("PLIANT_UPDATE_REFERENCES");
  }
  EXPECT_TRUE(r.passed);
  ASSERT_TRUE(std::filesystem::exists(path));
  EXPECT_EQ(ReadPng(path).pixels, image.pixels);
}

}  // namespace
}  // namespace pliant::render
