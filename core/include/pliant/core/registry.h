// The component registry: class name -> factory, category, description, providing plugin.
//
// Register a component once, in its .cc file:
//   PLIANT_REGISTER_COMPONENT(TetrahedronFEMForceField, "ForceField",
//                             "Corotational linear tetrahedra (small, large, polar, svd)");
// Registrations made in a plugin are handed to the registry by the plugin's entry point
// (PLIANT_PLUGIN), after its API version was checked; core's own at start-up.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "pliant/core/component.h"

namespace pliant::core {

struct ComponentInfo {
  std::string class_name;
  std::string category;     ///< "ForceField", "Solver", "Loader", ...
  std::string description;  ///< one sentence
  std::string plugin;       ///< "core" or the plugin's name
  std::function<std::unique_ptr<Component>()> create;
};

class ComponentRegistry {
 public:
  /// The process-wide registry (core's components already in it).
  static ComponentRegistry& Global();

  /// Adds an entry; throws InputError if another plugin registered the same class name.
  void Add(ComponentInfo info);
  const ComponentInfo* Find(std::string_view class_name) const;
  /// Creates a component of that class, or nullptr if unknown.
  std::unique_ptr<Component> Create(std::string_view class_name) const;
  /// Up to `count` registered names closest to `name` (edit distance), best first.
  std::vector<std::string> Suggest(std::string_view name, std::size_t count = 3) const;
  /// Every entry, sorted by class name.
  std::vector<const ComponentInfo*> All() const;

 private:
  ComponentRegistry();
  std::map<std::string, ComponentInfo, std::less<>> entries_;
};

namespace detail {

struct Registration {
  const char* class_name;
  const char* category;
  const char* description;
  std::unique_ptr<Component> (*create)();
};

/// Registrations of the shared library this is compiled into (hidden: one list per library).
__attribute__((visibility("hidden"))) inline std::vector<Registration>& LocalRegistrations() {
  static std::vector<Registration> registrations;
  return registrations;
}

// Hidden like LocalRegistrations: a default-visibility inline constructor would bind, in a
// plugin, to core's copy and register the plugin's components as core's.
struct __attribute__((visibility("hidden"))) Registrar {
  explicit Registrar(Registration r) { LocalRegistrations().push_back(r); }
};

/// Hands this library's registrations to `registry` under `plugin`.
__attribute__((visibility("hidden"))) inline void RegisterLocal(ComponentRegistry& registry,
                                                                const char* plugin) {
  for (const Registration& r : LocalRegistrations()) {
    registry.Add({r.class_name, r.category, r.description, plugin, r.create});
  }
}

}  // namespace detail
}  // namespace pliant::core

#define PLIANT_DETAIL_CONCAT2(a, b) a##b
#define PLIANT_DETAIL_CONCAT(a, b) PLIANT_DETAIL_CONCAT2(a, b)

/// Registers `Class` (default-constructible, derived from core::Component). Use in a .cc file
/// at namespace scope of the class.
#define PLIANT_REGISTER_COMPONENT(Class, category, description)                          \
  static const ::pliant::core::detail::Registrar PLIANT_DETAIL_CONCAT(                   \
      pliant_registrar_, __LINE__)({#Class, category, description,                       \
                                    []() -> std::unique_ptr<::pliant::core::Component> { \
                                      return std::make_unique<Class>();                  \
                                    }})
