// XML scene parsing (tinyxml2): <Node>, registered components, <RequiredPlugin>, <include>.
#include <tinyxml2.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "pliant/core/plugin.h"
#include "pliant/core/registry.h"
#include "pliant/core/scene.h"
#include "pliant/core/xml_syntax.h"

namespace pliant::core {

namespace fs = std::filesystem;

/// Marks where a <RequiredPlugin> stood; the plugin itself is loaded while parsing.
class RequiredPlugin final : public Component {
 public:
  PLIANT_FIELD(std::string, pluginVersion, "", "",
               "Output: version reported by the loaded plugin", .kind = FieldKind::kOutput);
  PLIANT_FIELD(std::string, pluginPath, "", "", "Output: file the plugin was loaded from",
               .kind = FieldKind::kOutput);
};

PLIANT_REGISTER_COMPONENT(RequiredPlugin, "Scene",
                          "Loads a plugin (shared library) by name before the rest of the file "
                          "is read; its name attribute is the plugin's name");

namespace {

constexpr int kMaxDepth = 64;                          // nesting of nodes and includes
constexpr std::uintmax_t kMaxFileBytes = 64u << 20;   // refuse absurd includes (/dev/zero, ...)

class SceneLoader {
 public:
  explicit SceneLoader(Scene& scene) : scene_(scene) {}

  void LoadDocument(const std::string& text, const std::string& file, const fs::path& dir,
                    Node* parent, const tinyxml2::XMLElement* include_element,
                    const std::string& including_file, int depth) {
    tinyxml2::XMLDocument doc;
    // tinyxml2 stops at a NUL byte: text after it would be ignored without a word.
    if (doc.Parse(text.data(), text.size()) != tinyxml2::XML_SUCCESS ||
        text.find('\0') != std::string::npos) {
      throw XmlSyntaxError(file, text, doc.ErrorName(), doc.ErrorLineNum(),
                           doc.ErrorStr() ? doc.ErrorStr() : "");
    }
    CheckCloseTags(file, text);
    const tinyxml2::XMLElement* root = doc.RootElement();
    PLIANT_CHECK_INPUT(root != nullptr, (SourceLocation{file, 1}), "no root element");
    // tinyxml2 accepts elements after the root; they would be ignored without a word.
    if (const tinyxml2::XMLElement* extra = root->NextSiblingElement()) {
      throw InputError({file, extra->GetLineNum()},
                       StrCat("<", extra->Name(), "> after the root element <", root->Name(),
                              "> (closed at or before this line): a scene has one root <Node>; "
                              "put the rest inside it"));
    }
    PLIANT_CHECK_INPUT(std::string_view(root->Name()) == "Node",
                       (SourceLocation{file, root->GetLineNum()}), "the root element is <",
                       root->Name(), ">, expected <Node>");
    Node* node = nullptr;
    if (parent == nullptr) {
      node = scene_.root();
    } else {
      const char* name = include_element->Attribute("name");
      if (name == nullptr) name = root->Attribute("name");
      PLIANT_CHECK_INPUT(name != nullptr, (SourceLocation{file, root->GetLineNum()}),
                         "the root <Node> of an included file needs a name (or give one on "
                         "the <include>)");
      try {
        node = parent->AddChild(name);
      } catch (const InputError& e) {
        throw InputError({including_file, include_element->GetLineNum()}, e.message());
      }
    }
    ReadNode(*root, *node, file, dir, depth, /*skip_name=*/parent != nullptr &&
                                                include_element->Attribute("name") != nullptr);
  }

  void LoadFile(const fs::path& path, const std::string& shown, Node* parent,
                const tinyxml2::XMLElement* include_element, const SourceLocation& from,
                int depth) {
    std::error_code ec;
    const fs::path canonical = fs::weakly_canonical(path, ec);
    for (const fs::path& open : stack_) {
      if (open == canonical) {
        std::string chain;
        for (const fs::path& p : stack_) chain += p.filename().string() + " -> ";
        throw InputError(from, StrCat("include cycle: ", chain, canonical.filename().string()));
      }
    }
    PLIANT_CHECK_INPUT(fs::exists(path, ec), from, from.empty() ? "scene file" : "included file",
                       " '", shown, "' not found");
    PLIANT_CHECK_INPUT(fs::is_regular_file(path, ec), from, "'", shown,
                       "' is not a regular file");
    PLIANT_CHECK_INPUT(fs::file_size(path, ec) <= kMaxFileBytes, from, "'", shown,
                       "' is larger than ", kMaxFileBytes >> 20, " MiB");
    std::ifstream in(path, std::ios::binary);
    PLIANT_CHECK_INPUT(in.good(), from, "cannot read '", shown, "'");
    std::stringstream buffer;
    buffer << in.rdbuf();
    stack_.push_back(canonical);
    LoadDocument(buffer.str(), shown, path.parent_path(), parent, include_element, from.file,
                 depth);
    stack_.pop_back();
  }

 private:
  void ReadAttributes(const tinyxml2::XMLElement& e, Base& object, const std::string& file,
                      bool skip_name) {
    for (const tinyxml2::XMLAttribute* a = e.FirstAttribute(); a != nullptr; a = a->Next()) {
      if (skip_name && std::string_view(a->Name()) == "name") continue;
      object.SetAttribute(a->Name(), a->Value(), {file, e.GetLineNum()});
    }
  }

