#include "pliant/core/base.h"

#include <cxxabi.h>

#include <cstdlib>
#include <memory>

#include "pliant/core/link.h"

namespace pliant::core {

// ---------------------------------------------------------------------------- BaseField

BaseField::BaseField(Base* owner, const char* name, const char* units, const char* help,
                     FieldOptions options)
    : owner_(owner), name_(name), units_(units), help_(help), options_(options) {
  if (owner_ != nullptr) owner_->fields_.push_back(this);
}

std::string BaseField::Describe() const {
  return owner_ ? StrCat(owner_->Describe(), ": field '", name_, "'")
                : StrCat("field '", name_, "'");
}

void BaseField::Read(std::string_view text, const SourceLocation& location) {
  location_ = location;
  if (!text.empty() && text.front() == '@') {
    link_path_ = std::string(text.substr(1));
    PLIANT_CHECK_INPUT(!link_path_.empty(), location, Describe(), ": empty link '@'");
    is_set_ = true;
    return;
  }
  link_path_.clear();
  parent_ = nullptr;
  const std::string previous = ValueString();
  const std::string error = ParseInto(text);
  PLIANT_CHECK_INPUT(error.empty(), location, Describe(), " (", type_name(), "): ", error);
  if (const std::string violation = RangeViolation(); !violation.empty()) {
    ParseInto(previous);  // a refused value leaves the field as it was
    throw InputError(location, StrCat(Describe(), ": value out of range: ", violation));
  }
  is_set_ = true;
}

std::string BaseField::RangeViolation() const {
  std::string violation;
  VisitNumbers([&](double x) {
    if (!violation.empty()) return;
    const auto& o = options_;
    if (o.min && (o.min_open ? !(x > *o.min) : !(x >= *o.min))) {
      violation = StrCat(FormatDouble(x), " must be ", o.min_open ? "> " : ">= ",
                         FormatDouble(*o.min));
    } else if (o.max && (o.max_open ? !(x < *o.max) : !(x <= *o.max))) {
      violation = StrCat(FormatDouble(x), " must be ", o.max_open ? "< " : "<= ",
                         FormatDouble(*o.max));
    }
  });
  return violation;
}

void BaseField::CheckRange() const {
  const std::string v = RangeViolation();
  PLIANT_CHECK_INPUT(v.empty(), location_, Describe(), ": value out of range: ", v);
}

void BaseField::SetParent(BaseField* parent, const SourceLocation& location) {
  if (parent != nullptr) {
    PLIANT_CHECK_INPUT(SameType(*parent), location, Describe(), " (", type_name(),
                       ") cannot take its value from ", parent->Describe(), " (",
                       parent->type_name(), "): the types differ");
    PLIANT_CHECK_INPUT(parent != this, location, Describe(), ": a field cannot link to itself");
    for (BaseField* p = parent; p != nullptr; p = p->parent_) {
      PLIANT_CHECK_INPUT(p != this, location, Describe(), ": field links form a cycle");
    }
  }
  parent_ = parent;
  parent_version_ = 0;
  Update();
}

// ---------------------------------------------------------------------------- BaseLink

BaseLink::BaseLink(Base* owner, const char* name, const char* help, LinkOptions options)
    : owner_(owner), name_(name), help_(help), options_(options) {
  if (owner_ != nullptr) owner_->links_.push_back(this);
}

std::string DemangledName(const std::type_info& type) {
  int status = 0;
  std::unique_ptr<char, void (*)(void*)> name(
      abi::__cxa_demangle(type.name(), nullptr, nullptr, &status), std::free);
  return status == 0 && name ? std::string(name.get()) : std::string(type.name());
}

// ---------------------------------------------------------------------------- Base

std::string Base::Describe() const { return StrCat(class_name(), " '", path(), "'"); }

BaseField* Base::FindField(std::string_view name) const {
  for (BaseField* f : fields_)
    if (f->name() == name) return f;
  return nullptr;
}

BaseLink* Base::FindLink(std::string_view name) const {
  for (BaseLink* l : links_)
    if (l->name() == name) return l;
  return nullptr;
}

void Base::SetAttribute(std::string_view attribute, std::string_view text,
                        const SourceLocation& location) {
  if (BaseLink* link = FindLink(attribute)) {
    std::vector<std::string> paths;
    for (auto token : SplitTokens(text)) {
      PLIANT_CHECK_INPUT(token.size() > 1 && token.front() == '@', location, Describe(),
                         ": link '", attribute, "' expects '@path' values, got '", token, "'");
      paths.emplace_back(token.substr(1));
    }
    PLIANT_CHECK_INPUT(!paths.empty(), location, Describe(), ": link '", attribute,
                       "' is empty");
    PLIANT_CHECK_INPUT(link->is_list() || paths.size() == 1, location, Describe(), ": link '",
                       attribute, "' takes one path, got ", paths.size());
    link->SetPaths(std::move(paths), location);
    return;
  }
  BaseField* field = FindField(attribute);
  if (field == nullptr) {
    std::string names;
    for (BaseField* f : fields_) names += (names.empty() ? "" : ", ") + f->name();
    for (BaseLink* l : links_) names += ", " + l->name();
    throw InputError(location, StrCat(Describe(), ": unknown attribute '", attribute,
                                      "' (attributes: ", names, ")"));
  }
  PLIANT_CHECK_INPUT(field->options().kind != FieldKind::kOutput, location, Describe(),
                     ": field '", attribute, "' is an output and cannot be set");
  field->Read(text, location);
}

}  // namespace pliant::core
