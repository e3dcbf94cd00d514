// The constant kinematic model of a robot hand read from a URDF: the kinematic tree, the
// movable joints with their axes, origins and limits, the motors, the mechanical synergies
// derived from the `<mimic>` couplings, and the fingertip points.
//
// Joint space and motor space (the synergy model of [Ficuciello 2018], [Prattichizzo 2013]):
//
//     q = S_m m + q_0,        q ∈ R^{n_q} (movable joints), m ∈ R^{n_m} (motors),
//
// where a motor is a movable joint without `<mimic>` and a joint with
// `<mimic joint="J" multiplier="k" offset="c"/>` follows q = k q_J + c. Chains of mimics are
// composed (j3 mimics j2 which mimics m0 gives one row), so S_m (n_q x n_m) is dense over the
// motors that drive each joint. For the SCHUNK S5FH S_m is 20 x 9 and q_0 = 0.
//
// Units: metres, radians (prismatic joints: metres), seconds. The model is immutable after
// loading; the mutable state lives in KinematicsData (kinematics.h).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace pliant::hand {

enum class JointType { kRevolute, kContinuous, kPrismatic };

/// A movable URDF joint. Its frame is the child link frame (URDF convention): X_PC(q) =
/// X_PJ * motion(axis, q), with X_PJ the joint `<origin>` in the parent link frame.
struct Joint {
  std::string name;
  JointType type = JointType::kRevolute;
  int parent_link = -1;  ///< index into HandModel::links()
  int child_link = -1;
  Eigen::Isometry3d X_PJ = Eigen::Isometry3d::Identity();  ///< origin in the parent link frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();         ///< unit axis in the joint frame
  double lower = 0;                                        ///< rad (m); -inf for continuous joints
  double upper = 0;                                        ///< rad (m); +inf for continuous joints
  double velocity = 0;  ///< URDF velocity limit, rad/s (m/s); +inf when absent
  /// Mimic coupling as written in the URDF (-1: the joint is a motor).
  int mimic_joint = -1;
  double mimic_multiplier = 1;
  double mimic_offset = 0;
  int source_line = 0;  ///< line of the `<joint>` element in the URDF
};

/// A visual mesh of a link: vertices v (mesh file units, metres expected) map to the link frame
/// as p_L = X_LV * (scale ⊙ v).
struct VisualMesh {
  std::string path;  ///< resolved file path
  Eigen::Isometry3d X_LV = Eigen::Isometry3d::Identity();
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
};

struct Link {
  std::string name;
  int parent_link = -1;   ///< -1 for the root
  int parent_joint = -1;  ///< movable joint between parent and this link, -1 if fixed or root
  /// Pose in the parent link frame at q = 0 (fixed joints) or the joint origin (movable joints).
  Eigen::Isometry3d X_PL = Eigen::Isometry3d::Identity();
  std::vector<VisualMesh> meshes;
};

/// An actuated joint (a motor channel): m_i drives joint `joint` and its mimics.
struct Motor {
  std::string name;  ///< the actuated joint's name
  int joint = -1;
  double lower = 0;     ///< rad; position limit used by the controllers
  double upper = 0;     ///< rad
  double velocity = 0;  ///< rad/s; URDF velocity limit (+inf when absent)
};

/// A fingertip: point p_LT (metres) fixed in link `link`.
struct Fingertip {
  std::string name;
  int link = -1;
  Eigen::Vector3d p_LT = Eigen::Vector3d::Zero();
};

/// Where a fingertip is. Without `p_LT` the point is the tip of the link's visual meshes along
/// the link's local +x axis: p_LT = (max_v x_L(v), 0, 0), the largest x over all mesh vertices
/// expressed in the link frame (the S5FH finger links point along +x; see docs/hand.md).
struct FingertipSpec {
  std::string name;
  std::string link;
  std::optional<Eigen::Vector3d> p_LT;
};

struct HandModelOptions {
  /// Motor (column) order of S_m by actuated-joint name. Empty: the URDF document order.
  /// Otherwise it must name every actuated joint exactly once.
  std::vector<std::string> motor_order;
  /// Fingertips. Empty: one per leaf link that some movable joint moves, named after the link,
  /// with the default mesh-tip point.
  std::vector<FingertipSpec> fingertips;
  /// Narrow each motor's range so that every joint it drives stays within its own URDF limit
  /// (the S5FH j15 and the spread joints hit their limits before their motors do). Default off:
  /// the motor range is the actuated joint's limit, as the driver accepts it.
  bool tighten_motor_limits_to_coupled_joints = false;
  /// Directory that relative mesh paths are resolved against when loading from a string
  /// (FromUrdfFile uses the URDF's directory).
  std::string mesh_directory;
};

