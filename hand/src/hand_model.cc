#include "pliant/hand/hand_model.h"

#include <console_bridge/console.h>
#include <tinyxml2.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <mutex>
#include <set>

#include "pliant/core/error.h"
#include "pliant/core/xml_syntax.h"
#include "stl_reader_internal.h"

namespace pliant::hand {
namespace {

using core::SourceLocation;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Collects urdfdom's console_bridge messages so that a parse failure can report them.
class CapturingHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) {
      if (!messages_.empty()) messages_ += "; ";
      messages_ += text;
    }
  }
  const std::string& messages() const { return messages_; }

 private:
  std::string messages_;
};

std::mutex& ConsoleMutex() {
  static std::mutex mutex;
  return mutex;
}

Eigen::Isometry3d ToIsometry(const urdf::Pose& pose) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() =
      Eigen::Quaterniond(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z)
          .normalized()
          .toRotationMatrix();
  X.translation() << pose.position.x, pose.position.y, pose.position.z;
  return X;
}

std::string ResolveMeshPath(const std::string& filename, const std::string& directory) {
  std::string name = filename;
  if (name.rfind("file://", 0) == 0) name = name.substr(7);
  if (name.rfind("package://", 0) == 0) return name;  // reported when the mesh is needed
  std::filesystem::path path(name);
  if (path.is_relative() && !directory.empty()) path = std::filesystem::path(directory) / path;
  return path.lexically_normal().string();
}

std::string JoinNames(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + ("'" + n + "'");
  return out;
}

}  // namespace

