#include "pliant/core/plugin.h"

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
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

}  // namespace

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

const LoadedPlugin& LoadPlugin(const std::string& name, const SourceLocation& location) {
  std::lock_guard<std::mutex> lock(PluginMutex());
  if (auto it = Loaded().find(name); it != Loaded().end()) return it->second;

  PLIANT_CHECK_INPUT(!name.empty(), location, "RequiredPlugin: empty plugin name");
  std::vector<std::string> tried;
  std::string file;
  if (name.find('/') != std::string::npos || name.ends_with(".so")) {
    tried.push_back(name);
    if (fs::is_regular_file(name)) file = name;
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
  if (auto it = Loaded().find(reported); it != Loaded().end()) {
    Loaded().emplace(name, it->second);  // alias (e.g. loaded by path, then by name)
    return Loaded().at(name);
  }
  info->register_components(&ComponentRegistry::Global(), reported.c_str());
  LoadedPlugin loaded{reported, info->version ? info->version : "",
                      info->description ? info->description : "", canonical};
  Loaded().emplace(reported, loaded);
  if (name != reported) Loaded().emplace(name, loaded);
  // The handle stays open for the life of the process: components' code lives in it.
  return Loaded().at(name);
}

std::vector<LoadedPlugin> LoadedPlugins() {
  std::lock_guard<std::mutex> lock(PluginMutex());
  std::vector<LoadedPlugin> out;
  for (const auto& [n, p] : Loaded())
    if (n == p.name) out.push_back(p);
  return out;
}

}  // namespace pliant::core
