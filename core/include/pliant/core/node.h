// Nodes: the scene tree. A node holds components and child nodes, and a context (time step,
// gravity) that children inherit unless they set their own.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "pliant/core/component.h"

namespace pliant::core {

class Node final : public Base {
 public:
  explicit Node(std::string name = "root");
  ~Node() override;

  PLIANT_FIELD(double, dt, 0.01, "s", "Time step of the loop ticking this node (inherited)",
               .min = 0.0, .min_open = true);
  PLIANT_FIELD(Vec3, gravity, Vec3(0.0, 0.0, -9.81), "m/s^2",
               "Gravity acceleration in the world frame (inherited)");

  std::string class_name() const override { return "Node"; }
  std::string path() const override;
  Node* parent() const { return parent_; }
  Node* root();

  const std::vector<std::unique_ptr<Node>>& children() const { return children_; }
  const std::vector<std::unique_ptr<Component>>& components() const { return components_; }

  /// Adds a child node; its name must be unique among this node's children and components.
  Node* AddChild(std::string name);
  /// Adds a component (named after its class if unnamed); returns it.
  Component* AddComponent(std::unique_ptr<Component> component);
  template <typename T>
  T* Add(std::unique_ptr<T> component) {
    return static_cast<T*>(AddComponent(std::move(component)));
  }

  Node* FindChild(std::string_view name) const;
  Component* FindComponent(std::string_view name) const;

  /// dt and gravity of the context: this node's own if set, else the parent's.
  double context_dt() const;
  Vec3 context_gravity() const;
  /// Time of the last loop tick that reached this node (s).
  double time() const { return time_; }
  void set_time(double t) { time_ = t; }

  /// Visits this node and its descendants, parents before children (tree order).
  void ForEachNode(const std::function<void(Node&)>& f);
  /// Visits the components of the subtree in tree order.
  void ForEachComponent(const std::function<void(Component&)>& f);
  /// All components of the subtree that are (or implement) T, in tree order.
  template <typename T>
  std::vector<T*> Collect() {
    std::vector<T*> out;
    ForEachComponent([&](Component& c) {
      if (auto* t = dynamic_cast<T*>(&c)) out.push_back(t);
    });
    return out;
  }

 private:
  void CheckUniqueName(const std::string& name) const;
  Node* parent_ = nullptr;
  std::vector<std::unique_ptr<Node>> children_;
  std::vector<std::unique_ptr<Component>> components_;
  double time_ = 0.0;
};

}  // namespace pliant::core