HandModel HandModel::FromUrdfFile(const std::string& path, const HandModelOptions& options) {
  std::ifstream file(path);
  PLIANT_CHECK_INPUT(file.good(), SourceLocation{path}, "cannot open URDF file");
  const std::string xml((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  HandModelOptions resolved = options;
  if (resolved.mesh_directory.empty()) {
    resolved.mesh_directory = std::filesystem::path(path).parent_path().string();
  }
  return FromUrdfString(xml, path, resolved);
}

HandModel HandModel::FromUrdfString(const std::string& xml, const std::string& source_name,
                                    const HandModelOptions& options) {
  const SourceLocation file{source_name};
  auto at = [&](int line) { return SourceLocation{source_name, line}; };

  // 1. Well-formed XML and the document order and lines of <link>/<joint> (urdfdom keeps
  //    neither: its maps are sorted by name and carry no line numbers).
  tinyxml2::XMLDocument doc;
  const tinyxml2::XMLError xml_status = doc.Parse(xml.c_str(), xml.size());
  if (xml_status != tinyxml2::XML_SUCCESS) {
    const core::InputError e = core::XmlSyntaxError(source_name, xml, doc.ErrorName(),
                                                    doc.ErrorLineNum(), doc.ErrorStr());
    throw core::InputError(e.location(), "malformed URDF: " + e.message());
  }
  const tinyxml2::XMLElement* robot = doc.RootElement();
  PLIANT_CHECK_INPUT(robot != nullptr && std::string_view(robot->Name()) == "robot",
                     at(robot ? robot->GetLineNum() : 0),
                     "malformed URDF: the root element must be <robot>, got <",
                     robot ? robot->Name() : "", ">");
  std::vector<std::pair<std::string, int>> link_elements;
  std::vector<std::pair<std::string, int>> joint_elements;
  std::map<std::string, int> link_lines, joint_lines;
  for (const tinyxml2::XMLElement* e = robot->FirstChildElement(); e; e = e->NextSiblingElement()) {
    const std::string_view tag = e->Name();
    if (tag != "link" && tag != "joint") continue;
    const char* name = e->Attribute("name");
    PLIANT_CHECK_INPUT(name != nullptr && *name != '\0', at(e->GetLineNum()), "malformed URDF: <",
                       tag, "> without a name");
    auto& lines = tag == "link" ? link_lines : joint_lines;
    PLIANT_CHECK_INPUT(lines.emplace(name, e->GetLineNum()).second, at(e->GetLineNum()),
                       "malformed URDF: duplicate ", tag, " name '", name, "' (first on line ",
                       lines[name], ")");
    (tag == "link" ? link_elements : joint_elements).emplace_back(name, e->GetLineNum());
  }

  // 2. Mimic references are checked before urdfdom sees the file: it accepts a mimic of a
  //    missing joint silently, and a cycle has no meaning.
  {
    std::map<std::string, std::string> mimic_of;
    for (const tinyxml2::XMLElement* e = robot->FirstChildElement("joint"); e;
         e = e->NextSiblingElement("joint")) {
      if (const tinyxml2::XMLElement* mimic = e->FirstChildElement("mimic")) {
        const char* target = mimic->Attribute("joint");
        PLIANT_CHECK_INPUT(target != nullptr && *target != '\0', at(mimic->GetLineNum()), "joint '",
                           e->Attribute("name"), "': <mimic> needs a joint attribute");
        PLIANT_CHECK_INPUT(joint_lines.count(target) > 0, at(mimic->GetLineNum()), "joint '",
                           e->Attribute("name"), "' mimics joint '", target,
                           "', which does not exist");
        mimic_of[e->Attribute("name")] = target;
      }
    }
    for (const auto& [start, unused] : mimic_of) {
      std::vector<std::string> chain{start};
      std::string current = start;
      while (mimic_of.count(current)) {
        current = mimic_of[current];
        const bool seen = std::find(chain.begin(), chain.end(), current) != chain.end();
        chain.push_back(current);
        if (seen) {
          std::string path;
          for (const std::string& n : chain) path += (path.empty() ? "" : " -> ") + n;
          PLIANT_CHECK_INPUT(false, at(joint_lines[start]), "mimic cycle: ", path);
        }
      }
    }
  }

  // 3. urdfdom builds the tree (links, joints, root) and checks the rest of the schema.
  urdf::ModelInterfaceSharedPtr urdf;
  std::string parser_messages;
  {
    std::lock_guard<std::mutex> lock(ConsoleMutex());
    CapturingHandler handler;
    console_bridge::useOutputHandler(&handler);
    urdf = urdf::parseURDF(xml);
    console_bridge::restorePreviousOutputHandler();
    parser_messages = handler.messages();
  }
  PLIANT_CHECK_INPUT(urdf != nullptr, file, "malformed URDF (urdfdom): ",
                     parser_messages.empty() ? "parse failed" : parser_messages);

  HandModel model;
  model.name_ = urdf->getName();
  model.source_ = source_name;

  std::map<std::string, int> link_index;
  for (const auto& [name, line] : link_elements) {
    link_index[name] = static_cast<int>(model.links_.size());
    model.links_.emplace_back();
    model.links_.back().name = name;
  }
  // Movable joints in document order.
  std::map<std::string, int> joint_index;
  for (const auto& [name, line] : joint_elements) {
    const urdf::JointConstSharedPtr j = urdf->getJoint(name);
    PLIANT_ASSERT(j != nullptr, "urdfdom dropped joint ", name);
    const int parent = link_index.at(j->parent_link_name);
    const int child = link_index.at(j->child_link_name);
    Link& child_link = model.links_[child];
    child_link.parent_link = parent;
    child_link.X_PL = ToIsometry(j->parent_to_joint_origin_transform);
    if (j->type == urdf::Joint::FIXED) continue;
    PLIANT_CHECK_INPUT(j->type == urdf::Joint::REVOLUTE || j->type == urdf::Joint::CONTINUOUS ||
                           j->type == urdf::Joint::PRISMATIC,
                       at(line), "joint '", name,
                       "': only revolute, continuous, prismatic and fixed joints are supported in "
                       "a hand model");
    Joint joint;
    joint.name = name;
    joint.source_line = line;
    joint.parent_link = parent;
    joint.child_link = child;
    joint.X_PJ = child_link.X_PL;
    joint.type = j->type == urdf::Joint::REVOLUTE     ? JointType::kRevolute
                 : j->type == urdf::Joint::CONTINUOUS ? JointType::kContinuous
                                                      : JointType::kPrismatic;
    const Eigen::Vector3d axis(j->axis.x, j->axis.y, j->axis.z);
    PLIANT_CHECK_INPUT(axis.norm() > 1e-12, at(line), "joint '", name, "': the axis is zero");
    joint.axis = axis.normalized();
    joint.lower = -kInf;
    joint.upper = kInf;
    joint.velocity = kInf;
    if (j->limits) {
      if (joint.type != JointType::kContinuous) {
        joint.lower = j->limits->lower;
        joint.upper = j->limits->upper;
      }
      if (j->limits->velocity > 0) joint.velocity = j->limits->velocity;
    }
    PLIANT_CHECK_INPUT(joint.lower <= joint.upper, at(line), "joint '", name, "': lower limit ",
                       joint.lower, " > upper limit ", joint.upper);
    child_link.parent_joint = static_cast<int>(model.joints_.size());
    joint_index[name] = static_cast<int>(model.joints_.size());
    model.joints_.push_back(joint);
  }
  for (Joint& joint : model.joints_) {
    const urdf::JointConstSharedPtr j = urdf->getJoint(joint.name);
    if (!j->mimic) continue;
    const auto it = joint_index.find(j->mimic->joint_name);
    PLIANT_CHECK_INPUT(it != joint_index.end(), at(joint.source_line), "joint '", joint.name,
                       "' mimics joint '", j->mimic->joint_name,
                       "', which is fixed; only movable joints can be mimicked");
    joint.mimic_joint = it->second;
    joint.mimic_multiplier = j->mimic->multiplier;
    joint.mimic_offset = j->mimic->offset;
  }
  for (Link& link : model.links_) {
    const urdf::LinkConstSharedPtr l = urdf->getLink(link.name);
    for (const urdf::VisualSharedPtr& visual : l->visual_array) {
      if (!visual || !visual->geometry || visual->geometry->type != urdf::Geometry::MESH) continue;
      const auto* mesh = static_cast<const urdf::Mesh*>(visual->geometry.get());
      link.meshes.push_back(
          VisualMesh{.path = ResolveMeshPath(mesh->filename, options.mesh_directory),
                     .X_LV = ToIsometry(visual->origin),
                     .scale = Eigen::Vector3d(mesh->scale.x, mesh->scale.y, mesh->scale.z)});
    }
  }
  model.Finalize(options);
  return model;
}

void HandModel::Finalize(const HandModelOptions& options) {
  const SourceLocation file{source_};
  const int nq = num_joints();
  const int nl = num_links();
  PLIANT_CHECK_INPUT(nq > 0, file, "the URDF has no movable joint; a hand needs at least one");

  // Motors.
  std::vector<int> actuated;
  for (int i = 0; i < nq; ++i) {
    if (joints_[i].mimic_joint < 0) actuated.push_back(i);
  }
  if (options.motor_order.empty()) {
    for (int i : actuated) motors_.push_back(Motor{.name = joints_[i].name, .joint = i});
  } else {
    std::vector<std::string> actuated_names;
    for (int i : actuated) actuated_names.push_back(joints_[i].name);
    for (const std::string& name : options.motor_order) {
      const int j = JointIndex(name);
      PLIANT_CHECK_INPUT(j >= 0 && joints_[j].mimic_joint < 0, file, "motor_order names '", name,
                         "', which is not an actuated joint; the actuated joints are ",
                         JoinNames(actuated_names));
      PLIANT_CHECK_INPUT(MotorIndex(name) < 0, file, "motor_order names '", name, "' twice");
      motors_.push_back(Motor{.name = name, .joint = j});
    }
    PLIANT_CHECK_INPUT(motors_.size() == actuated.size(), file, "motor_order has ", motors_.size(),
                       " names but the URDF has ", actuated.size(),
                       " actuated joints: ", JoinNames(actuated_names));
  }
  const int nm = num_motors();

  // S_m and q_0 by composing mimic chains (acyclic, checked at parse time).
  synergy_ = Eigen::MatrixXd::Zero(nq, nm);
  synergy_offset_ = Eigen::VectorXd::Zero(nq);
  std::vector<int> joint_motor(nq, -1);
  for (int k = 0; k < nm; ++k) joint_motor[motors_[k].joint] = k;
  for (int i = 0; i < nq; ++i) {
    double coefficient = 1, offset = 0;
    int j = i;
    while (joints_[j].mimic_joint >= 0) {  // q_j = k q_master + c
      offset += coefficient * joints_[j].mimic_offset;
      coefficient *= joints_[j].mimic_multiplier;
      j = joints_[j].mimic_joint;
    }
    synergy_(i, joint_motor[j]) = coefficient;
    synergy_offset_(i) = offset;
  }
  for (int i = 0; i < nq; ++i) {
    for (int k = 0; k < nm; ++k) {
      if (synergy_(i, k) != 0) synergy_entries_.push_back({i, k, synergy_(i, k)});
    }
  }
  for (int k = 0; k < nm; ++k) {
    Motor& motor = motors_[k];
    const Joint& joint = joints_[motor.joint];
    motor.lower = joint.lower;
    motor.upper = joint.upper;
    motor.velocity = joint.velocity;
    if (!options.tighten_motor_limits_to_coupled_joints) continue;
    for (int i = 0; i < nq; ++i) {
      const double s = synergy_(i, k);
      if (s == 0) continue;
      double lo = (joints_[i].lower - synergy_offset_(i)) / s;
      double hi = (joints_[i].upper - synergy_offset_(i)) / s;
      if (s < 0) std::swap(lo, hi);
      motor.lower = std::max(motor.lower, lo);
      motor.upper = std::min(motor.upper, hi);
    }
    PLIANT_CHECK_INPUT(motor.lower <= motor.upper, file, "motor '", motor.name,
                       "': the limits of the joints it drives leave an empty range");
  }

  // Tree: the root, children lists, body of each link (breadth first from the root).
  int root = -1;
  std::vector<std::vector<int>> children(nl);
  for (int l = 0; l < nl; ++l) {
    if (links_[l].parent_link < 0) {
      PLIANT_ASSERT(root < 0, "urdfdom accepted two roots");
      root = l;
    } else {
      children[links_[l].parent_link].push_back(l);
    }
  }
  PLIANT_ASSERT(root >= 0);
  link_body_.assign(nl, -1);
  link_in_body_.assign(nl, Eigen::Isometry3d::Identity());
  joint_parent_.assign(nq, -1);
  joint_fixed_.assign(nq, Eigen::Isometry3d::Identity());
  std::deque<int> queue{root};
  while (!queue.empty()) {
    const int l = queue.front();
    queue.pop_front();
    const Link& link = links_[l];
    if (link.parent_joint >= 0) {
      const int j = link.parent_joint;
      joint_parent_[j] = link_body_[link.parent_link];
      joint_fixed_[j] = link_in_body_[link.parent_link] * joints_[j].X_PJ;
      topo_order_.push_back(j);
      link_body_[l] = j;
    } else if (link.parent_link >= 0) {
      link_body_[l] = link_body_[link.parent_link];
      link_in_body_[l] = link_in_body_[link.parent_link] * link.X_PL;
    }
    for (int c : children[l]) queue.push_back(c);
  }
  PLIANT_ASSERT(static_cast<int>(topo_order_.size()) == nq);

  // Fingertips.
  std::vector<FingertipSpec> specs = options.fingertips;
  if (specs.empty()) {
    for (int l = 0; l < nl; ++l) {
      if (children[l].empty() && link_body_[l] >= 0) {
        specs.push_back(
            FingertipSpec{.name = links_[l].name, .link = links_[l].name, .p_LT = std::nullopt});
      }
    }
  }
  for (const FingertipSpec& spec : specs) {
    PLIANT_CHECK_INPUT(!spec.name.empty(), file, "a fingertip needs a name (link '", spec.link,
                       "')");
    PLIANT_CHECK_INPUT(FingertipIndex(spec.name) < 0, file, "fingertip name '", spec.name,
                       "' used twice");
    const int l = LinkIndex(spec.link);
    PLIANT_CHECK_INPUT(l >= 0, file, "fingertip '", spec.name, "': link '", spec.link,
                       "' does not exist");
    Fingertip tip{.name = spec.name, .link = l};
    if (spec.p_LT) {
      PLIANT_CHECK_INPUT(spec.p_LT->allFinite(), file, "fingertip '", spec.name,
                         "': the point must be finite");
      tip.p_LT = *spec.p_LT;
    } else {
      PLIANT_CHECK_INPUT(!links_[l].meshes.empty(), file, "fingertip '", spec.name, "': link '",
                         spec.link,
                         "' has no visual mesh, so the default tip point (the mesh "
                         "tip along local +x) is undefined; give the point explicitly");
      double x_max = -kInf;
      for (const VisualMesh& mesh : links_[l].meshes) {
        PLIANT_CHECK_INPUT(mesh.path.rfind("package://", 0) != 0, file, "fingertip '", spec.name,
                           "': mesh '", mesh.path,
                           "' uses package://, which Pliant does not resolve; use a path "
                           "relative to the URDF or give the tip point explicitly");
        for (const Eigen::Vector3d& v : internal::ReadStlVertices(mesh.path)) {
          x_max = std::max(x_max, (mesh.X_LV * mesh.scale.cwiseProduct(v)).x());
        }
      }
      tip.p_LT = Eigen::Vector3d(x_max, 0, 0);
    }
    fingertips_.push_back(tip);
    tip_body_.push_back(link_body_[l]);
    tip_in_body_.push_back(link_in_body_[l] * tip.p_LT);
  }
  const int nf = num_fingertips();
  support_.assign(nf, {});
  fingertip_motors_.assign(nf, {});
  for (int f = 0; f < nf; ++f) {
    for (int j = tip_body_[f]; j >= 0; j = joint_parent_[j]) support_[f].push_back(j);
    std::sort(support_[f].begin(), support_[f].end());
    for (int k = 0; k < nm; ++k) {
      for (int j : support_[f]) {
        if (synergy_(j, k) != 0) {
          fingertip_motors_[f].push_back(k);
          break;
        }
      }
    }
  }
}

Eigen::VectorXd HandModel::motor_lower() const {
  Eigen::VectorXd v(num_motors());
  for (int k = 0; k < num_motors(); ++k) v(k) = motors_[k].lower;
  return v;
}

Eigen::VectorXd HandModel::motor_upper() const {
  Eigen::VectorXd v(num_motors());
  for (int k = 0; k < num_motors(); ++k) v(k) = motors_[k].upper;
  return v;
}

Eigen::VectorXd HandModel::motor_velocity_limit() const {
  Eigen::VectorXd v(num_motors());
  for (int k = 0; k < num_motors(); ++k) v(k) = motors_[k].velocity;
  return v;
}

Eigen::VectorXd HandModel::JointPositions(const Eigen::Ref<const Eigen::VectorXd>& m) const {
  PLIANT_CHECK_INPUT(m.size() == num_motors(), SourceLocation{},
                     "HandModel::JointPositions: motor vector has size ", m.size(), ", expected ",
                     num_motors(), " (one per motor of '", name_, "')");
  return synergy_ * m + synergy_offset_;
}

namespace {
template <typename T>
int FindByName(const std::vector<T>& items, std::string_view name) {
  for (size_t i = 0; i < items.size(); ++i) {
    if (items[i].name == name) return static_cast<int>(i);
  }
  return -1;
}
}  // namespace

int HandModel::JointIndex(std::string_view name) const { return FindByName(joints_, name); }
int HandModel::MotorIndex(std::string_view name) const { return FindByName(motors_, name); }
int HandModel::LinkIndex(std::string_view name) const { return FindByName(links_, name); }
int HandModel::FingertipIndex(std::string_view name) const { return FindByName(fingertips_, name); }

int HandModel::FingertipIndexOrThrow(std::string_view name) const {
  const int f = FingertipIndex(name);
  if (f < 0) {
    std::vector<std::string> names;
    for (const Fingertip& tip : fingertips_) names.push_back(tip.name);
    PLIANT_CHECK_INPUT(false, SourceLocation{source_}, "no fingertip named '", name,
                       "'; the fingertips are ", JoinNames(names));
  }
  return f;
}

}  // namespace pliant::hand