/// The immutable hand model. Build with FromUrdfFile / FromUrdfString; bad input throws
/// pliant::core::InputError with a `file:line: error: ...` message.
class HandModel {
 public:
  static HandModel FromUrdfFile(const std::string& path, const HandModelOptions& options = {});
  /// `source_name` is used in error messages (for instance the file the text came from).
  static HandModel FromUrdfString(const std::string& xml, const std::string& source_name,
                                  const HandModelOptions& options = {});

  const std::string& name() const { return name_; }
  const std::string& source() const { return source_; }
  int num_joints() const { return static_cast<int>(joints_.size()); }
  int num_motors() const { return static_cast<int>(motors_.size()); }
  int num_links() const { return static_cast<int>(links_.size()); }
  int num_fingertips() const { return static_cast<int>(fingertips_.size()); }

  const std::vector<Joint>& joints() const { return joints_; }
  const std::vector<Link>& links() const { return links_; }
  const std::vector<Motor>& motors() const { return motors_; }
  const std::vector<Fingertip>& fingertips() const { return fingertips_; }

  /// S_m, n_q x n_m: q = S_m m + q_0.
  const Eigen::MatrixXd& synergy_matrix() const { return synergy_; }
  /// q_0, n_q: the composed mimic offsets (zero for motors).
  const Eigen::VectorXd& synergy_offset() const { return synergy_offset_; }
  Eigen::VectorXd motor_lower() const;           ///< n_m, rad
  Eigen::VectorXd motor_upper() const;           ///< n_m, rad
  Eigen::VectorXd motor_velocity_limit() const;  ///< n_m, rad/s

  /// q = S_m m + q_0. Throws InputError when m has the wrong size.
  Eigen::VectorXd JointPositions(const Eigen::Ref<const Eigen::VectorXd>& m) const;

  /// Index by name, or -1 when absent.
  int JointIndex(std::string_view name) const;
  int MotorIndex(std::string_view name) const;
  int LinkIndex(std::string_view name) const;
  int FingertipIndex(std::string_view name) const;
  /// Same, but throws InputError naming the missing entry and the choices.
  int FingertipIndexOrThrow(std::string_view name) const;

  /// Movable joints on the path root -> fingertip `f` (ascending index).
  const std::vector<int>& fingertip_support(int f) const { return support_[f]; }
  /// Motors whose synergy column moves fingertip `f` (ascending index).
  const std::vector<int>& fingertip_motors(int f) const { return fingertip_motors_[f]; }

  // ---- Precomputed tree for the kinematics hot path (see kinematics.cc). -------------------
  /// Movable joints in topological order (every joint after its nearest movable ancestor).
  const std::vector<int>& topological_order() const { return topo_order_; }
  /// Nearest movable ancestor joint of joint i (-1: the root frame).
  const std::vector<int>& joint_parent() const { return joint_parent_; }
  /// Fixed transform from the parent body frame (ancestor joint's child link, or the root link)
  /// to joint i's origin frame (the fixed joints in between folded in).
  const std::vector<Eigen::Isometry3d>& joint_fixed_transform() const { return joint_fixed_; }
  /// Body of link l: the nearest movable joint at or above it (-1: rigidly on the root), and
  /// the fixed pose of the link in that body frame.
  const std::vector<int>& link_body() const { return link_body_; }
  const std::vector<Eigen::Isometry3d>& link_in_body() const { return link_in_body_; }
  /// Fingertip f: its body and the point in the body frame.
  const std::vector<int>& fingertip_body() const { return tip_body_; }
  const std::vector<Eigen::Vector3d>& fingertip_in_body() const { return tip_in_body_; }
  struct SynergyEntry {
    int joint;
    int motor;
    double coefficient;
  };
  /// Non-zero entries of S_m.
  const std::vector<SynergyEntry>& synergy_entries() const { return synergy_entries_; }

 private:
  HandModel() = default;
  void Finalize(const HandModelOptions& options);

  std::string name_;
  std::string source_;
  std::vector<Joint> joints_;
  std::vector<Link> links_;
  std::vector<Motor> motors_;
  std::vector<Fingertip> fingertips_;
  Eigen::MatrixXd synergy_;
  Eigen::VectorXd synergy_offset_;
  std::vector<std::vector<int>> support_;
  std::vector<std::vector<int>> fingertip_motors_;
  std::vector<int> topo_order_;
  std::vector<int> joint_parent_;
  std::vector<Eigen::Isometry3d> joint_fixed_;
  std::vector<int> link_body_;
  std::vector<Eigen::Isometry3d> link_in_body_;
  std::vector<int> tip_body_;
  std::vector<Eigen::Vector3d> tip_in_body_;
  std::vector<SynergyEntry> synergy_entries_;
};

}  // namespace pliant::hand
