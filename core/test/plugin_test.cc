// Plugin loading: search path, API version check, double loading, bad libraries.
#include <gtest/gtest.h>

#include <cstdlib>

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

TEST_F(PluginTest, SearchPathOrder) {
  const auto dirs = PluginSearchPath();
  ASSERT_GE(dirs.size(), 4u);
  EXPECT_EQ(dirs[0], "/nonexistent");
  EXPECT_EQ(dirs[1], PLIANT_TEST_PLUGIN_DIR);
  EXPECT_EQ(dirs.back(), PLIANT_INSTALL_LIBDIR);
}

}  // namespace
}  // namespace pliant::core
