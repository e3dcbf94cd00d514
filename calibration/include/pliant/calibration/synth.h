// Synthetic recordings with known parameters (spec/recording-v1.md), for tests and benchmarks of
// the calibration at many noise levels and seeds.
//
// Physics: a tetrahedral mesh (a Gmsh cylinder, axis +z, base on the table z = 0, or a mesh
// file) with linear elasticity (E, nu, FEM method of the fem module), optional weight (density,
// gravity), resting on a frictionless penalty plane z = 0; frame k is the static equilibrium
// (fem::StaticNewtonSolver) under a vertical point load -F_k e_z at the top surface vertex
// nearest `load_target`. An object on a frictionless table has three in-plane rigid modes; they
// are removed by a statically determinate 3-2-1 set: x and y of the bottom vertex nearest the
// base centre, and y of the bottom vertex nearest (r, 0, 0). With vertical loads the in-plane
// resultant is zero, so these supports carry no force (truth.json reports their reactions).
//
// Camera: a pinhole 640 x 480, fx = fy = 525 (Kinect-like), at `camera_distance` from the
// object's centre (elevation, azimuth), seeing one side. Each frame: render::Renderer::RenderDepth
// of the deformed boundary surface and the table, then per pixel of depth z (camera-frame z):
//   z <- z + N(0, sigma(z)^2),   sigma(z) = k z^2 + noise_floor,  k = noise_at_0_6m / 0.6^2
//   z <- q round(z / q)                          (quantisation q, e.g. 1 mm; 0: none)
//   with probability outlier_fraction: z <- z +- U(1 cm, 8 cm)   (flying pixels along the ray)
// back-projected with render::DepthToPoints; table points are kept only within `table_margin`
// of the object's footprint (a coarse segmentation, as a real pipeline does before saving).
// One random rigid misregistration M (|t| = misregistration_mm, angle = misregistration_deg,
// random axis and direction, seeded) is applied to every cloud: x_cloud = M x_world (about the
// world origin). Markers: `markers` random surface nodes, measured with N(0, marker_sigma^2)
// per axis in the true world frame. The manifest's camera pose is the true one.
//
// Everything is seeded: the same options give the same files.
#pragma once

#include <filesystem>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "pliant/calibration/recording.h"
#include "pliant/core/error.h"
#include "pliant/fem/tetrahedron_fem.h"
#include "pliant/render/renderer.h"
#include "pliant/render/scene.h"

