// Recordings in the format of spec/recording-v1.md (docs/calibration.md): a directory with a
// recording.json manifest, the rest mesh (Gmsh MSH 2.2 ASCII tetrahedra), optional surface,
// optional camera, and one or more frames (a static equilibrium each: measured point loads at
// mesh nodes, an optional PLY point cloud, optional tracked markers). World frame, SI units,
// +z up.
//
// LoadRecording validates everything before returning (missing file, wrong type, unknown node
// tag, non-finite number, inverted or degenerate tetrahedron, empty or unreadable cloud) and
// throws core::InputError naming the file and the field (`recording.json: error:
// frames[2].loads[0].node: ...`, with the line where the file has lines). Nothing is defaulted.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pliant/fem/tet_mesh.h"

namespace pliant::calibration {

using Vec3 = Eigen::Vector3d;
/// A point cloud in the world frame, #P points (m).
using Cloud = std::vector<Vec3>;

inline constexpr const char* kRecordingFormat = "pliant.recording/1";

struct PointLoad {
  long node_tag = 0;          ///< Gmsh node tag as in the manifest
  int node = 0;               ///< index into Recording::mesh.points
  Vec3 point = Vec3::Zero();  ///< the vertex's rest position as reported (m)
  Vec3 force = Vec3::Zero();  ///< measured force, world frame (N)
};

struct Marker {
  long node_tag = 0;
  int node = 0;
  Vec3 position = Vec3::Zero();  ///< measured world position (m)
};

/// Rigid support plane; `normal` is unit and points into the half-space of the object.
struct Support {
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();
};

/// Pinhole camera, OpenCV convention (looks along +z_C, x right, y down), pixels.
struct CameraInfo {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();  ///< world_from_camera (approximate)
};

struct Frame {
  std::string name;
  double time = 0;                        ///< s since the start of the recording
  std::optional<std::filesystem::path> cloud_file;  ///< absolute path, if the frame has a cloud
  Cloud cloud;                            ///< loaded points (empty iff no cloud_file)
  std::vector<PointLoad> loads;           ///< empty: a rest scan
  std::vector<Marker> markers;
};

struct Recording {
  std::filesystem::path dir;       ///< the recording directory
  std::string description;
  std::filesystem::path mesh_file;  ///< absolute
  fem::TetMesh mesh;                ///< rest mesh; mesh.node_tags maps indices to Gmsh tags
  std::optional<std::filesystem::path> surface_file;
  Vec3 gravity = Vec3::Zero();      ///< m/s^2, world frame
  std::optional<Support> support;
  std::optional<CameraInfo> camera;
  std::vector<Frame> frames;        ///< time order

  /// Index of the first frame with empty loads (a rest scan), or -1.
  int RestFrame() const;
};

/// Reads and validates a recording directory (see above). Throws core::InputError.
Recording LoadRecording(const std::filesystem::path& dir);

/// Writes `recording` as a v1 directory: recording.json, the mesh as MSH 2.2 ASCII (tags from
/// mesh.node_tags, or 1..#V), each frame's cloud as PLY (binary_little_endian when `binary`,
/// named <frame name>.ply), so that LoadRecording reads back the same data. Creates `dir`.
void WriteRecording(const Recording& recording, const std::filesystem::path& dir,
                    bool binary_ply = true);

/// PLY point clouds (`vertex` element with x, y, z as float or double, ascii or
/// binary_little_endian; other properties skipped). Throws core::InputError naming the file
/// (and the header line) for anything it cannot read, and for an empty cloud.
Cloud ReadPlyCloud(const std::filesystem::path& file);
void WritePlyCloud(const std::filesystem::path& file, const Cloud& cloud, bool binary = true);

}  // namespace pliant::calibration
