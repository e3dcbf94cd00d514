// Plugins: shared libraries with one C entry point, loaded by <RequiredPlugin name="..."/>.
//
// In exactly one .cc of the plugin:
//   PLIANT_PLUGIN("example", "1.0.0", "A damped oscillator, as an example of a plugin");
// and register its components with PLIANT_REGISTER_COMPONENT in their own .cc files.
//
// The host finds `lib pliant_<name>.so` (or `lib<name>.so`, `<name>.so`) on PLIANT_PLUGIN_PATH
// (colon-separated), then beside the executable (its folder and ../lib), then in the install
// prefix. It calls `pliant_plugin_info()`, refuses a plugin built against another plugin API
// version (naming both), and only then lets it register its components. Loading a plugin twice
// is harmless.
//
// Trust: loading a library runs its code (its constructors run inside dlopen, before any
// check). A scene therefore names plugins only by name, resolved in the search path above, which
// the user controls; a file path (anything with '/', '\\' or '.') is refused unless the user
// allowed paths: AllowPluginPaths(true) (the `--allow-plugin-path` flag of the commands that load
// scenes) or the environment variable PLIANT_ALLOW_PLUGIN_PATHS=1.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "pliant/core/registry.h"

/// Bumped whenever the layout of Component, Field, the registry or this struct changes.
#define PLIANT_PLUGIN_API_VERSION 1

extern "C" {
struct PliantPluginInfo {
  std::uint32_t api_version;  ///< PLIANT_PLUGIN_API_VERSION the plugin was built against
  const char* name;
  const char* version;
  const char* description;
  /// Registers the plugin's components into the (C++) ComponentRegistry passed as `registry`.
  void (*register_components)(void* registry, const char* plugin_name);
};
typedef const PliantPluginInfo* (*PliantPluginInfoFunction)(void);
}

#define PLIANT_PLUGIN(name, version, description)                                         \
  extern "C" __attribute__((visibility("default"))) const PliantPluginInfo*               \
  pliant_plugin_info(void) {                                                              \
    static const PliantPluginInfo info = {                                                \
        PLIANT_PLUGIN_API_VERSION, name, version, description,                            \
        [](void* registry, const char* plugin_name) {                                     \
          ::pliant::core::detail::RegisterLocal(                                          \
              *static_cast<::pliant::core::ComponentRegistry*>(registry), plugin_name);   \
        }};                                                                               \
    return &info;                                                                         \
  }

namespace pliant::core {

struct LoadedPlugin {
  std::string name;
  std::string version;
  std::string description;
  std::string path;  ///< the file it was loaded from
};

struct PluginLoadOptions {
  /// The name comes from the user (a command-line flag), not from a scene: a file path is
  /// accepted whatever PluginPathsAllowed() says.
  bool trusted = false;
  /// A relative file path is taken relative to this folder (the scene's); empty: the current one.
  std::string base_dir;
};

/// Loads a plugin by name, or by file path when paths are allowed (see above). Throws InputError
/// at `location` when the name is a path and paths are not allowed (naming the flag and the
/// variable that allow them), when it is not found (listing where it looked), has no entry
/// point, or has another API version. A refused path is never opened.
const LoadedPlugin& LoadPlugin(const std::string& name, const SourceLocation& location = {},
                               const PluginLoadOptions& options = {});
/// True if `name` is a file path rather than a plugin name: it contains '/', '\\' or '.'.
bool IsPluginPath(const std::string& name);
/// Lets (or stops) scenes name plugins by file path, for this process.
void AllowPluginPaths(bool allow);
/// AllowPluginPaths(true) was called, or PLIANT_ALLOW_PLUGIN_PATHS is "1".
bool PluginPathsAllowed();
/// The folders searched, in order.
std::vector<std::string> PluginSearchPath();
/// Every plugin loaded so far.
std::vector<LoadedPlugin> LoadedPlugins();

}  // namespace pliant::core
