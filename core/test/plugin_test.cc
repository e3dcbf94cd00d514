// Plugin loading: search path, API version check, double loading, bad libraries.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "pliant/core/plugin.h"
#include "pliant/core/scene.h"

namespace pliant::core {
namespace {

class PluginTest : public ::testing::Test {
 protected:
  void SetUp() override { setenv("PLIANT_PLUGIN_PATH", "/nonexistent:" PLIANT_TEST_PLUGIN_DIR, 1); }
};

std::string ErrorOf(const std::string& name) {
  try {
    LoadPlugin(name, {"p.xml", 4});
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST_F(PluginTest, LoadsFromThePluginPathAndRegistersComponents) {
  const LoadedPlugin& p = LoadPlugin("testplugin_good");
  EXPECT_EQ(p.name, "testplugin_good");
  EXPECT_EQ(p.version, "2.3.4");
  EXPECT_NE(p.path.find("libtestplugin_good.so"), std::string::npos);
  const ComponentInfo* info = ComponentRegistry::Global().Find("GoodThing");
  ASSERT_NE(info, nullptr);
  EXPECT_EQ(info->plugin, "testplugin_good");
  EXPECT_EQ(info->category, "Test");
  // Loading it again, by name or from a scene, is harmless.
  EXPECT_EQ(&LoadPlugin("testplugin_good"), &p);
  auto scene = Scene::LoadString(
      "<Node><RequiredPlugin name='testplugin_good'/><RequiredPlugin name='testplugin_good'/>"
      "<GoodThing name='g' size='2'/></Node>");
  scene->Init();
  EXPECT_EQ(scene->FindField("g.size")->ValueString(), "2");
  EXPECT_EQ(scene->FindField("testplugin_good.pluginVersion")->ValueString(), "2.3.4");
}

TEST_F(PluginTest, RefusesAnotherApiVersionNamingBoth) {
  const std::string e = ErrorOf("testplugin_bad_api");
  EXPECT_NE(e.find("p.xml:4: error: plugin 'testplugin_bad_api' ("), std::string::npos) << e;
  EXPECT_NE(e.find("was built against plugin API version 42, but this Pliant has plugin API "
                   "version 1: rebuild the plugin against it"),
            std::string::npos)
      << e;
}

TEST_F(PluginTest, RefusesALibraryWithoutEntryPoint) {
  const std::string e = ErrorOf("testplugin_no_entry");
  EXPECT_NE(e.find("has no entry point pliant_plugin_info(): is it a Pliant plugin"),
            std::string::npos)
      << e;
}

TEST_F(PluginTest, NotFoundListsWhereItLooked) {
  const std::string e = ErrorOf("nosuchplugin");
  EXPECT_EQ(e.rfind("p.xml:4: error: plugin 'nosuchplugin' not found; looked for:\n"
                    "  /nonexistent/libpliant_nosuchplugin.so\n", 0), 0u) << e;
  EXPECT_NE(e.find("(set PLIANT_PLUGIN_PATH to add folders)"), std::string::npos);
}

// The marker plugin's constructor writes this file when its library is opened.
class PluginPathTest : public PluginTest {
 protected:
  void SetUp() override {
    PluginTest::SetUp();
    unsetenv("PLIANT_ALLOW_PLUGIN_PATHS");
    AllowPluginPaths(false);
    marker_ = std::filesystem::path(::testing::TempDir()) /
              ("pliant_marker_" +
               std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::remove(marker_);
    setenv("PLIANT_TEST_PLUGIN_MARKER", marker_.c_str(), 1);
  }
  void TearDown() override {
    AllowPluginPaths(false);
    unsetenv("PLIANT_ALLOW_PLUGIN_PATHS");
    std::filesystem::remove(marker_);
  }
  bool ConstructorRan() const { return std::filesystem::exists(marker_); }
  // A library's constructors run once per process: when the whole test program runs in one
  // process, a test after the first load cannot see them run (ctest runs each test alone).
  static bool MarkerLoaded() {
    for (const LoadedPlugin& p : LoadedPlugins())
      if (p.name == "testplugin_marker") return true;
    return false;
  }
  static std::string SceneError(const std::string& xml, const std::string& base_dir = "") {
    try {
      Scene::LoadString(xml, "lab.xml", base_dir);
    } catch (const InputError& e) {
      return e.what();
    }
    return "(no error)";
  }
  std::filesystem::path marker_;
};

const std::string kMarkerFile = PLIANT_TEST_PLUGIN_DIR "/libtestplugin_marker.so";

TEST_F(PluginPathTest, AScenePathIsRefusedBeforeTheLibraryIsOpened) {
  const std::string e =
      SceneError("<Node>\n  <RequiredPlugin name='" + kMarkerFile + "'/>\n</Node>\n");
  EXPECT_EQ(e.rfind("lab.xml:2: error: RequiredPlugin: name = '" + kMarkerFile +
                        "' is a file path; a scene names a plugin by its name, found on the "
                        "plugin search path, because loading a library runs its code. Write "
                        "name='testplugin_marker' and add " PLIANT_TEST_PLUGIN_DIR
                        " to PLIANT_PLUGIN_PATH, or, if you trust this scene, allow plugin paths "
                        "with --allow-plugin-path or PLIANT_ALLOW_PLUGIN_PATHS=1",
                    0),
            0u)
      << e;
  EXPECT_FALSE(ConstructorRan());
  // Every form of path: relative, with an extension, a bare file name, a Windows separator.
  for (const char* name : {"./libtestplugin_marker.so", "libtestplugin_marker.so",
                           "../test-plugins/libtestplugin_marker", "plugins\\marker"}) {
    const std::string refused = SceneError(
        std::string("<Node><RequiredPlugin name='") + name + "'/></Node>", PLIANT_TEST_PLUGIN_DIR);
    EXPECT_NE(refused.find("is a file path"), std::string::npos) << name << ": " << refused;
    EXPECT_NE(refused.find("--allow-plugin-path or PLIANT_ALLOW_PLUGIN_PATHS=1"),
              std::string::npos)
        << refused;
  }
  EXPECT_FALSE(ConstructorRan());
  // The environment variable must be exactly 1.
  setenv("PLIANT_ALLOW_PLUGIN_PATHS", "yes", 1);
  EXPECT_NE(SceneError("<Node><RequiredPlugin name='" + kMarkerFile + "'/></Node>")
                .find("is a file path"),
            std::string::npos);
  EXPECT_FALSE(ConstructorRan());
}

TEST_F(PluginPathTest, APathLoadsWhenTheUserAllowsIt) {
  AllowPluginPaths(true);
  const bool fresh = !MarkerLoaded();
  auto scene = Scene::LoadString(
      "<Node><RequiredPlugin name='" + kMarkerFile + "'/><MarkerThing name='m'/></Node>");
  EXPECT_TRUE(ConstructorRan() || !fresh);
  // The component is called by the plugin's own name, not by the path.
  EXPECT_EQ(scene->FindField("testplugin_marker.pluginVersion")->ValueString(), "0.1.0");
  EXPECT_NE(scene->FindField("testplugin_marker.pluginPath")->ValueString().find(
                "libtestplugin_marker.so"),
            std::string::npos);
}

TEST_F(PluginPathTest, TheEnvironmentVariableAllowsPaths) {
  setenv("PLIANT_ALLOW_PLUGIN_PATHS", "1", 1);
  EXPECT_TRUE(PluginPathsAllowed());
  const bool fresh = !MarkerLoaded();
  Scene::LoadString("<Node><RequiredPlugin name='" + kMarkerFile + "'/></Node>");
  EXPECT_TRUE(ConstructorRan() || !fresh);
}

TEST_F(PluginPathTest, AnAllowedRelativePathIsRelativeToTheScene) {
  AllowPluginPaths(true);
  auto scene = Scene::LoadString("<Node><RequiredPlugin name='./libtestplugin_good.so'/></Node>",
                                 "lab.xml", PLIANT_TEST_PLUGIN_DIR);
  EXPECT_EQ(scene->FindField("testplugin_good.pluginVersion")->ValueString(), "2.3.4");
  const std::string missing =
      SceneError("<Node><RequiredPlugin name='./libtestplugin_good.so'/></Node>", "/nonexistent");
  EXPECT_EQ(missing.rfind("lab.xml:1: error: plugin './libtestplugin_good.so' not found; looked "
                          "for:\n  /nonexistent/./libtestplugin_good.so",
                          0),
            0u)
      << missing;
}

TEST_F(PluginPathTest, APlainNameLoadsFromTheSearchPath) {
  const bool fresh = !MarkerLoaded();
  auto scene = Scene::LoadString("<Node><RequiredPlugin name='testplugin_marker'/></Node>");
  EXPECT_TRUE(ConstructorRan() || !fresh);
  EXPECT_EQ(scene->FindField("testplugin_marker.pluginVersion")->ValueString(), "0.1.0");
}

TEST_F(PluginPathTest, TheCommandLineIsTrusted) {
  const bool fresh = !MarkerLoaded();
  EXPECT_EQ(LoadPlugin(kMarkerFile, {"--plugin"}, {.trusted = true}).name, "testplugin_marker");
  EXPECT_TRUE(ConstructorRan() || !fresh);
}

TEST_F(PluginTest, SearchPathOrder) {
  const auto dirs = PluginSearchPath();
  ASSERT_GE(dirs.size(), 4u);
  EXPECT_EQ(dirs[0], "/nonexistent");
  EXPECT_EQ(dirs[1], PLIANT_TEST_PLUGIN_DIR);
  EXPECT_EQ(dirs.back(), PLIANT_INSTALL_LIBDIR);
}

}  // namespace
}  // namespace pliant::core
