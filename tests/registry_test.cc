// Every registered component, from core and every plugin built here, documents itself, and the
// committed component reference is the one the registry generates.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "pliant/core/plugin.h"
#include "pliant/core/registry.h"

namespace {

using pliant::core::ComponentRegistry;

std::string Output(const std::string& command) {
  std::string out;
  FILE* pipe = popen(command.c_str(), "r");
  std::array<char, 4096> buffer;
  while (std::size_t n = fread(buffer.data(), 1, buffer.size(), pipe)) out.append(buffer.data(), n);
  pclose(pipe);
  return out;
}

TEST(RegistryTest, EveryComponentAndFieldHasHelp) {
  // The same set `pliant components` shows: core plus every libpliant_*.so beside it.
  for (const char* plugin : {"example", "fem", "hand", "render", "inverse", "calibration"}) {
    try {
      pliant::core::LoadPlugin(plugin);
    } catch (const pliant::core::InputError&) {
      // a module not built (yet) in this tree
    }
  }
  const auto all = ComponentRegistry::Global().All();
  ASSERT_GE(all.size(), 5u);
  for (const auto* info : all) {
    EXPECT_FALSE(info->description.empty()) << info->class_name;
    EXPECT_FALSE(info->category.empty()) << info->class_name;
    auto c = info->create();
    ASSERT_NE(c, nullptr);
    for (const auto* f : c->fields()) {
      EXPECT_FALSE(f->help().empty()) << info->class_name << "." << f->name();
      EXPECT_TRUE(f->RangeViolation().empty())
          << info->class_name << "." << f->name() << ": default " << f->DefaultString()
          << " is out of its own range";
    }
    for (const auto* l : c->links()) EXPECT_FALSE(l->help().empty()) << info->class_name << "." << l->name();
  }
}

TEST(RegistryTest, ComponentReferenceIsUpToDate) {
  const std::string generated = Output(PLIANT_EXECUTABLE " components --markdown 2>/dev/null");
  std::ifstream in(PLIANT_SOURCE_DIR "/docs/components.md");
  std::stringstream committed;
  committed << in.rdbuf();
  EXPECT_EQ(generated, committed.str())
      << "docs/components.md is stale: regenerate it with "
         "`cmake --build build/<preset> --target docs-components`";
}

}  // namespace
