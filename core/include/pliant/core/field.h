// Typed fields: the parameters, state and outputs of nodes and components.
//
// A field is declared once, in the class, with its type, default, units and help text:
//
//   PLIANT_FIELD(double, youngModulus, 5000.0, "Pa", "Young's modulus E",
//                .min = 0.0, .min_open = true);
//
// (the trailing arguments are designated initialisers of FieldOptions).
//
// The member is named exactly like its XML attribute (so the two can never differ), and the
// declaration drives XML parsing, `pliant components`, the generated docs and `--set`.
//
// A field can take its value from another field of the same type (`attr="@../loader.position"`):
// the link is resolved and type-checked at init, and the value follows the source whenever the
// source changes (pull on read, by version counter). Links across threads are not synchronised:
// data shared between sub-loops running in different threads goes through core::LatestValue.
#pragma once

#include <functional>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "pliant/core/error.h"
#include "pliant/core/field_traits.h"

namespace pliant::core {

class Base;

/// What a field holds, which decides what Reset restores and what is shown as output.
enum class FieldKind {
  kParameter,  ///< constant model data: set from the scene, kept by Reset
  kState,      ///< changed by steps; restored to its value after init by Reset
  kOutput,     ///< computed by the component; not settable from XML
};

/// Optional constraints of a field. Numeric bounds apply to every number the value holds.
struct FieldOptions {
  std::optional<double> min;
  std::optional<double> max;
  bool min_open = false;  ///< value must be > min (instead of >=)
  bool max_open = false;  ///< value must be < max (instead of <=)
  bool required = false;  ///< the scene must set it
  FieldKind kind = FieldKind::kParameter;
};

/// The type-independent part of a field.
class BaseField {
 public:
  BaseField(Base* owner, const char* name, const char* units, const char* help,
            FieldOptions options);
  BaseField(const BaseField&) = delete;
  BaseField& operator=(const BaseField&) = delete;
  virtual ~BaseField() = default;

  const std::string& name() const { return name_; }
  const std::string& units() const { return units_; }
  const std::string& help() const { return help_; }
  const FieldOptions& options() const { return options_; }
  Base* owner() const { return owner_; }
  virtual std::string type_name() const = 0;
  /// "Class 'path': field 'name'", for messages.
  std::string Describe() const;

  /// The value written as an XML attribute string (what Parse would read back).
  virtual std::string ValueString() const = 0;
  virtual std::string DefaultString() const = 0;

  /// Parses `text` and sets the value, or throws InputError at `location` naming the owner, the
  /// field and what is wrong. A text starting with '@' is a link, resolved later by ResolveLinks.
  void Read(std::string_view text, const SourceLocation& location);

  /// The range constraint violated by the current value, as text, or "" when it is satisfied.
  std::string RangeViolation() const;
  /// Throws InputError when the value is out of range.
  void CheckRange() const;

  bool is_set() const { return is_set_; }  ///< set by the scene or the API (not the default)
  const SourceLocation& location() const { return location_; }
  const std::string& link_path() const { return link_path_; }
  BaseField* parent() const { return parent_; }

  /// Makes this field follow `parent` (same type, checked). nullptr removes the link.
  void SetParent(BaseField* parent, const SourceLocation& location);
  /// Calls f for every number the value holds (used by range checks and numeric access).
  virtual void VisitNumbers(const std::function<void(double)>& f) const = 0;
  /// True when `other` has the same value type.
  virtual bool SameType(const BaseField& other) const = 0;

  /// Incremented at every change of the value; a linked field pulls when it sees a new version.
  std::uint64_t version() const { Update(); return version_; }
  /// Copies from the parent if the parent changed since the last pull.
  virtual void Update() const = 0;

  /// Keeps a copy of the value, which RestoreSnapshot brings back (Reset uses it).
  virtual void SaveSnapshot() = 0;
  virtual void RestoreSnapshot() = 0;

 protected:
  void MarkChanged() { ++version_; }
  virtual std::string ParseInto(std::string_view text) = 0;  // returns an error text

  Base* owner_;
  std::string name_, units_, help_;
  FieldOptions options_;
  bool is_set_ = false;
  SourceLocation location_;
  std::string link_path_;
  BaseField* parent_ = nullptr;
  mutable std::uint64_t version_ = 1;
  mutable std::uint64_t parent_version_ = 0;
};

/// A field holding a T (see field_traits.h for the supported types).
template <typename T>
class Field final : public BaseField {
 public:
  using Traits = FieldTraits<T>;

  Field(Base* owner, const char* name, T default_value, const char* units, const char* help,
        FieldOptions options = {})
      : BaseField(owner, name, units, help, options),
        value_(default_value),
        default_(std::move(default_value)) {}

  /// The current value (pulled from the linked source first, if any).
  const T& value() const {
    Update();
    return value_;
  }
  const T& operator()() const { return value(); }
  /// Writable access; marks the value changed. Keep the reference short-lived.
  T& edit() {
    Update();
    MarkChanged();
    return value_;
  }
  void set(T v) {
    value_ = std::move(v);
    is_set_ = true;
    MarkChanged();
  }
  const T& default_value() const { return default_; }

  std::string type_name() const override { return Traits::TypeName(); }
  std::string ValueString() const override { return Traits::Format(value()); }
  std::string DefaultString() const override { return Traits::Format(default_); }
  bool SameType(const BaseField& other) const override {
    return dynamic_cast<const Field<T>*>(&other) != nullptr;
  }
  void Update() const override {
    if (parent_ == nullptr) return;
    const auto* source = static_cast<const Field<T>*>(parent_);
    const std::uint64_t v = source->version();
    if (v != parent_version_) {
      value_ = source->value();
      parent_version_ = v;
      ++version_;
    }
  }
  void SaveSnapshot() override { snapshot_ = value(); }
  void RestoreSnapshot() override {
    if (snapshot_) {
      value_ = *snapshot_;
      MarkChanged();
    }
  }

  void VisitNumbers(const std::function<void(double)>& f) const override {
    Traits::ForEachNumber(value(), f);
  }

 private:
  std::string ParseInto(std::string_view text) override {
    T parsed = default_;
    std::string error = Traits::Parse(text, &parsed);
    if (error.empty()) {
      value_ = std::move(parsed);
      MarkChanged();
    }
    return error;
  }
  mutable T value_;
  T default_;
  std::optional<T> snapshot_;
};

}  // namespace pliant::core

/// Declares a field member named like its XML attribute (see the top of this file).
#define PLIANT_FIELD(Type, name, default_value, units, help, ...)                      \
  ::pliant::core::Field<Type> name {                                                     \
    this, #name, default_value, units, help __VA_OPT__(, ::pliant::core::FieldOptions{__VA_ARGS__}) \
  }