namespace pliant::calibration {

/// The random source of one synthetic recording: the engine and the standard normal
/// distribution, whose cached second variate is part of the state (so one object is shared by
/// everything a recording draws, in a fixed order).
struct SynthRandom {
  explicit SynthRandom(unsigned seed) : engine(seed) {}
  double Gauss() { return normal(engine); }
  double Uniform() { return std::uniform_real_distribution<double>(0.0, 1.0)(engine); }
  std::mt19937_64 engine;
  std::normal_distribution<double> normal{0.0, 1.0};
};

/// The virtual RGB-D camera and its noise model (see the top of this file): a 640 x 480 pinhole,
/// fx = fy = 525, cx = 319.5, cy = 239.5, at `distance` from a target point, looking at it.
struct VirtualCamera {
  double distance = 0.6;          ///< m, from the target
  double elevation_deg = 40;      ///< above the horizontal plane through the target
  double azimuth_deg = 30;        ///< about +z, from +x
  double noise_at_0_6m = 0.001;   ///< m, k 0.6^2 of sigma(z) = k z^2 + noise_floor
  double noise_floor = 0.0;       ///< m
  double quantisation = 0.001;    ///< m, depth step; 0: none
  double outlier_fraction = 0.005;
  double table_margin = 0.03;     ///< m, table points kept around the object's footprint
  int stride = 1;                 ///< every stride-th pixel (1: all)
};

/// Counts of one cloud made by RenderNoisyCloud.
struct CloudCounts {
  int points = 0;         ///< in the cloud
  int object_points = 0;  ///< true point above the table (z > table + 0.1 mm)
  int table_points = 0;
  int outliers = 0;       ///< shifted along the ray by +-U(1, 8) cm
};

/// The camera of `camera` aimed at `target_W` (world), as a manifest's camera (true pose).
CameraInfo PlaceVirtualCamera(const VirtualCamera& camera, const Vec3& target_W);

/// A rigid misregistration x_cloud = R x_world + t: rotation of `degrees` about a random axis,
/// translation of `millimetres` in a random direction (draws 6 normals: axis, then direction).
Eigen::Isometry3d DrawMisregistration(double millimetres, double degrees, SynthRandom* random);

/// One noisy cloud of a deformed surface (#V by 3 world positions, #F by 3 outward triangles)
/// on the table z = rest_box.min().z() (a 0.5 m half-size square under `target_W`), seen by
/// `camera` aimed at `target_W`: RenderDepth, per-pixel noise, quantisation and outliers,
/// back-projection, table points kept within `table_margin` of rest_box's xy footprint, then
/// x_cloud = X_cloud_world x. Appends the points to `cloud`; draws from `random` in pixel order.
CloudCounts RenderNoisyCloud(const VirtualCamera& camera, const Vec3& target_W,
                             const render::Vertices& vertices, const render::Triangles& triangles,
                             const Eigen::AlignedBox3d& rest_box,
                             const Eigen::Isometry3d& X_cloud_world, SynthRandom* random,
                             render::Renderer* renderer, std::vector<Vec3>* cloud);

struct SynthOptions {
  // Object
  std::optional<std::filesystem::path> mesh_file;  ///< .msh/.vtk; none: the cylinder below
  double radius = 0.04;        ///< m, cylinder
  double height = 0.06;        ///< m, cylinder
  double element_size = 0.008; ///< m, cylinder mesh target edge
  double young_modulus = 7489; ///< E (Pa)
  double poisson_ratio = 0.3;  ///< nu
  fem::FemMethod method = fem::FemMethod::kPolar;  ///< the rotation of the corotated law
  fem::MaterialLaw material = fem::MaterialLaw::kCorotated;
  /// 2: the truth is simulated with quadratic (10-node) tetrahedra on the mesh, which the
  /// recording still hands over as linear (as a user's coarse mesh of a finer truth): data
  /// that a linear fit on the same mesh cannot reproduce exactly. 1: linear.
  int element_order = 1;
  bool gravity = false;          ///< the object's weight acts (density * g)
  double density = 1000;         ///< kg/m^3 (mass, and weight when gravity is on)
  double penalty_stiffness = 1e4;  ///< N/m per node, the table
  // Loads
  Vec3 load_target = Vec3(0.01, 0.005, 1e9);  ///< the top vertex nearest (x, y) is loaded
  std::vector<double> forces = {0.0, 0.1, 0.2, 0.3, 0.4};  ///< N per frame; 0: a rest scan
  // Camera and noise
  double camera_distance = 0.6;   ///< m, from the object's centre
  double elevation_deg = 40;
  double azimuth_deg = 30;
  double noise_at_0_6m = 0.001;   ///< m, sigma of depth noise at z = 0.6 m
  double noise_floor = 0.0;       ///< m, added to k z^2
  double quantisation = 0.001;    ///< m, depth step; 0: none
  double outlier_fraction = 0.005;
  double table_margin = 0.03;     ///< m, table points kept around the object's footprint
  int stride = 1;                 ///< every stride-th pixel (1: all)
  double misregistration_mm = 3.0;
  double misregistration_deg = 2.0;
  int markers = 3;
  double marker_sigma = 0.0005;   ///< m per axis
  unsigned seed = 1;
};

struct SynthFrameTruth {
  std::string name;
  double force = 0;                 ///< N, along -z
  std::string newton_status;        ///< fem::NewtonStatusName
  int newton_iterations = 0;
  int inverted_elements = 0;        ///< elements with det F <= 0 at the equilibrium
  Vec3 contact_force = Vec3::Zero();   ///< total table reaction (N)
  Vec3 support_reaction = Vec3::Zero();  ///< force carried by the 3-2-1 nodes (N), ~0
  Vec3 load_displacement = Vec3::Zero(); ///< m, of the loaded node
  double max_displacement = 0;      ///< m
  int points = 0;                   ///< in the cloud
  int object_points = 0, table_points = 0, outliers = 0;
};

struct SynthResult {
  Recording recording;                    ///< ready for WriteRecording
  /// per frame, 3N equilibrium positions (world); with element_order 2, N counts the mid-edge
  /// nodes too (numbered after the recording's vertices, fem::QuadraticTetMesh)
  std::vector<Eigen::VectorXd> positions;
  Eigen::Isometry3d X_cloud_world = Eigen::Isometry3d::Identity();  ///< the misregistration
  std::vector<SynthFrameTruth> frames;
  int load_node = 0;                       ///< index
  std::vector<int> fixed_dofs;             ///< the 3-2-1 set, 3 node + axis
  SynthOptions options;
};

/// The camera part of the options.
VirtualCamera CameraOf(const SynthOptions& options);

/// Simulates and renders. Throws core::InputError for bad options (naming the option).
SynthResult MakeSyntheticRecording(const SynthOptions& options);

/// Writes the recording to `dir` (WriteRecording, binary PLY) and the truth beside it, as
/// `<dir>.truth.json` (format "pliant.truth/1": parameters, loads, noise model,
/// misregistration as x_cloud = R x_world + t, mesh sizes, per-frame figures, seed).
/// Returns the truth file's path.
std::filesystem::path WriteSyntheticRecording(const SynthResult& result,
                                              const std::filesystem::path& dir);

/// Reads a synth configuration (JSON object whose keys are the SynthOptions member names, e.g.
/// {"young_modulus": 5000, "forces": [0, 0.2]}) over `options`. Unknown keys, wrong types and
/// out-of-range values throw core::InputError naming the file, line and key.
void ReadSynthConfig(const std::filesystem::path& file, SynthOptions* options);

/// Throws core::InputError (at `where`, naming the option) unless every option is in range.
void ValidateSynthOptions(const SynthOptions& options, const core::SourceLocation& where = {});

}  // namespace pliant::calibration
