// What the contact tests share: the plugin path of the build, and a text substitution to
// make variants of one scene.
#pragma once

#include <cstdlib>
#include <string>

namespace pliant::contact::testing {

/// Set once per test binary, before any scene loads a plugin.
inline const bool kPluginPath = setenv("PLIANT_PLUGIN_PATH", PLIANT_BINARY_DIR "/lib", 1) == 0;

/// s with every occurrence of key replaced by value (the search goes on after each value).
inline std::string Replace(std::string s, const std::string& key, const std::string& value) {
  for (std::size_t at = s.find(key); at != std::string::npos;
       at = s.find(key, at + value.size()))
    s.replace(at, key.size(), value);
  return s;
}

}  // namespace pliant::contact::testing
