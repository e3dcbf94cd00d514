#include "pliant/core/plugin.h"

#include <dlfcn.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>

namespace pliant::core {

namespace fs = std::filesystem;

namespace {

std::mutex& PluginMutex() {
  static std::mutex m;
  return m;
}

// Loaded plugins by name and by canonical file path.
std::map<std::string, LoadedPlugin>& Loaded() {
  static std::map<std::string, LoadedPlugin> loaded;
  return loaded;
}

std::string ExecutableDir() {
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : exe.parent_path().string();
}

std::vector<std::string> CandidateFiles(const std::string& name) {
  return {"libpliant_" + name + ".so", "lib" + name + ".so", name + ".so"};
}

std::atomic<bool>& PathsAllowedByCaller() {
  static std::atomic<bool> allowed{false};
  return allowed;
}

// The refusal of a path, with what to do instead: the plugin name its file implies and the
// folder to put on the search path, or the two ways to allow paths.
std::string RefusePath(const std::string& name) {
  const fs::path p(name);
  std::string stem = p.filename().string();
  if (const std::size_t dot = stem.find('.'); dot != std::string::npos) stem.resize(dot);
  for (const char* prefix : {"libpliant_", "lib"}) {
    if (stem.starts_with(prefix) && stem.size() > std::strlen(prefix)) {
      stem = stem.substr(std::strlen(prefix));
      break;
    }
  }
  const std::string folder = p.has_parent_path() ? p.parent_path().string() : "its folder";
  return StrCat("RequiredPlugin: name = '", name,
                "' is a file path; a scene names a plugin by its name, found on the plugin "
                "search path, because loading a library runs its code. Write name='", stem,
                "' and add ", folder, " to PLIANT_PLUGIN_PATH, or, if you trust this scene, "
                "allow plugin paths with --allow-plugin-path or PLIANT_ALLOW_PLUGIN_PATHS=1");
}

}  // namespace

bool IsPluginPath(const std::string& name) {
  return name.find_first_of("/\\.") != std::string::npos;
}

void AllowPluginPaths(bool allow) { PathsAllowedByCaller() = allow; }

bool PluginPathsAllowed() {
  if (PathsAllowedByCaller()) return true;
  const char* env = std::getenv("PLIANT_ALLOW_PLUGIN_PATHS");
  return env != nullptr && std::string_view(env) == "1";
}

std::vector<std::string> PluginSearchPath() {
  std::vector<std::string> dirs;
  if (const char* env = std::getenv("PLIANT_PLUGIN_PATH")) {
    std::string s = env;
    std::size_t start = 0;
    while (start <= s.size()) {
      std::size_t end = s.find(':', start);
      if (end == std::string::npos) end = s.size();
      if (end > start) dirs.push_back(s.substr(start, end - start));
      start = end + 1;
    }
  }
  if (const std::string exe = ExecutableDir(); !exe.empty()) {
    dirs.push_back(exe);
    dirs.push_back((fs::path(exe).parent_path() / "lib").string());
  }
  dirs.push_back(PLIANT_INSTALL_LIBDIR);
  return dirs;
}

const LoadedPlugin& LoadPlugin(const std::string& name, const SourceLocation& location,
                               const PluginLoadOptions& options) {
  PLIANT_CHECK_INPUT(!name.empty(), location, "RequiredPlugin: empty plugin name");
  const bool is_path = IsPluginPath(name);
  // Checked before anything else, the cache included: a refused path is never opened.
  PLIANT_CHECK_INPUT(!is_path || options.trusted || PluginPathsAllowed(), location,
                     RefusePath(name));
  std::lock_guard<std::mutex> lock(PluginMutex());
  if (auto it = Loaded().find(name); it != Loaded().end() && !is_path) return it->second;

  std::vector<std::string> tried;
  std::string file;
  if (is_path) {
    const fs::path p = fs::path(name).is_relative() && !options.base_dir.empty()
                           ? fs::path(options.base_dir) / name
                           : fs::path(name);
    tried.push_back(p.string());
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) file = p.string();
  } else {
    for (const std::string& dir : PluginSearchPath()) {
      for (const std::string& candidate : CandidateFiles(name)) {
        const fs::path p = fs::path(dir) / candidate;
        tried.push_back(p.string());
        std::error_code ec;
        if (fs::is_regular_file(p, ec)) {
          file = p.string();
          break;
        }
      }
      if (!file.empty()) break;
    }
  }
  if (file.empty()) {
    std::string list;
    for (const auto& t : tried) list += "\n  " + t;
    throw InputError(location, StrCat("plugin '", name, "' not found; looked for:", list,
                                      "\n(set PLIANT_PLUGIN_PATH to add folders)"));
  }
  std::error_code ec;
  const std::string canonical = fs::weakly_canonical(file, ec).string();
  for (const auto& [n, p] : Loaded()) {
    if (p.path == canonical) return p;  // same file under another name
  }

  void* handle = dlopen(canonical.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* why = dlerror();
    throw InputError(location, StrCat("plugin '", name, "' (", canonical,
                                      ") cannot be loaded: ", why ? why : "unknown error"));
  }
  auto entry = reinterpret_cast<PliantPluginInfoFunction>(dlsym(handle, "pliant_plugin_info"));
  if (entry == nullptr) {
    dlclose(handle);
    throw InputError(location, StrCat("plugin '", name, "' (", canonical,
                                      ") has no entry point pliant_plugin_info(): "
                                      "is it a Pliant plugin (PLIANT_PLUGIN)?"));
  }
  const PliantPluginInfo* info = entry();
  if (info == nullptr || info->api_version != PLIANT_PLUGIN_API_VERSION) {
    const unsigned got = info ? info->api_version : 0u;
    dlclose(handle);
    throw InputError(location,
                     StrCat("plugin '", name, "' (", canonical, ") was built against plugin API "
                            "version ", got, ", but this Pliant has plugin API version ",
                            PLIANT_PLUGIN_API_VERSION, ": rebuild the plugin against it"));
  }
  const std::string reported = info->name ? info->name : "";
  // A path is not kept as an alias: the same relative path may name another file later.
  if (auto it = Loaded().find(reported); it != Loaded().end()) {
    if (is_path) return it->second;
    Loaded().emplace(name, it->second);  // alias (e.g. loaded by path, then by name)
    return Loaded().at(name);
  }
  info->register_components(&ComponentRegistry::Global(), reported.c_str());
  LoadedPlugin loaded{reported, info->version ? info->version : "",
                      info->description ? info->description : "", canonical};
  Loaded().emplace(reported, loaded);
  if (name != reported && !is_path) Loaded().emplace(name, loaded);
  // The handle stays open for the life of the process: components' code lives in it.
  return Loaded().at(is_path ? reported : name);
}

std::vector<LoadedPlugin> LoadedPlugins() {
  std::lock_guard<std::mutex> lock(PluginMutex());
  std::vector<LoadedPlugin> out;
  for (const auto& [n, p] : Loaded())
    if (n == p.name) out.push_back(p);
  return out;
}

}  // namespace pliant::core
