// Unilateral contacts found on a FEM body by some detector, as constraint rows: what the
// inverse problem with contacts (contact_qp.h, InverseFemSolver's `contacts`) needs from a
// collision pipeline. The contact plugin's LagrangianContactResponse implements it (FCL on the
// rigid models it links); the inverse module itself detects nothing.
//
// A found contact is one unilateral row: the object point p(x) (a vertex or a point of a
// surface triangle, constraint_rows.h) along the unit normal n that points from the rigid shape
// into the object, so that a force lambda >= 0 along the row pushes the object out; its gap
// g(x) = n . p(x) - n . p(x_found) + gap_found (m) is linear in x for the detected normal.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "pliant/inverse/constraint_rows.h"

namespace pliant::inverse {

class UnilateralContactSource {
 public:
  struct Found {
    ConstraintRow row;         ///< object point along the contact normal (into the object)
    double gap = 0;            ///< signed distance at the state it was found at (m)
    std::array<int, 4> key{};  ///< identifies the contact across detections (shape, nodes)
  };
  virtual ~UnilateralContactSource() = default;

  /// Once, at the solver's BwdInit: the body's node count and rest positions (3N, m).
  virtual void AttachContacts(int num_nodes, const Eigen::VectorXd& x_rest) = 0;
  /// The rigid shapes where they are at `time` (s).
  virtual void PoseContactShapes(double time) = 0;
  /// After a scene Reset: the shapes at `time`, with no motion history.
  virtual void ResetContactShapes(double time) = 0;
  /// The contacts at positions x (3N, m), replacing those of the last call.
  virtual void DetectUnilateral(const Eigen::VectorXd& x, std::vector<Found>& found) = 0;
  /// Outputs for the contacts of the last DetectUnilateral: the force along each row (N, >= 0),
  /// its gap (m) and the object points at the positions x (3N, m) that end the step ending at
  /// `time`.
  virtual void ReportUnilateral(const Eigen::VectorXd& forces, const Eigen::VectorXd& gaps,
                                const Eigen::VectorXd& x, double time) = 0;
  /// The Coulomb coefficient the source asks for (the inverse problem's rows are frictionless).
  virtual double ContactFriction() const = 0;
};

}  // namespace pliant::inverse
