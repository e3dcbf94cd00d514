// Links from a component to another component (or node), written `@path` in XML:
//   `@/object/state` (absolute), `@state` or `@./state` (same node), `@../state` (parent node),
//   `@child/state` (a child node's component). Resolved and type-checked at init, never lazily,
//   never by a "first found" fallback.
//
//   PLIANT_LINK(MechanicalState, state, "The state container the forces act on", .required = true);
#pragma once

#include <string>
#include <typeinfo>
#include <vector>

#include "pliant/core/error.h"

namespace pliant::core {

class Base;
class Component;
class Node;

/// Readable name of a C++ type, for messages ("pliant::core::StateContainer").
std::string DemangledName(const std::type_info& type);

struct LinkOptions {
  bool required = false;
};

class BaseLink {
 public:
  BaseLink(Base* owner, const char* name, const char* help, LinkOptions options);
  BaseLink(const BaseLink&) = delete;
  BaseLink& operator=(const BaseLink&) = delete;
  virtual ~BaseLink() = default;

  const std::string& name() const { return name_; }
  const std::string& help() const { return help_; }
  const LinkOptions& options() const { return options_; }
  Base* owner() const { return owner_; }
  /// "link<pliant::core::StateContainer>" (or "links<...>" for a LinkList).
  virtual std::string type_name() const = 0;
  virtual bool is_list() const { return false; }

  /// The paths as written, without '@' (one, or several for a LinkList).
  const std::vector<std::string>& paths() const { return paths_; }
  const SourceLocation& location() const { return location_; }
  void SetPaths(std::vector<std::string> paths, const SourceLocation& location) {
    paths_ = std::move(paths);
    location_ = location;
  }
  bool is_set() const { return !paths_.empty(); }

  /// Binds the targets found for paths(); returns "" or the type mismatch for target i.
  virtual std::string Bind(const std::vector<Base*>& targets) = 0;
  virtual void Clear() = 0;

 private:
  Base* owner_;
  std::string name_, help_;
  LinkOptions options_;
  std::vector<std::string> paths_;
  SourceLocation location_;
};

/// A link to one object of type T (a component class, an interface it implements, or Node).
template <typename T>
class Link final : public BaseLink {
 public:
  Link(Base* owner, const char* name, const char* help, LinkOptions options = {})
      : BaseLink(owner, name, help, options) {}
  T* get() const { return target_; }
  T* operator->() const { return target_; }
  explicit operator bool() const { return target_ != nullptr; }
  /// Binds directly from C++ (no path).
  void set(T* target) { target_ = target; }

  std::string type_name() const override { return "link<" + DemangledName(typeid(T)) + ">"; }
  std::string Bind(const std::vector<Base*>& targets) override {
    target_ = targets.empty() ? nullptr : dynamic_cast<T*>(targets[0]);
    if (!targets.empty() && target_ == nullptr) return DemangledName(typeid(T));
    return {};
  }
  void Clear() override { target_ = nullptr; }

 private:
  T* target_ = nullptr;
};

/// A link to several objects of type T: `actuators="@thumb @index @middle"`.
template <typename T>
class LinkList final : public BaseLink {
 public:
  LinkList(Base* owner, const char* name, const char* help, LinkOptions options = {})
      : BaseLink(owner, name, help, options) {}
  const std::vector<T*>& get() const { return targets_; }
  std::size_t size() const { return targets_.size(); }
  T* operator[](std::size_t i) const { return targets_[i]; }
  auto begin() const { return targets_.begin(); }
  auto end() const { return targets_.end(); }
  void set(std::vector<T*> targets) { targets_ = std::move(targets); }

  std::string type_name() const override { return "links<" + DemangledName(typeid(T)) + ">"; }
  bool is_list() const override { return true; }
  std::string Bind(const std::vector<Base*>& targets) override {
    targets_.clear();
    for (Base* b : targets) {
      T* t = dynamic_cast<T*>(b);
      if (t == nullptr) {
        targets_.clear();
        return DemangledName(typeid(T));
      }
      targets_.push_back(t);
    }
    return {};
  }
  void Clear() override { targets_.clear(); }

 private:
  std::vector<T*> targets_;
};

}  // namespace pliant::core

#define PLIANT_LINK(Type, name, help, ...) \
  ::pliant::core::Link<Type> name {        \
    this, #name, help __VA_OPT__(, ::pliant::core::LinkOptions{__VA_ARGS__}) \
  }

#define PLIANT_LINK_LIST(Type, name, help, ...) \
  ::pliant::core::LinkList<Type> name {         \
    this, #name, help __VA_OPT__(, ::pliant::core::LinkOptions{__VA_ARGS__}) \
  }