  void ReadNode(const tinyxml2::XMLElement& element, Node& node, const std::string& file,
                const fs::path& dir, int depth, bool skip_name) {
    const SourceLocation here{file, element.GetLineNum()};
    PLIANT_CHECK_INPUT(depth < kMaxDepth, here, "nodes and includes nested deeper than ",
                       kMaxDepth, " levels");
    node.set_location(here);
    ReadAttributes(element, node, file, skip_name);
    for (const tinyxml2::XMLNode* child = element.FirstChild(); child != nullptr;
         child = child->NextSibling()) {
      if (child->ToComment() || child->ToDeclaration()) continue;
      if (const tinyxml2::XMLText* text = child->ToText()) {
        const std::string_view t = text->Value();
        PLIANT_CHECK_INPUT(t.find_first_not_of(" \t\r\n") == std::string_view::npos,
                           (SourceLocation{file, child->GetLineNum()}),
                           "unexpected text in <Node> '", node.path(), "'");
        continue;
      }
      const tinyxml2::XMLElement* e = child->ToElement();
      if (e == nullptr) continue;
      ReadElement(*e, node, file, dir, depth);
    }
  }

  void ReadElement(const tinyxml2::XMLElement& e, Node& node, const std::string& file,
                   const fs::path& dir, int depth) {
    const std::string tag = e.Name();
    const SourceLocation here{file, e.GetLineNum()};
    if (tag == "Node") {
      const char* name = e.Attribute("name");
      PLIANT_CHECK_INPUT(name != nullptr, here, "<Node> in '", node.path(),
                         "' needs a name attribute");
      Node* child = nullptr;
      try {
        child = node.AddChild(name);
      } catch (const InputError& error) {
        throw InputError(here, error.message());
      }
      ReadNode(e, *child, file, dir, depth + 1, false);
      return;
    }
    if (tag == "include") {
      const char* href = e.Attribute("href");
      PLIANT_CHECK_INPUT(href != nullptr && *href != '\0', here,
                         "<include> needs an href attribute");
      for (const tinyxml2::XMLAttribute* a = e.FirstAttribute(); a; a = a->Next()) {
        const std::string_view n = a->Name();
        PLIANT_CHECK_INPUT(n == "href" || n == "name", here, "<include>: unknown attribute '",
                           n, "' (attributes: href, name)");
      }
      const fs::path target = fs::path(href).is_absolute() ? fs::path(href) : dir / href;
      const std::string shown = (fs::path(file).parent_path() / href).lexically_normal().string();
      LoadFile(target, shown, &node, &e, here, depth + 1);
      return;
    }
    PLIANT_CHECK_INPUT(e.FirstChildElement() == nullptr, here, "<", tag,
                       "> is a component: it cannot contain elements");
    if (tag == "RequiredPlugin") {
      const char* name = e.Attribute("name");
      PLIANT_CHECK_INPUT(name != nullptr && *name != '\0', here,
                         "<RequiredPlugin> needs a name attribute");
      const LoadedPlugin& plugin = LoadPlugin(name, here, {.base_dir = dir.string()});
      // A plugin loaded by path (where allowed) is called by the name it reports.
      const std::string component_name = IsPluginPath(name) ? plugin.name : name;
      // Several <RequiredPlugin> of the same plugin in a node (e.g. from includes) are harmless.
      if (node.FindComponent(component_name) != nullptr) return;
      auto component = ComponentRegistry::Global().Create("RequiredPlugin");
      component->set_location(here);
      component->SetAttribute("name", component_name, here);
      auto* rp = static_cast<RequiredPlugin*>(AddComponent(node, std::move(component), here));
      ReadAttributes(e, *rp, file, /*skip_name=*/true);
      rp->pluginVersion.set(plugin.version);
      rp->pluginPath.set(plugin.path);
      return;
    }
    std::unique_ptr<Component> component = ComponentRegistry::Global().Create(tag);
    if (component == nullptr) {
      std::string hint;
      const auto suggestions = ComponentRegistry::Global().Suggest(tag);
      if (!suggestions.empty()) {
        hint = "; did you mean ";
        for (std::size_t i = 0; i < suggestions.size(); ++i) {
          hint += (i ? (i + 1 == suggestions.size() ? " or '" : ", '") : "'") + suggestions[i] + "'";
        }
        hint += "?";
      }
      throw InputError(here, StrCat("unknown component <", tag, "> in node '", node.path(), "'",
                                    hint, " (is a <RequiredPlugin> missing?)"));
    }
    component->set_location(here);
    // Name and place first, so that messages about the other attributes give its path.
    if (const char* name = e.Attribute("name")) component->SetAttribute("name", name, here);
    Component* added = AddComponent(node, std::move(component), here);
    ReadAttributes(e, *added, file, /*skip_name=*/true);
  }

  Component* AddComponent(Node& node, std::unique_ptr<Component> component,
                          const SourceLocation& at) {
    try {
      return node.AddComponent(std::move(component));
    } catch (const InputError& error) {
      throw InputError(at, error.message());
    }
  }

  Scene& scene_;
  std::vector<fs::path> stack_;
};

}  // namespace

std::unique_ptr<Scene> Scene::LoadFile(const std::string& path) {
  auto scene = std::make_unique<Scene>();
  scene->file_ = path;
  SceneLoader(*scene).LoadFile(path, path, nullptr, nullptr, SourceLocation{}, 0);
  return scene;
}

std::unique_ptr<Scene> Scene::LoadString(std::string_view xml, const std::string& virtual_file,
                                         const std::string& base_dir) {
  auto scene = std::make_unique<Scene>();
  scene->file_ = virtual_file;
  SceneLoader(*scene).LoadDocument(std::string(xml), virtual_file, base_dir, nullptr, nullptr,
                                   "", 0);
  return scene;
}

}  // namespace pliant::core
