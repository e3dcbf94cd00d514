#include "pliant/core/node.h"

#include "pliant/core/registry.h"

namespace pliant::core {

// ---------------------------------------------------------------------------- Component

std::string Component::class_name() const {
  if (info_ != nullptr) return info_->class_name;
  std::string name = DemangledName(typeid(*this));
  const auto colon = name.rfind("::");
  return colon == std::string::npos ? name : name.substr(colon + 2);
}

std::string Component::path() const {
  if (node_ == nullptr) return name();
  const std::string node_path = node_->path();
  return node_path == "/" ? "/" + name() : node_path + "/" + name();
}

void Component::SetInvalid(std::string reason) {
  state_ = ComponentState::kInvalid;
  state_message_ = std::move(reason);
}

void Component::SetValid() {
  state_ = ComponentState::kValid;
  state_message_.clear();
}

// ---------------------------------------------------------------------------- Node

Node::Node(std::string name) { set_name(std::move(name)); }

Node::~Node() = default;

std::string Node::path() const {
  if (parent_ == nullptr) return "/";
  const std::string parent_path = parent_->path();
  return parent_path == "/" ? "/" + name() : parent_path + "/" + name();
}

Node* Node::root() {
  Node* n = this;
  while (n->parent_ != nullptr) n = n->parent_;
  return n;
}

void Node::CheckUniqueName(const std::string& name) const {
  PLIANT_CHECK_INPUT(!name.empty(), location(), Describe(), ": an object needs a name");
  PLIANT_CHECK_INPUT(name.find_first_of("/.@ ") == std::string::npos, location(), Describe(),
                     ": name '", name, "' must not contain '/', '.', '@' or spaces");
  PLIANT_CHECK_INPUT(FindChild(name) == nullptr && FindComponent(name) == nullptr, location(),
                     Describe(), ": two objects are named '", name,
                     "' (names must be unique in a node)");
}

Node* Node::AddChild(std::string name) {
  CheckUniqueName(name);
  auto child = std::make_unique<Node>(std::move(name));
  child->parent_ = this;
  children_.push_back(std::move(child));
  return children_.back().get();
}

Component* Node::AddComponent(std::unique_ptr<Component> component) {
  PLIANT_ASSERT(component != nullptr);
  if (component->name().empty()) {
    // Unnamed: the class name, numbered if the node already has one.
    const std::string base = component->class_name();
    std::string candidate = base;
    for (int i = 1; FindChild(candidate) || FindComponent(candidate); ++i) {
      candidate = base + std::to_string(i);
    }
    component->set_name(candidate);
  }
  try {
    CheckUniqueName(component->name());
  } catch (const InputError& e) {
    throw InputError(component->location().empty() ? location() : component->location(),
                     e.message());
  }
  component->node_ = this;
  components_.push_back(std::move(component));
  return components_.back().get();
}

Node* Node::FindChild(std::string_view name) const {
  for (const auto& c : children_)
    if (c->name() == name) return c.get();
  return nullptr;
}

Component* Node::FindComponent(std::string_view name) const {
  for (const auto& c : components_)
    if (c->name() == name) return c.get();
  return nullptr;
}

double Node::context_dt() const {
  if (dt.is_set() || parent_ == nullptr) return dt.value();
  return parent_->context_dt();
}

Vec3 Node::context_gravity() const {
  if (gravity.is_set() || parent_ == nullptr) return gravity.value();
  return parent_->context_gravity();
}

void Node::ForEachNode(const std::function<void(Node&)>& f) {
  f(*this);
  for (auto& c : children_) c->ForEachNode(f);
}

void Node::ForEachComponent(const std::function<void(Component&)>& f) {
  for (auto& c : components_) f(*c);
  for (auto& c : children_) c->ForEachComponent(f);
}

}  // namespace pliant::core
