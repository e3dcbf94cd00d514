#include "pliant/core/registry.h"

#include <algorithm>

namespace pliant::core {

ComponentRegistry::ComponentRegistry() { detail::RegisterLocal(*this, "core"); }

ComponentRegistry& ComponentRegistry::Global() {
  static ComponentRegistry registry;
  return registry;
}

void ComponentRegistry::Add(ComponentInfo info) {
  std::string name = info.class_name;
  if (auto colon = name.rfind("::"); colon != std::string::npos) name = name.substr(colon + 2);
  info.class_name = name;
  auto it = entries_.find(name);
  if (it != entries_.end()) {
    PLIANT_CHECK_INPUT(it->second.plugin == info.plugin, SourceLocation{},
                       "component '", name, "' is registered by both plugin '",
                       it->second.plugin, "' and plugin '", info.plugin, "'");
    return;  // the same plugin registering again (loaded twice): harmless
  }
  entries_.emplace(name, std::move(info));
}

const ComponentInfo* ComponentRegistry::Find(std::string_view class_name) const {
  auto it = entries_.find(class_name);
  return it == entries_.end() ? nullptr : &it->second;
}

std::unique_ptr<Component> ComponentRegistry::Create(std::string_view class_name) const {
  const ComponentInfo* info = Find(class_name);
  if (info == nullptr) return nullptr;
  std::unique_ptr<Component> c = info->create();
  c->info_ = info;
  return c;
}

namespace {
// Levenshtein distance, case-insensitive (a wrong capital is the commonest typo).
std::size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                        std::tolower(static_cast<unsigned char>(b[j - 1]));
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (same ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}
}  // namespace

std::vector<std::string> ComponentRegistry::Suggest(std::string_view name,
                                                    std::size_t count) const {
  std::vector<std::pair<std::size_t, std::string>> scored;
  for (const auto& [n, info] : entries_) scored.emplace_back(EditDistance(name, n), n);
  std::stable_sort(scored.begin(), scored.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<std::string> out;
  const std::size_t limit = std::max<std::size_t>(3, name.size() / 2);
  for (const auto& [d, n] : scored) {
    if (out.size() >= count || d > limit) break;
    out.push_back(n);
  }
  return out;
}

std::vector<const ComponentInfo*> ComponentRegistry::All() const {
  std::vector<const ComponentInfo*> out;
  for (const auto& [n, info] : entries_) out.push_back(&info);
  return out;
}

}  // namespace pliant::core
