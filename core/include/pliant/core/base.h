// The common part of nodes and components: a name, typed fields and links, and where in the
// scene file the object was declared.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "pliant/core/error.h"
#include "pliant/core/field.h"

namespace pliant::core {

class BaseLink;

class Base {
 public:
  Base() = default;
  Base(const Base&) = delete;
  Base& operator=(const Base&) = delete;
  virtual ~Base() = default;

  const std::string& name() const { return name_.value(); }
  void set_name(std::string name) { name_.set(std::move(name)); }

  /// The registered class name ("TetrahedronFEMForceField"), or "Node".
  virtual std::string class_name() const = 0;
  /// Absolute path in the scene: "/object/fem" for a component, "/object" for a node.
  virtual std::string path() const = 0;
  /// "TetrahedronFEMForceField '/object/fem'", for messages.
  std::string Describe() const;

  /// Fields in declaration order (the name field first).
  const std::vector<BaseField*>& fields() const { return fields_; }
  const std::vector<BaseLink*>& links() const { return links_; }
  BaseField* FindField(std::string_view name) const;
  BaseLink* FindLink(std::string_view name) const;

  /// Where the object was declared (file and line of its XML element), if it came from a file.
  const SourceLocation& location() const { return location_; }
  void set_location(SourceLocation location) { location_ = std::move(location); }

  /// Sets a field or a link from its attribute text, as the XML loader does. Throws InputError
  /// (at `location`) on an unknown name, an unparsable value or an output field.
  void SetAttribute(std::string_view attribute, std::string_view text,
                    const SourceLocation& location);

 private:
  friend class BaseField;
  friend class BaseLink;
  std::vector<BaseField*> fields_;  // declared before any field member: initialised first
  std::vector<BaseLink*> links_;
  SourceLocation location_;

 protected:
  Field<std::string> name_{this, "name", "", "",
                           "Name of this object, unique among the objects of its node"};
};

}  // namespace pliant::core
