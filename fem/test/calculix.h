// CalculiX harness (test support, not part of the library): writes a CalculiX input deck for a
// tetrahedral mesh, runs `ccx` (Debian package calculix-ccx) and reads the nodal displacements
// back, so that tests can compare Pliant with an independent finite-element code on the same
// geometry. See docs/meshes.md ("CalculiX as an independent reference").
//
// Units: SI throughout (m, N, Pa). Node numbers in the deck are point index + 1; for C3D10 the
// mid-edge nodes follow the corners (numbered in the order of `MidEdges`). Element node order is
// CalculiX's (= Abaqus'): corners 1-4 of a positive tetrahedron, then the mid-edge nodes of edges
// 1-2, 2-3, 3-1, 1-4, 2-4, 3-4.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "pliant/fem/tet_mesh.h"

namespace pliant::fem::calculix {

enum class Element {
  kC3D4,   ///< linear tetrahedron (the same element as Pliant's)
  kC3D10,  ///< quadratic tetrahedron on the same corners, mid-edge nodes at edge midpoints
};

/// A uniform traction (N/m^2) on a boundary triangle; it becomes the consistent nodal loads of
/// the element type: A t / 3 on each corner for C3D4; 0 on the corners and A t / 3 on each
/// mid-edge node for the 6-node triangle face of C3D10.
struct Traction {
  Triangle triangle;
  Vec3 traction;
};

/// One load case of a multi-step analysis (Problem::steps): its loads replace the previous
/// step's (*CLOAD, OP=NEW), and the analysis starts from the previous step's equilibrium.
struct LoadStep {
  std::vector<std::pair<int, Vec3>> point_forces;  ///< nodal forces (N) on corner points
  std::vector<Traction> tractions;
};

/// A rigid frictionless table: the half-space normal . x >= offset, which pushes on the listed
/// nodes and never pulls (unilateral contact). Each node gets a CalculiX GAPUNI element to a
/// fixed ground node with the node's rest distance to the plane as clearance: the gap closes
/// when the node's displacement along -normal reaches it. A gap is a plane, so in-plane sliding
/// leaves it exact (no friction, no small-sliding error). Closed, it is a spring of `stiffness`
/// (N/m per node), so that a node pressed by f sinks f / stiffness into the table; open, it
/// carries nothing. Needs `nlgeom` (the contact state is found by the nonlinear iterations).
struct Table {
  Vec3 normal = Vec3::UnitZ();  ///< unit, into the half-space of the object
  double offset = 0.0;          ///< m
  double stiffness = 0.0;       ///< N/m per node, > 0
  /// CalculiX's f_inf: what an open gap still carries (N) far from closing. Its default, 1e-3 N,
  /// is the order of this project's loads; much less (1e-12 N) stalls CalculiX's convergence
  /// test once part of a base lifts off (a 10,000-node box on its table).
  double open_force = 1e-7;
  /// Corner points that may touch the table (with C3D10 also the mid-edge node of every edge
  /// between two of them).
  std::vector<int> points;
};

struct Problem {
  TetMesh mesh;  ///< positive linear tetrahedra
  Element element = Element::kC3D4;
  double young_modulus = 0.0;  ///< E (Pa), > 0
  double poisson_ratio = 0.0;  ///< nu, in (-1, 0.5)
  /// Points with all three translations fixed, and (point, dof 0..2) pairs fixed to zero. With
  /// C3D10 a mid-edge node gets the dofs fixed at both ends of its edge.
  std::vector<int> fixed_points;
  std::vector<std::pair<int, int>> fixed_dofs;
  std::vector<std::pair<int, Vec3>> point_forces;  ///< nodal forces (N) on corner points
  std::vector<Traction> tractions;
  /// Optional unilateral support (Table::points non-empty); its reaction is part of the printed
  /// reactions.
  Table table;
  /// Geometric nonlinearity (total Lagrangian, *STEP, NLGEOM). CalculiX's CLOAD keeps its
  /// direction (not a follower load), like Pliant's constant point forces.
  bool nlgeom = false;
  /// With nlgeom: the initial and maximum increment as a fraction of the load; CalculiX cuts it
  /// when an increment does not converge.
  double initial_increment = 0.05;
  double max_increment = 0.1;
  /// With nlgeom: the smallest increment before ccx gives up (a step that needs more cuts is
  /// reported as not converged instead of crawling).
  double min_increment = 1e-6;
  /// Non-empty: one *STEP per entry (step time 1 each, so step k ends at total time k), each
  /// printed once, at its end; `point_forces` and `tractions` above must then be empty.
  std::vector<LoadStep> steps;
  /// Print the total reaction force of the nodes with a fixed dof (corner and mid-edge) and of
  /// the table at the end of each step (Result::steps[k].reaction).
  bool print_reactions = false;
};

/// The end of one step of a multi-step analysis.
struct StepResult {
  std::vector<Vec3> displacements;           ///< #V corner displacements (m)
  std::vector<Vec3> mid_edge_displacements;  ///< C3D10: one per MidEdges() edge
  Vec3 reaction = Vec3::Zero();              ///< N, with print_reactions
  int increments = 0;                        ///< converged increments of the step (.sta)
};

struct Result {
  std::vector<Vec3> displacements;           ///< #V corner displacements (m) from the .dat file
  std::vector<Vec3> frd_displacements;       ///< the same from the .frd file (6 significant digits)
  std::vector<Vec3> mid_edge_displacements;  ///< C3D10: one per MidEdges() edge
  double final_time = 0.0;                   ///< step time of the last printed increment (1 = done)
  int increments = 0;                        ///< printed increments
  std::vector<StepResult> steps;             ///< with Problem::steps: one per step
  std::filesystem::path work_dir;            ///< where the deck and the outputs are
};

/// Sorted unique edges (a < b) of the tetrahedra, the order of the C3D10 mid-edge nodes.
std::vector<std::array<int, 2>> MidEdges(const TetMesh& mesh);

/// The input deck (text of job.inp).
std::string WriteDeck(const Problem& problem);

/// True when `ccx` is on the PATH.
bool CalculixAvailable();

/// Writes `work_dir/job.inp`, runs `ccx -i job` there (one OpenMP thread) and parses the results.
/// Throws std::runtime_error with the tail of the log when ccx fails or does not reach the end
/// of the step (of every step, with Problem::steps; the corner fields of the Result are then the
/// last step's and frd_displacements is empty).
Result RunCalculix(const Problem& problem, const std::filesystem::path& work_dir);

/// Displacements of nodes 1..num_nodes from the last "displacements (vx,vy,vz)" block of a .dat
/// text; `final_time` and `increments` receive that block's time and the number of blocks.
std::vector<Vec3> ParseDat(const std::string& text, int num_nodes, double* final_time = nullptr,
                           int* increments = nullptr);
/// Displacements of nodes 1..num_nodes from the last DISP block of a .frd text (fixed columns:
/// " -1", node in 10 columns, values in 12, which may run together: "-1.00000E-01-2.00000E-02").
std::vector<Vec3> ParseFrd(const std::string& text, int num_nodes);

/// Points whose coordinate `axis` (0..2) is within `tol` of `value`.
std::vector<int> PointsOnPlane(const TetMesh& mesh, int axis, double value, double tol = 1e-9);
/// Boundary triangles (outward) whose three points lie on the plane coordinate[axis] = value.
std::vector<Triangle> BoundaryTrianglesOnPlane(const TetMesh& mesh, int axis, double value,
                                               double tol = 1e-9);

}  // namespace pliant::fem::calculix
