#include "pliant/core/scene.h"

#include "pliant/core/animation_loops.h"
#include "pliant/core/registry.h"

namespace pliant::core {

namespace {

// Splits "a/b/comp.field" into the object path ("a/b/comp") and the field name ("field").
// The object path may be empty (the node the path is relative to) or end with '/'.
bool SplitFieldPath(std::string_view path, std::string_view* object, std::string_view* field) {
  const std::size_t slash = path.rfind('/');
  const std::size_t tail_start = slash == std::string_view::npos ? 0 : slash + 1;
  const std::string_view tail = path.substr(tail_start);
  if (tail == "." || tail == "..") return false;
  const std::size_t dot = tail.rfind('.');
  if (dot == std::string_view::npos) return false;
  *object = path.substr(0, tail_start + dot);
  *field = tail.substr(dot + 1);
  return !field->empty();
}

}  // namespace

Base* ResolvePath(Node& from, std::string_view path, std::string* error) {
  Node* node = &from;
  std::string_view rest = path;
  if (!rest.empty() && rest.front() == '/') {
    node = from.root();
    rest.remove_prefix(1);
  }
  while (!rest.empty() && rest.back() == '/') rest.remove_suffix(1);
  if (rest.empty()) return node;
  while (true) {
    const std::size_t slash = rest.find('/');
    const std::string_view segment = rest.substr(0, slash);
    const bool last = slash == std::string_view::npos;
    if (segment.empty() || segment == ".") {
      // stay
    } else if (segment == "..") {
      if (node->parent() == nullptr) {
        *error = StrCat("'..' goes above the root node in '", path, "'");
        return nullptr;
      }
      node = node->parent();
    } else if (last) {
      if (Component* c = node->FindComponent(segment)) return c;
      if (Node* n = node->FindChild(segment)) return n;
      *error = StrCat("no component or node '", segment, "' in node '", node->path(), "'");
      return nullptr;
    } else {
      Node* child = node->FindChild(segment);
      if (child == nullptr) {
        *error = StrCat("no node '", segment, "' in node '", node->path(), "'");
        return nullptr;
      }
      node = child;
    }
    if (last) return node;
    rest.remove_prefix(slash + 1);
    if (rest.empty()) return node;
  }
}

Scene::Scene() : root_(std::make_unique<Node>("root")) {}

Scene::~Scene() { Cleanup(); }

namespace {
Node& OwnerNode(Base& object) {
  if (auto* c = dynamic_cast<Component*>(&object)) return *c->node();
  return static_cast<Node&>(object);
}

void ForEachObject(Node& root, const std::function<void(Base&)>& f) {
  root.ForEachNode([&](Node& n) {
    f(n);
    for (auto& c : n.components()) f(*c);
  });
}
}  // namespace

void Scene::ResolveLinks() {
  ForEachObject(*root_, [&](Base& object) {
    Node& from = OwnerNode(object);
    for (BaseLink* link : object.links()) {
      if (!link->is_set()) {
        link->Clear();
        PLIANT_CHECK_INPUT(!link->options().required, object.location(), object.Describe(),
                           ": required link '", link->name(), "' is not set (", link->help(),
                           ")");
        continue;
      }
      std::vector<Base*> targets;
      for (const std::string& p : link->paths()) {
        std::string error;
        Base* target = ResolvePath(from, p, &error);
        PLIANT_CHECK_INPUT(target != nullptr, link->location(), object.Describe(), ": link '",
                           link->name(), "' = '@", p, "' points to nothing: ", error);
        PLIANT_CHECK_INPUT(target != &object, link->location(), object.Describe(), ": link '",
                           link->name(), "' points to the object itself");
        targets.push_back(target);
      }
      const std::string mismatch = link->Bind(targets);
      if (!mismatch.empty()) {
        std::string written;
        for (const std::string& p : link->paths()) written += (written.empty() ? "@" : " @") + p;
        std::string found;
        for (std::size_t i = 0; i < targets.size(); ++i) {
          found += (found.empty() ? "" : ", ") + targets[i]->Describe();
        }
        throw InputError(link->location(),
                         StrCat(object.Describe(), ": link '", link->name(), "' = '", written,
                                "' points to ", found, ", which is not a ", mismatch));
      }
    }
    for (BaseField* field : object.fields()) {
      if (field->link_path().empty()) {
        PLIANT_CHECK_INPUT(!field->options().required || field->is_set(), object.location(),
                           object.Describe(), ": required field '", field->name(),
                           "' is not set (", field->help(), ")");
        continue;
      }
      std::string_view object_path, field_name;
      PLIANT_CHECK_INPUT(SplitFieldPath(field->link_path(), &object_path, &field_name),
                         field->location(), object.Describe(), ": field '", field->name(),
                         "' = '@", field->link_path(),
                         "' is not a field link (expected '@path/component.field')");
      std::string error;
      Base* source = ResolvePath(from, object_path, &error);
      PLIANT_CHECK_INPUT(source != nullptr, field->location(), object.Describe(), ": field '",
                         field->name(), "' = '@", field->link_path(), "' points to nothing: ",
                         error);
      BaseField* parent = source->FindField(field_name);
      PLIANT_CHECK_INPUT(parent != nullptr, field->location(), object.Describe(), ": field '",
                         field->name(), "' = '@", field->link_path(), "': ",
                         source->Describe(), " has no field '", field_name, "'");
      field->SetParent(parent, field->location());
    }
  });
}

void Scene::Init() {
  if (initialized_) return;
  // The animation loop: at most one, at the root.
  std::vector<Component*> loops;
  root_->ForEachComponent([&](Component& c) {
    if (dynamic_cast<AnimationLoop*>(&c) != nullptr) loops.push_back(&c);
  });
  for (Component* c : loops) {
    PLIANT_CHECK_INPUT(c->node() == root_.get(), c->location(), c->Describe(),
                       ": an animation loop must be in the root node");
  }
  PLIANT_CHECK_INPUT(loops.size() <= 1, loops.size() > 1 ? loops[1]->location() : SourceLocation{file_},
                     "two animation loops in the root node: ", loops[0]->Describe(), " and ",
                     loops.size() > 1 ? loops[1]->Describe() : "");
  if (loops.empty()) {
    implicit_loop_ = std::make_unique<DefaultAnimationLoop>();
    implicit_loop_->set_name("defaultLoop");
    loop_ = dynamic_cast<AnimationLoop*>(implicit_loop_.get());
  } else {
    loop_ = dynamic_cast<AnimationLoop*>(loops[0]);
  }

  ResolveLinks();
  ForEachObject(*root_, [](Base& object) {
    for (BaseField* f : object.fields()) {
      if (f->options().kind != FieldKind::kOutput) f->CheckRange();
    }
  });
  // The loop first: it may set the context (dt) that the other components read in Init.
  Component* loop_component = implicit_loop_ ? implicit_loop_.get() : loops[0];
  if (implicit_loop_) implicit_loop_->node_ = root_.get();
  loop_component->Init();
  root_->ForEachComponent([&](Component& c) {
    if (&c != loop_component) c.Init();
  });
  std::function<void(Node&)> bwd = [&](Node& n) {
    for (auto& child : n.children()) bwd(*child);
    for (auto& c : n.components()) c->BwdInit();
  };
  bwd(*root_);
  ForEachObject(*root_, [](Base& object) {
    for (BaseField* f : object.fields()) {
      if (f->options().kind != FieldKind::kParameter) f->SaveSnapshot();
    }
  });
  step_count_ = 0;
  initialized_ = true;
}

AnimationLoop& Scene::loop() {
  PLIANT_ASSERT(loop_ != nullptr, "Scene::loop() before Init()");
  return *loop_;
}

double Scene::time() const { return loop_ ? loop_->TimeAfter(step_count_) : 0.0; }

std::vector<Component*> Scene::InvalidComponents() const {
  std::vector<Component*> out;
  root_->ForEachComponent([&](Component& c) {
    if (!c.valid()) out.push_back(&c);
  });
  return out;
}

StepStatus Scene::Step() {
  if (!initialized_) Init();
  loop_->Step(*this, step_count_);
  ++step_count_;
  StepStatus status;
  status.invalid = InvalidComponents();
  status.ok = status.invalid.empty();
  return status;
}

void Scene::Reset() {
  if (!initialized_) return;
  loop_->Stop();
  ForEachObject(*root_, [](Base& object) {
    for (BaseField* f : object.fields()) {
      if (f->options().kind != FieldKind::kParameter) f->RestoreSnapshot();
    }
  });
  root_->ForEachNode([](Node& n) { n.set_time(0.0); });
  step_count_ = 0;
  if (implicit_loop_) implicit_loop_->Reset();
  root_->ForEachComponent([](Component& c) {
    c.SetValid();
    c.Reset();
  });
}

void Scene::Cleanup() {
  if (!initialized_) return;
  if (loop_) loop_->Stop();
  root_->ForEachComponent([](Component& c) { c.Cleanup(); });
  initialized_ = false;
}

Base* Scene::FindObject(std::string_view path) const {
  std::string error;
  return ResolvePath(*root_, path, &error);
}

BaseField* Scene::FindField(std::string_view path) const {
  std::string_view object_path, field_name;
  if (path.find_first_of("./") == std::string_view::npos) {
    field_name = path;  // a bare name: a field of the root node ("dt")
  } else {
    PLIANT_CHECK_INPUT(SplitFieldPath(path, &object_path, &field_name), SourceLocation{}, "'",
                       path, "' is not a field path (expected 'node/component.field')");
  }
  std::string error;
  Base* object = ResolvePath(*root_, object_path, &error);
  PLIANT_CHECK_INPUT(object != nullptr, SourceLocation{}, "field path '", path, "': ", error);
  BaseField* field = object->FindField(field_name);
  PLIANT_CHECK_INPUT(field != nullptr, SourceLocation{}, "field path '", path, "': ",
                     object->Describe(), " has no field '", field_name, "'");
  return field;
}

void Scene::SetField(std::string_view path, std::string_view value,
                     const SourceLocation& location) {
  BaseField* field = FindField(path);
  PLIANT_CHECK_INPUT(field->options().kind != FieldKind::kOutput, location, "'", path,
                     "' is an output field and cannot be set");
  field->Read(value, location);
  if (initialized_ && !field->link_path().empty()) {
    throw InputError(location, StrCat("'", path, "': links cannot be changed after init"));
  }
  if (initialized_) {
    if (auto* c = dynamic_cast<Component*>(field->owner())) c->Reinit();
  }
}

}  // namespace pliant::core
