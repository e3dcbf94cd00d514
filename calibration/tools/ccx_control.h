// CalculiX controls (test support, not part of the library): synthetic recordings
// (docs/spec/recording-v1.md) whose truth is computed by an independent finite-element code,
// for checking `pliant calibrate` on data its own model did not make. See docs/recordings.md
// ("CalculiX controls").
//
// Truth: CalculiX (`ccx`) with quadratic tetrahedra (C3D10) and geometric nonlinearity
// (NLGEOM, total Lagrangian; with *ELASTIC a St Venant-Kirchhoff material) on a fine Gmsh mesh,
// linear elastic E, nu, no gravity; each loaded frame is one *STEP from the previous
// equilibrium. The load is a uniform traction over the fine surface within `footprint_radius`
// of the reported point (the coarse vertex), total = the reported force, as consistent C3D10
// nodal loads. Support (a frictionless table z = 0, which pushes and never pulls): a CalculiX
// gap element (GAPUNI) from every downward-facing boundary node up to 0.2 of the height to the
// table, and a statically determinate 3-2-1 in-plane set (x, y of the base node nearest the
// base centre, y of the base node nearest (x_max, y_centre)); a lying cylinder is truncated to
// a flat base strip of half width r sin(20 deg) and loaded within a third of it from its axis.
// The shapes are reported in the base's least-squares in-plane gauge (calibration's
// RemoveInPlaneRigidMotion), not the 3-2-1 set's.
//
// Recording: a different, coarser linear Gmsh mesh of the same rest shape, the clouds of the
// deformed fine surface (6-node faces split into 4 triangles) seen by calibration's
// VirtualCamera (synth.h), markers at coarse boundary nodes placed by the fine solution.
//
// Units: SI (m, N, Pa).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "pliant/calibration/recording.h"
#include "pliant/calibration/synth.h"

namespace pliant::calibration::ccx {

enum class Shape { kUprightCylinder, kLyingCylinder, kBox };
std::string ShapeName(Shape shape);  ///< "cyl_up", "cyl_lying", "box"

/// Everything a control is made from; DrawControlSpec draws it from a seed.
struct ControlSpec {
  unsigned seed = 1;
  Shape shape = Shape::kUprightCylinder;
  /// Cylinders: radius, height (upright: along z; lying: length along x). Box: x, y, z sizes.
  double radius = 0.04, height = 0.06;
  Vec3 box = Vec3(0.08, 0.06, 0.05);
  double young_modulus = 6000;  ///< Pa
  double poisson_ratio = 0.3;
  double coarse_edge = 0.011;   ///< m, Gmsh target edge of the recording's mesh
  double fine_edge = 0.007;     ///< m, Gmsh target edge of the C3D10 truth mesh
  double footprint_radius = 0.01;  ///< m
  Vec3 load_target = Vec3::Zero();  ///< the coarse boundary vertex nearest it is loaded
  Vec3 load_direction = -Vec3::UnitZ();  ///< unit
  int loaded_frames = 4;        ///< frames at F k / n, k = 1..n, after a rest frame
  double target_strain_p99 = 0.05;  ///< the largest load is scaled to this (linear estimate)
  double max_strain_cap = 0.15;     ///< and to at most this element maximum
  VirtualCamera camera;
  double misregistration_mm = 1.5, misregistration_deg = 1.0;
  int markers = 3;
  double marker_sigma = 0.0005;  ///< m per axis
};

/// The spec of control `seed`: shape, sizes 5-16 cm (each dimension; volume <= 1.5 l), E
/// log-uniform in [2, 30] kPa, nu uniform in [0.05, 0.45], the load point from the top's centre
/// to near its edge (a lying cylinder's within 6 deg of its highest line), vertical, 3-6 loaded
/// frames, camera 0.5-0.8 m, elevation 25-55 deg, any azimuth, noise 0.0012 z^2 + 0.0003 m.
ControlSpec DrawControlSpec(unsigned seed);

struct ControlFrame {
  std::string name;
  double force = 0;                ///< N along load_direction
  Vec3 reaction = Vec3::Zero();    ///< total reaction of the supported nodes (N), from ccx
  Vec3 load_displacement = Vec3::Zero();  ///< m, at the reported point (fine interpolation)
  double max_displacement = 0;     ///< m, over the fine nodes
  double strain_p99 = 0, strain_max = 0;  ///< Green-Lagrange, max |principal|, element centroids
  int increments = 0;              ///< ccx converged increments of the step
  CloudCounts cloud;
};

struct Control {
  ControlSpec spec;
  Recording recording;             ///< coarse mesh, clouds, loads, markers: for WriteRecording
  fem::TetMesh fine;               ///< the truth's mesh (corners; C3D10 mid-edge nodes implied)
  int fine_nodes = 0;              ///< C3D10 nodes
  double coarse_median_edge = 0;   ///< m
  double fine_median_edge = 0;
  int load_node = 0;               ///< coarse index
  std::vector<int> support_nodes;  ///< fine corner indices on the table (z = 0) at rest
  std::vector<int> table_nodes;    ///< fine corner indices with a gap to the table
  std::vector<std::pair<int, int>> in_plane_dofs;  ///< the 3-2-1 set (fine corner, axis)
  int footprint_triangles = 0;     ///< fine boundary triangles carrying the traction
  double footprint_area = 0;       ///< m^2
  double max_force = 0;            ///< N, of the last frame
  double unit_strain_p99 = 0, unit_strain_max = 0;  ///< linear run, 1 N
  int load_scale_retries = 0;      ///< times the loads were cut (x 0.6) after a failed run
  std::vector<std::string> retry_reasons;
  Eigen::Isometry3d X_cloud_world = Eigen::Isometry3d::Identity();
  std::vector<int> marker_nodes;   ///< coarse indices
  std::vector<ControlFrame> frames;
  double ccx_seconds = 0, gmsh_seconds = 0, seconds = 0;
};

/// Meshes, runs CalculiX (in `work_dir`), renders, checks. Throws std::runtime_error when a
/// control cannot be made (gmsh or ccx fails after the retries, a cloud is empty, the object is
/// not visible, the reaction does not balance the load).
Control MakeControl(const ControlSpec& spec, const std::filesystem::path& work_dir);

/// Writes the recording to `dir` and the truth beside it (`<dir>.truth.json`, written last, so
/// that its presence marks a complete control). Returns the truth's path.
std::filesystem::path WriteControl(const Control& control, const std::filesystem::path& dir);

/// True when `gmsh` and `ccx` are on the PATH.
bool ToolsAvailable();

}  // namespace pliant::calibration::ccx
