// Fuzzes Scene::LoadString + Init + a few steps: any input may be refused with InputError,
// nothing may crash, hang or leak. Includes resolve inside a scratch folder seeded with a
// few files, so <include> paths are exercised too.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "pliant/core/field_monitor.h"
#include "pliant/core/scene.h"

namespace {
const std::string& ScratchDir() {
  static const std::string dir = [] {
    auto d = std::filesystem::temp_directory_path() / "pliant_fuzz";
    std::filesystem::create_directories(d);
    std::ofstream(d / "a.xml") << "<Node name='a'><include href='b.xml'/></Node>";
    std::ofstream(d / "b.xml") << "<Node name='b'><FieldMonitor fields='x.y' file='/dev/null'/></Node>";
    std::ofstream(d / "c.xml") << "<Node name='c'><include href='c.xml'/></Node>";
    return d.string();
  }();
  return dir;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string xml(reinterpret_cast<const char*>(data), size);
  try {
    auto scene = pliant::core::Scene::LoadString(xml, "fuzz.xml", ScratchDir());
    // Never let a fuzzed scene write files: monitors write to /dev/null.
    scene->root()->ForEachComponent([](pliant::core::Component& c) {
      if (auto* m = dynamic_cast<pliant::core::FieldMonitor*>(&c)) m->file.set("/dev/null");
    });
    scene->Init();
    for (int i = 0; i < 3; ++i) scene->Step();
    scene->Reset();
  } catch (const pliant::core::InputError&) {
    // refused with a message: fine
  }
  return 0;
}
