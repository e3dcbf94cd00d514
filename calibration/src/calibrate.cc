#include "pliant/calibration/calibrate.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <atomic>
#include <exception>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include <unistd.h>

#include "pliant/calibration/visibility.h"
#include "pliant/core/atomic_file.h"
#include "pliant/core/error.h"
#include "pliant/core/field_traits.h"
#include "pliant/fem/blas_threads.h"
#include "pliant/fem/mesh_io.h"
#include "pliant/fem/mesh_refine.h"
#include "pliant/fem/mesh_topology.h"
#include "pliant/fem/thread_pool.h"
#include "pliant/render/camera.h"
#include "pliant/render/colormap.h"
#include "pliant/render/image_io.h"
#include "pliant/render/legend.h"
#include "pliant/render/renderer.h"
#include "pliant/render/scene.h"

namespace pliant::calibration {

using core::InputError;
using core::SourceLocation;
using core::StrCat;

namespace {

constexpr double kHuge = 1e300;
constexpr double kPoissonValley = kNuValleyWidth;

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void Log(const CalibrationOptions& o, const std::string& s) {
  if (o.log) o.log(s);
}

// Positions as one 3N vector (the linearised search's shapes) and back.
Eigen::VectorXd Flatten(const std::vector<Eigen::Vector3d>& x) {
  Eigen::VectorXd out(3 * static_cast<Eigen::Index>(x.size()));
  for (std::size_t i = 0; i < x.size(); ++i)
    out.segment<3>(3 * static_cast<Eigen::Index>(i)) = x[i];
  return out;
}
std::vector<Eigen::Vector3d> Unflatten(const Eigen::VectorXd& x) {
  std::vector<Eigen::Vector3d> out(static_cast<std::size_t>(x.size() / 3));
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = x.segment<3>(3 * static_cast<Eigen::Index>(i));
  return out;
}

Cloud Transform(const Eigen::Isometry3d& t, const Cloud& c) {
  Cloud out;
  out.reserve(c.size());
  for (const auto& p : c) out.push_back(t * p);
  return out;
}

// The visible part of the simulated surface as points: the visible vertices, plus (refine = k
// > 1) the points that split each edge of a visible triangle in k and the interior points of
// its k-subdivision, all moving with the mesh (barycentric). refine = 1 is eq. (4) exactly.
class RefinedSurface {
 public:
  RefinedSurface(const std::vector<fem::Triangle>& triangles, int refine)
      : triangles_(triangles), k_(std::max(1, refine)) {
    // The topology is fixed: which facets pass through each vertex and each edge.
    for (std::size_t f = 0; f < triangles_.size(); ++f) {
      const auto& t = triangles_[f];
      for (int e = 0; e < 3; ++e) {
        const int a = t[e], b = t[(e + 1) % 3];
        const std::size_t need = static_cast<std::size_t>(std::max(a, b)) + 1;
        if (incident_.size() < need) incident_.resize(need);
        incident_[a].push_back(static_cast<int>(f));
        edge_faces_[{std::min(a, b), std::max(a, b)}].push_back(static_cast<int>(f));
      }
    }
  }
  std::vector<Eigen::Vector3d> Points(const std::vector<Eigen::Vector3d>& x,
                                      const std::vector<bool>& visible) const {
    return Interpolate(x, visible);
  }
  /// Points(x, visible) with the facets through each point (residuals.h SurfacePoints):
  /// a vertex's incident boundary triangles, an edge's two, a triangle's interior its own.
  SurfacePoints Surface(const std::vector<Eigen::Vector3d>& x,
                        const std::vector<bool>& visible) const {
    const std::vector<Eigen::Vector3d> face = fem::FaceNormals(x, triangles_);
    SurfacePoints out;
    auto add = [&](const Eigen::Vector3d& p, const std::vector<int>& faces) {
      out.points.push_back(p);
      for (int f : faces) out.normals.push_back(face[f]);
      out.normal_start.push_back(static_cast<int>(out.normals.size()));
    };
    static const std::vector<int> kNone;
    for (std::size_t i = 0; i < x.size(); ++i)
      if (visible[i]) add(x[i], i < incident_.size() ? incident_[i] : kNone);
    if (k_ == 1) return out;
    const std::vector<bool> tri_visible = TrianglesVisible(visible);
    for (const auto& [a, b] : VisibleEdges(tri_visible))
      for (int i = 1; i < k_; ++i)
        add(x[a] + (x[b] - x[a]) * (double(i) / k_), edge_faces_.at({a, b}));
    for (std::size_t f = 0; f < triangles_.size(); ++f) {
      if (!tri_visible[f]) continue;
      const auto& t = triangles_[f];
      for (int i = 1; i < k_; ++i)
        for (int j = 1; i + j < k_; ++j)
          add((i * x[t[0]] + j * x[t[1]] + (k_ - i - j) * x[t[2]]) / double(k_),
              {static_cast<int>(f)});
    }
    return out;
  }

 private:
  std::vector<bool> TrianglesVisible(const std::vector<bool>& visible) const {
    std::vector<bool> tri_visible(triangles_.size());
    for (std::size_t f = 0; f < triangles_.size(); ++f) {
      const auto& t = triangles_[f];
      tri_visible[f] = visible[t[0]] && visible[t[1]] && visible[t[2]];
    }
    return tri_visible;
  }
  std::set<std::pair<int, int>> VisibleEdges(const std::vector<bool>& tri_visible) const {
    std::set<std::pair<int, int>> edges;
    for (std::size_t f = 0; f < triangles_.size(); ++f) {
      if (!tri_visible[f]) continue;
      const auto& t = triangles_[f];
      for (int e = 0; e < 3; ++e)
        edges.insert({std::min(t[e], t[(e + 1) % 3]), std::max(t[e], t[(e + 1) % 3])});
    }
    return edges;
  }
  std::vector<Eigen::Vector3d> Interpolate(const std::vector<Eigen::Vector3d>& x,
                                           const std::vector<bool>& visible) const {
    std::vector<Eigen::Vector3d> out;
    for (std::size_t i = 0; i < x.size(); ++i)
      if (visible[i]) out.push_back(x[i]);
    if (k_ == 1) return out;
    const std::vector<bool> tri_visible = TrianglesVisible(visible);
    for (const auto& [a, b] : VisibleEdges(tri_visible))
      for (int i = 1; i < k_; ++i) out.push_back(x[a] + (x[b] - x[a]) * (double(i) / k_));
    for (std::size_t f = 0; f < triangles_.size(); ++f) {
      if (!tri_visible[f]) continue;
      const auto& t = triangles_[f];
      for (int i = 1; i < k_; ++i)
        for (int j = 1; i + j < k_; ++j)
          out.push_back((i * x[t[0]] + j * x[t[1]] + (k_ - i - j) * x[t[2]]) / double(k_));
    }
    return out;
  }

  std::vector<fem::Triangle> triangles_;
  int k_;
  std::vector<std::vector<int>> incident_;                      // facets through each vertex
  std::map<std::pair<int, int>, std::vector<int>> edge_faces_;  // facets along each edge
};


// The boundary triangles with a vertex flagged: the surface a cloud point may lie on (a
// silhouette triangle is partly in the cloud).
double MedianEdgeLength(const std::vector<Eigen::Vector3d>& x,
                        const std::vector<fem::Triangle>& triangles) {
  std::vector<double> edges;
  for (const auto& t : triangles)
    for (int c = 0; c < 3; ++c) edges.push_back((x[t[c]] - x[t[(c + 1) % 3]]).norm());
  if (edges.empty()) return 1.0;
  std::nth_element(edges.begin(), edges.begin() + edges.size() / 2, edges.end());
  return edges[edges.size() / 2];
}

std::vector<bool> TrianglesSeen(const std::vector<fem::Triangle>& boundary,
                                const std::vector<bool>& vertices) {
  std::vector<bool> seen(boundary.size());
  for (std::size_t f = 0; f < boundary.size(); ++f)
    seen[f] = vertices[boundary[f][0]] || vertices[boundary[f][1]] || vertices[boundary[f][2]];
  return seen;
}

struct AlignmentRefinement {
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();
  int iterations = 0;
  double rms = 0;  // m, point-to-surface over the kept points, at the end
};

// Point-to-plane rows of clouds against their frames' surfaces at the motion D: residual
// r = n . (D y - p) (p the nearest surface point, n its triangle's normal) and its Jacobian
// (w x z . n, n) for D linearised as z + w x z + t; at most max_points_per_frame per frame,
// none farther than max_distance.
struct AlignmentRow {
  Eigen::Matrix<double, 6, 1> j;
  double r;
};
void AlignmentRows(const std::vector<const Cloud*>& clouds,
                   const std::vector<const SurfaceDistance*>& surfaces, const Eigen::Isometry3d& d,
                   int max_points_per_frame, double max_distance, std::vector<AlignmentRow>* rows) {
  rows->clear();
  for (std::size_t k = 0; k < clouds.size(); ++k) {
    const Cloud& c = *clouds[k];
    if (surfaces[k]->empty()) continue;
    const std::size_t stride =
        std::max<std::size_t>(1, (c.size() + max_points_per_frame - 1) / max_points_per_frame);
    for (std::size_t i = 0; i < c.size(); i += stride) {
      const Eigen::Vector3d z = d * c[i];
      Eigen::Vector3d p, n;
      const double d2 = surfaces[k]->SquaredDistance(z, &p, &n);
      if (d2 > max_distance * max_distance || n.squaredNorm() == 0) continue;
      AlignmentRow row;
      row.r = n.dot(z - p);
      row.j << z.cross(n), n;
      rows->push_back(row);
    }
  }
}

// Trimmed normal equations of the rows: kept |r| <= 3 robust sigmas. Returns the rms kept.
double AlignmentNormalEquations(const std::vector<AlignmentRow>& rows,
                                Eigen::Matrix<double, 6, 6>* a, Eigen::Matrix<double, 6, 1>* b) {
  std::vector<double> abs_r(rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) abs_r[i] = std::abs(rows[i].r);
  std::nth_element(abs_r.begin(), abs_r.begin() + abs_r.size() / 2, abs_r.end());
  const double cut = std::max(3 * 1.4826 * abs_r[abs_r.size() / 2], 1e-6);
  a->setZero();
  b->setZero();
  double ss = 0;
  int kept = 0;
  for (const AlignmentRow& row : rows) {
    if (std::abs(row.r) > cut) continue;
    a->noalias() += row.j * row.j.transpose();
    b->noalias() += row.j * row.r;
    ss += row.r * row.r;
    ++kept;
  }
  return kept > 0 ? std::sqrt(ss / kept) : 0;
}

// The rigid-motion directions (in (w, t), with t = length u for u in radians, so that a
// rotation and a translation moving the object's points alike compare) that the rest frame's cloud does not determine: the
// eigenvectors of its point-to-plane information whose eigenvalue is below `ratio` times the
// largest, e.g. the rotation about a cylinder's axis. Columns, possibly none.
Eigen::Matrix<double, 6, Eigen::Dynamic> UnobservedMotions(const std::vector<AlignmentRow>& rows,
                                                           double length, double ratio,
                                                           Eigen::Matrix<double, 6, 1>* spectrum) {
  Eigen::Matrix<double, 6, 6> a;
  Eigen::Matrix<double, 6, 1> b;
  AlignmentNormalEquations(rows, &a, &b);
  Eigen::Matrix<double, 6, 6> scale = Eigen::Matrix<double, 6, 6>::Identity();
  scale.diagonal().tail<3>().setConstant(length);  // t = length u
  const Eigen::Matrix<double, 6, 6> as = scale * a * scale;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(as);
  *spectrum = eig.eigenvalues() / std::max(1e-300, eig.eigenvalues().maxCoeff());
  std::vector<int> free;
  for (int i = 0; i < 6; ++i)
    if ((*spectrum)[i] < ratio) free.push_back(i);
  Eigen::Matrix<double, 6, Eigen::Dynamic> basis(6, static_cast<int>(free.size()));
  for (std::size_t k = 0; k < free.size(); ++k)
    basis.col(static_cast<int>(k)) = (scale * eig.eigenvectors().col(free[k])).normalized();
  return basis;
}

// One rigid motion D of all the clouds (already aligned on the rest frame) minimising their
// point-to-surface distances to their own frames' surfaces (the simulated shapes), by
// Gauss-Newton on the point-to-plane residuals, trimmed at 3 robust sigmas and at
// `max_distance`. The rest frame alone leaves a rotation about an axis of symmetry of the
// object (a cylinder's) undetermined; the dents of the loaded frames determine it. With
// `basis` (6 x m), D moves only along those directions (the others stay as the rest frame's
// ICP put them).
AlignmentRefinement RefineAlignment(const std::vector<const Cloud*>& clouds,
                                    const std::vector<const SurfaceDistance*>& surfaces,
                                    int max_points_per_frame, double max_distance,
                                    const Eigen::Matrix<double, 6, Eigen::Dynamic>* basis) {
  AlignmentRefinement out;
  std::vector<AlignmentRow> rows;
  for (int it = 0; it < 30; ++it) {
    AlignmentRows(clouds, surfaces, out.transform, max_points_per_frame, max_distance, &rows);
    if (rows.size() < 6) break;
    Eigen::Matrix<double, 6, 6> a;
    Eigen::Matrix<double, 6, 1> b;
    out.rms = AlignmentNormalEquations(rows, &a, &b);
    out.iterations = it + 1;
    // A touch of Levenberg damping keeps a direction the data hardly see from running away.
    Eigen::Matrix<double, 6, 1> delta;
    if (basis != nullptr) {
      Eigen::MatrixXd ab = basis->transpose() * a * *basis;
      ab.diagonal().array() += 1e-12 * ab.trace();
      delta = -*basis * ab.ldlt().solve(basis->transpose() * b);
    } else {
      a.diagonal().array() += 1e-12 * a.trace();
      delta = -a.ldlt().solve(b);
    }
    const Eigen::Vector3d w = delta.head<3>(), t = delta.tail<3>();
    Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
    if (w.norm() > 0) step.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    step.translation() = t;
    out.transform = step * out.transform;
    if (w.norm() < 1e-7 && t.norm() < 1e-8) break;
  }
  return out;
}

}  // namespace

Cloud SampleSurface(const std::vector<Eigen::Vector3d>& x,
                    const std::vector<fem::Triangle>& triangles, const std::vector<bool>& vertices,
                    int count, unsigned seed) {
  std::vector<int> use;
  std::vector<double> cumulative;
  double total = 0;
  for (int f = 0; f < static_cast<int>(triangles.size()); ++f) {
    const auto& t = triangles[f];
    if (!vertices[t[0]] || !vertices[t[1]] || !vertices[t[2]]) continue;
    total += 0.5 * (x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]).norm();
    use.push_back(f);
    cumulative.push_back(total);
  }
  Cloud out;
  if (use.empty() || total <= 0) return out;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  out.reserve(count);
  for (int k = 0; k < count; ++k) {
    const double r = u01(rng) * total;
    const std::size_t i = std::min<std::size_t>(
        std::lower_bound(cumulative.begin(), cumulative.end(), r) - cumulative.begin(),
        use.size() - 1);
    const auto& t = triangles[use[i]];
    double a = u01(rng), b = u01(rng);
    if (a + b > 1) a = 1 - a, b = 1 - b;
    out.push_back(x[t[0]] + a * (x[t[1]] - x[t[0]]) + b * (x[t[2]] - x[t[0]]));
  }
  return out;
}

void UseQuadraticElements(Recording& recording, CalibrationOptions& options) {
  // The scenes' loaders read the linear mesh from the file and promote it themselves: a
  // recording built in memory gets its linear mesh written first.
  if (recording.mesh_file.empty() || !std::filesystem::is_regular_file(recording.mesh_file)) {
    static std::atomic<int> counter{0};
    recording.mesh_file = std::filesystem::temp_directory_path() /
                          StrCat("pliant-calibration-linear-", ::getpid(), "-", counter++, ".msh");
    fem::WriteGmshMesh(recording.mesh, recording.mesh_file);
  }
  recording.mesh = fem::QuadraticTetMesh(recording.mesh);
  options.sets.emplace_back("object/loader.elementOrder", "2");
}

CalibrationResult CalibrateQuadratic(Recording& recording, CalibrationOptions& options,
                                     CalibrationResult* linear, double step) {
  PLIANT_CHECK_INPUT(step > 0 && step < 1, core::SourceLocation{}, "CalibrateQuadratic: step = ",
                     step, " must be in (0, 1) (unit-cube units)");
  CalibrationOptions pre = options;
  pre.profile_nu = false;  // the quadratic fit profiles its own optimum
  CalibrationResult first = Calibrate(recording, pre);
  if (!first.complete) {  // stopped in the linear fit: that is the result
    first.warnings.push_back("stopped in the linear pre-fit: the point is a linear fit's");
    if (linear != nullptr) *linear = first;
    return first;
  }
  if (options.log)
    options.log(core::StrCat("linear fit: e = ", first.error, " m^2 after ", first.evaluations,
                             " evaluations, ", first.seconds,
                             " s; refining with quadratic tetrahedra from there"));
  UseQuadraticElements(recording, options);
  CalibrationOptions second = options;
  second.optimizer.centres = {first.optimizer.u};
  second.optimizer.starts = 1;
  second.optimizer.initial_step = step;
  second.search = options.refinement_search;
  second.coarser_values.clear();
  for (const auto& p : first.parameters) second.coarser_values.push_back(p.value);
  CalibrationResult r = Calibrate(recording, second);
  r.warnings.insert(r.warnings.begin(), first.warnings.begin(), first.warnings.end());
  if (linear != nullptr) *linear = first;
  return r;
}

CalibrationResult Calibrate(const Recording& rec, const CalibrationOptions& options) {
  const auto t_start = std::chrono::steady_clock::now();
  // OpenBLAS and OpenMP (under CHOLMOD and PCL's searches) serial throughout: with frames in
  // parallel their threads would spin against ours (CHOLMOD opens a 4-thread region per
  // supernode, FLANN one per query), and the BLAS thread count changes the factor's
  // round-off: so the result does not depend on options.threads.
  const fem::SerialLibrariesScope serial_libraries;
  CalibrationResult result;
  const SourceLocation manifest{(rec.dir / "recording.json").string()};
  std::vector<int> loaded;
  for (int f = 0; f < static_cast<int>(rec.frames.size()); ++f)
    if (!rec.frames[f].loads.empty() && !rec.frames[f].cloud.empty()) loaded.push_back(f);
  PLIANT_CHECK_INPUT(!loaded.empty(), manifest,
                     "frames: no frame has both loads and a cloud: nothing to calibrate against");
  const std::vector<FitParameter> fit =
      options.fit.empty() ? DefaultFitParameters() : options.fit;
  const int dim = static_cast<int>(fit.size());

  // The model's surface (with the mid-edge nodes of quadratic elements), and where it sits.
  const std::vector<fem::Triangle> boundary = fem::SurfaceTriangles(rec.mesh);
  Eigen::AlignedBox3d box;
  for (const auto& p : rec.mesh.points) box.extend(p);

  // The scenes first: a bad template, --fit or --set is refused before any work.
  const std::string template_xml = options.template_xml.empty()
                                       ? std::string(DefaultPressTemplate())
                                       : options.template_xml;
  PressSimulation sim(rec, loaded, template_xml, options.template_name, options.template_dir,
                      fit, options.sets);

  // 1. Filter every cloud.
  std::vector<Cloud> filtered(rec.frames.size());
  std::vector<int> raw(rec.frames.size(), 0);
  for (int f = 0; f < static_cast<int>(rec.frames.size()); ++f) {
    if (rec.frames[f].cloud.empty()) continue;
    const FilteredCloud fc = FilterCloud(rec.frames[f].cloud, box, rec.support, options.filter);
    raw[f] = fc.input_points;
    filtered[f] = fc.points;
    Log(options, StrCat("frame ", rec.frames[f].name, ": ", fc.input_points, " points, ",
                        fc.cropped, " cropped, ", fc.support_points, " support, ", fc.outliers,
                        " outliers, ", fc.points.size(), " kept"));
    if (fc.points.empty())
      throw InputError(manifest, StrCat("frames[", f, "].cloud: nothing is left of ",
                                        rec.frames[f].cloud_file->string(),
                                        " after cropping to the mesh's box and removing the "
                                        "support: the cloud does not show the object"));
  }

  // 2. Rigid alignment on the visible rest surface.
  std::optional<VisibilityRenderer> rest_view;
  std::vector<bool> rest_visible;
  if (rec.camera) {
    rest_view.emplace(*rec.camera, rec.camera->X_WC, boundary, options.visibility_tolerance);
    rest_visible = rest_view->Visible(rec.mesh.points);
  } else {
    rest_visible = VisibleWithoutCamera(rec.mesh.points, boundary, rec.support, 1e-3);
    result.warnings.push_back("no camera in the recording: every boundary vertex off the "
                              "support counts as visible");
  }
  const Cloud samples =
      SampleSurface(rec.mesh.points, boundary, rest_visible, options.surface_samples);
  int align_frame = rec.RestFrame();
  if (align_frame < 0 || rec.frames[align_frame].cloud.empty()) {
    align_frame = loaded.front();
    result.warnings.push_back(StrCat("no rest frame with a cloud: aligned on loaded frame '",
                                     rec.frames[align_frame].name,
                                     "' (its deformation biases the alignment and the noise)"));
  }
  result.alignment_frame = rec.frames[align_frame].name;
  if (options.align) {
    result.icp = AlignRigid(filtered[align_frame], samples, options.icp);
    result.cloud_to_model = result.icp.transform;
    Log(options, StrCat("ICP on '", result.alignment_frame, "': rms ", result.icp.rms * 1e3,
                        " mm, inliers ", result.icp.inlier_fraction * 100, " %, ",
                        result.icp.iterations, " iterations, ",
                        result.icp.converged ? "converged" : "NOT converged"));
    if (!result.icp.converged)
      result.warnings.push_back(StrCat("ICP did not converge (rms ", result.icp.rms,
                                       " m): the alignment may be wrong"));
  }
  for (auto& c : filtered) c = Transform(result.cloud_to_model, c);
  result.noise_sigma = EstimateNoise(filtered[align_frame], samples);
  Log(options, StrCat("noise sigma ", result.noise_sigma * 1e3, " mm (", result.alignment_frame,
                      ")"));

  // 3. Scenes, trees, visibility.
  std::vector<PointTree> trees;
  // Per frame, the second term's distances by a sweep over the triangles (residuals.h), its
  // radius between a quarter of the median surface edge and the whole edge.
  std::vector<CloudSurfaceDistance> cloud_distances;
  const double edge = MedianEdgeLength(rec.mesh.points, boundary);
  auto make_trees = [&] {
    trees.clear();
    cloud_distances.clear();
    for (int f : loaded) {
      trees.emplace_back(filtered[f]);
      cloud_distances.emplace_back(boundary, 0.25 * edge, edge, options.refine);
    }
  };
  make_trees();
  // The frames are shared among the threads; each thread renders with its own context.
  fem::ThreadPool pool(std::min<int>(options.threads > 0
                                         ? options.threads
                                         : static_cast<int>(std::thread::hardware_concurrency()),
                                     static_cast<int>(loaded.size())));
  std::vector<std::unique_ptr<VisibilityRenderer>> views(pool.size());
  // Each thread creates (and replaces) its own renderer: an OpenGL context must not be
  // destroyed by a thread other than the one it is current in (OSMesa then hangs the next
  // MakeCurrent).
  struct ReleaseViews {  // on every exit, each context released by its own thread
    fem::ThreadPool& pool;
    std::vector<std::unique_ptr<VisibilityRenderer>>& views;
    ~ReleaseViews() {
      pool.Run([this](int t) { views[t].reset(); });
    }
  } release_views{pool, views};
  auto make_views = [&] {
    if (!rec.camera) return;
    std::vector<std::exception_ptr> errors(pool.size());
    pool.Run([&](int t) {
      try {
        views[t].reset();
        views[t] = std::make_unique<VisibilityRenderer>(
            *rec.camera, result.cloud_to_model * rec.camera->X_WC, boundary,
            options.visibility_tolerance);
      } catch (...) {
        errors[t] = std::current_exception();
      }
    });
    for (const auto& e : errors)
      if (e) std::rethrow_exception(e);
  };
  make_views();
  result.setup_seconds = Seconds(t_start);

  const RefinedSurface refined(boundary, options.refine);
  const double support_clearance = 1.5 * options.filter.plane_keep_above;
  std::vector<FrameSimulation> last_sims;
  std::vector<ChamferResult> last_res;
  std::vector<std::vector<bool>> last_vis, last_loose;
  const std::size_t nf = loaded.size();
  std::vector<double> vis_seconds(pool.size()), error_seconds(pool.size());
  // Spatial blocks for the uncertainty (step 6): the cells of a 3 x 3 x 3 grid over the rest
  // mesh's box, one block per cell over all frames. While want_blocks is set, each frame's
  // share of e is summed per block into last_blocks.
  constexpr int kBlocks = 27;
  auto block_of = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d r = (p - box.min()).cwiseQuotient(box.sizes().cwiseMax(1e-12));
    int index = 0;
    for (int a = 2; a >= 0; --a)
      index = 3 * index + std::clamp(static_cast<int>(std::floor(3 * r[a])), 0, 2);
    return index;
  };
  bool want_blocks = false;
  std::vector<std::vector<double>> last_blocks(loaded.size());
  // Per frame, on the thread that solved it: X_V, then eq. (4).
  auto after_frame = [&](int k, const FrameSimulation& s, int t) {
    auto t0 = std::chrono::steady_clock::now();
    std::vector<bool> vis, loose;
    if (views[t]) {
      views[t]->Visible(s.positions, &vis, &loose);
    } else {
      vis = loose = VisibleWithoutCamera(s.positions, boundary, rec.support, 1e-3);
    }
    // The filter removed the cloud within plane_keep_above of the support: so does X_V.
    if (rec.support) {
      const Eigen::Vector3d n = rec.support->normal.normalized();
      for (std::size_t i = 0; i < vis.size(); ++i)
        if (vis[i] && n.dot(s.positions[i] - rec.support->point) < support_clearance)
          vis[i] = false;
    }
    vis_seconds[t] += Seconds(t0);
    t0 = std::chrono::steady_clock::now();
    std::vector<Eigen::Vector3d> model_points;  // X_V, for the blocks
    if (options.point_to_plane) {
      // The second term's surface: every triangle with a vertex the camera may see (a
      // silhouette triangle is partly in the cloud).
      SurfacePoints model_x = refined.Surface(s.positions, vis);
      last_res[k] = SurfaceChamferError(model_x, cloud_distances[k], s.positions,
                                        TrianglesSeen(boundary, loose), trees[k], options.alpha);
      if (want_blocks) model_points = std::move(model_x.points);
    } else {
      model_points = refined.Points(s.positions, vis);
      last_res[k] = ChamferError(model_points, refined.Points(s.positions, loose), trees[k],
                                 options.alpha);
    }
    if (want_blocks) {
      // This frame's share of e per block: each term's squared residuals over its count.
      const ChamferResult& c = last_res[k];
      std::vector<double>& b = last_blocks[k];
      b.assign(kBlocks, 0.0);
      for (std::size_t i = 0; i < model_points.size() && i < c.vertex_residual.size(); ++i)
        if (std::isfinite(c.vertex_residual[i]))
          b[block_of(model_points[i])] += c.vertex_residual[i] * c.vertex_residual[i] /
                                          std::max(1, c.n_visible);
      const Cloud& cloud = filtered[loaded[k]];
      for (std::size_t j = 0; j < cloud.size() && j < c.cloud_residual.size(); ++j)
        b[block_of(cloud[j])] += options.alpha * c.cloud_residual[j] * c.cloud_residual[j] /
                                 std::max(1, c.n_cloud);
    }
    error_seconds[t] += Seconds(t0);
    last_vis[k] = std::move(vis);
    last_loose[k] = std::move(loose);
  };
  // Evaluations where some frame found no equilibrium (counted as +huge): how many, and the
  // first, for the warning.
  int failed_evaluations = 0;
  std::string first_failure;
  auto evaluate = [&](const Eigen::VectorXd& u) {
    Eigen::VectorXd values(dim);
    for (int k = 0; k < dim; ++k) values[k] = fit[k].FromUnit(std::clamp(u[k], 0.0, 1.0));
    sim.SetParameters(values);
    last_res.assign(nf, ChamferResult{});
    last_vis.assign(nf, {});
    last_loose.assign(nf, {});
    last_sims = sim.Simulate(&pool, after_frame);
    double total = 0;
    bool ok = true;
    for (std::size_t k = 0; k < nf; ++k) {  // in frame order: the sum does not depend on threads
      ok = ok && last_sims[k].ok;
      result.newton_iterations += last_sims[k].newton_iterations;
      result.factorizations += last_sims[k].factorizations;
      result.simulation_seconds += last_sims[k].seconds;
      total += last_res[k].error;
    }
    if (!ok || !std::isfinite(total)) {
      if (failed_evaluations++ == 0) {
        std::string at;
        for (int k = 0; k < dim; ++k)
          at += StrCat(k ? ", " : "", fit[k].path, " = ", values[k]);
        for (std::size_t k = 0; k < nf && first_failure.empty(); ++k)
          if (!last_sims[k].ok)
            first_failure = StrCat(at, ": frame '", rec.frames[loaded[k]].name, "' ",
                                   last_sims[k].status);
        if (first_failure.empty()) first_failure = StrCat(at, ": the error is not finite");
      }
      return kHuge;
    }
    return total / static_cast<double>(nf);
  };

  // Eq. (4) of given shapes (flat 3N per frame), without a solve: the linearised search's
  // model shapes. The frames are shared among the threads as in an evaluation.
  auto shape_error = [&](const std::vector<Eigen::VectorXd>& shapes) {
    last_res.assign(nf, ChamferResult{});
    last_vis.assign(nf, {});
    last_loose.assign(nf, {});
    std::vector<FrameSimulation> sims(nf);
    for (std::size_t k = 0; k < nf; ++k) {
      sims[k].positions = Unflatten(shapes[k]);
      sims[k].ok = true;
    }
    std::atomic<std::size_t> next{0};
    std::vector<std::exception_ptr> errors(pool.size());
    pool.Run([&](int t) {
      try {
        for (std::size_t k; (k = next++) < nf;) after_frame(static_cast<int>(k), sims[k], t);
      } catch (...) {
        errors[t] = std::current_exception();
      }
    });
    for (const auto& e : errors)
      if (e) std::rethrow_exception(e);
    double total = 0;
    for (std::size_t k = 0; k < nf; ++k) total += last_res[k].error;
    ++result.model_evaluations;
    return std::isfinite(total) ? total / static_cast<double>(nf) : kHuge;
  };
  const std::vector<Eigen::VectorXd> rest_shapes(nf, Flatten(rec.mesh.points));
  // An evaluation that also returns the shapes, Newton started from `guess` when not null.
  auto solve_shapes = [&](const Eigen::VectorXd& u, const std::vector<Eigen::VectorXd>* guess) {
    if (guess != nullptr) {
      std::vector<std::vector<Eigen::Vector3d>> start(nf);
      for (std::size_t k = 0; k < nf; ++k) start[k] = Unflatten((*guess)[k]);
      sim.SetInitialShapes(std::move(start));
    }
    ShapeSample s;
    s.error = evaluate(u);
    s.ok = s.error < kHuge;
    for (std::size_t k = 0; k < nf; ++k) s.shapes.push_back(Flatten(last_sims[k].positions));
    return s;
  };
  // The linearised search's model at the optimum (empty with Nelder-Mead).
  LinearisedShapeModel shape_model;
  auto search = [&](const NelderMeadOptions& nm,
                    const std::function<void(int, int, double, double)>& on_evaluation) {
    if (options.search == SearchMethod::kNelderMead)
      return MinimizeNelderMead(evaluate, dim, nm, on_evaluation);
    LinearisedSearchOptions lo = options.linearised;
    lo.stop = nm.stop;
    for (int k = 0; k < dim; ++k)
      if (fit[k].scale == ParameterScale::kLog && fit[k].path.ends_with(".youngModulus")) {
        lo.scaled_parameter = k;
        lo.scaled_natural_per_unit = fit[k].NaturalPerUnit();
      }
    const Eigen::VectorXd start =
        nm.centres.empty() ? StartingPoints(dim, 1).front() : nm.centres.front();
    LinearisedSearchResult ls = MinimizeLinearisedModel(
        solve_shapes, shape_error, rest_shapes, start, lo,
        [&](int, int solve, double value, double best) {
          if (on_evaluation) on_evaluation(0, solve, value, std::min(value, best));
        });
    Log(options, StrCat("linearised search: ", ls.iterations, " iterations, ", ls.solves,
                        " solves, ", ls.model_evaluations, " model evaluations",
                        ls.converged ? ", converged" : ls.failed ? ", no equilibrium" : ""));
    for (const auto& row : ls.trace)
      Log(options, StrCat("  iteration ", row.iteration, ": solves ", row.evaluation, ", e ",
                          row.best, " (trial ", row.worst, ") at ", row.best_u.transpose()));
    result.search_converged = ls.converged;
    if (!ls.converged && !ls.stopped)
      result.warnings.push_back(
          ls.failed ? "the linearised search found no equilibrium at its start or a sensitivity"
                    : StrCat("the linearised search did not converge in ", ls.iterations,
                             " iterations"));
    if (!ls.converged && !ls.stopped && ls.u.size() == dim) {
      // Where the shapes are far from linear in the parameters (large strains, contact
      // changes) the trust region may crawl: Nelder-Mead over the real error finishes from the
      // best point, and the Hessian comes from solves.
      Log(options, "linearised search not converged: Nelder-Mead from its best point");
      NelderMeadOptions rest = nm;
      rest.starts = 1;
      rest.centres = {ls.u};
      rest.initial_step = std::min(nm.initial_step, 0.05);
      const int offset = ls.solves;
      NelderMeadResult m = MinimizeNelderMead(
          evaluate, dim, rest, [&](int start, int evaluation, double value, double best) {
            if (on_evaluation) on_evaluation(start, offset + evaluation, value, best);
          });
      for (auto& row : m.trace) row.evaluation += offset;
      m.trace.insert(m.trace.begin(), ls.trace.begin(), ls.trace.end());
      m.evaluations += ls.solves;
      if (!m.starts.empty()) {
        m.starts.front().u0 = start;
        m.starts.front().evaluations += ls.solves;
      }
      if (ls.value < m.value) {  // Nelder-Mead starts at ls.u: it cannot end higher
        m.u = ls.u;
        m.value = ls.value;
      }
      return m;
    }
    shape_model = ls.model;
    NelderMeadResult out;
    out.u = ls.u;
    out.value = ls.value;
    out.evaluations = ls.solves;
    out.stopped = ls.stopped;
    out.trace = ls.trace;
    if (ls.u.size() == dim) {
      StartResult sr;
      sr.u0 = start;
      sr.u = ls.u;
      sr.value = ls.value;
      sr.evaluations = ls.solves;
      out.starts.push_back(sr);
    }
    return out;
  };
  result.search = options.search;

  // 4. Nelder-Mead from several starts (or the linearised search from one).
  const auto t_fit = std::chrono::steady_clock::now();
  result.optimizer = search(options.optimizer, options.on_evaluation);
  for (std::size_t s = 0; s < result.optimizer.starts.size(); ++s)
    if (result.optimizer.starts[s].merged_into >= 0)
      Log(options, StrCat("start ", s + 1, " entered the basin of start ",
                          result.optimizer.starts[s].merged_into + 1, " after ",
                          result.optimizer.starts[s].evaluations, " evaluations (",
                          result.optimizer.starts[s].basin_test_evaluations,
                          " of them hill-valley tests): stopped"));
  int evaluations = result.optimizer.evaluations;
  auto warn_failures = [&] {
    result.failed_evaluations = failed_evaluations;
    if (failed_evaluations > 0) {
      result.warnings.push_back(StrCat(failed_evaluations, " of ", evaluations,
                                       " evaluations found no equilibrium in some frame and "
                                       "counted as +huge (the first: ", first_failure, ")"));
      Log(options, result.warnings.back());
    }
  };
  const std::atomic<bool>* stop = options.optimizer.stop;
  // Stopped: the best point evaluated so far, without uncertainty, frames or Hessian.
  auto stopped = [&] {
    result.complete = false;
    result.stopped_by = "stop requested";
    const Eigen::VectorXd& u = result.optimizer.u;
    result.error =
        u.size() == dim ? result.optimizer.value : std::numeric_limits<double>::quiet_NaN();
    result.rms_residual = std::sqrt(std::max(0.0, result.error) / (1 + options.alpha));
    result.evaluations = evaluations;
    result.warnings.push_back(StrCat("stopped after ", evaluations,
                                     " evaluations: the best point so far, without uncertainty"));
    Log(options, result.warnings.back());
    warn_failures();
    result.seconds = Seconds(t_start);
    result.seconds_per_evaluation = Seconds(t_fit) / std::max(1, evaluations);
    result.threads = pool.size();
    for (int k = 0; k < dim; ++k) {
      ParameterFit p;
      p.parameter = fit[k];
      p.value = u.size() == dim ? fit[k].FromUnit(u[k])
                                : std::numeric_limits<double>::quiet_NaN();
      p.sigma = p.relative_sigma = std::numeric_limits<double>::infinity();
      p.identifiable = false;
      p.note = "the calibration was stopped before its uncertainty";
      result.parameters.push_back(p);
    }
    return result;
  };
  if (result.optimizer.stopped) return stopped();

  // 4b. The alignment again, on every frame at the first optimum's shapes, then a refit from
  // that optimum with the new alignment (one more start, a smaller simplex). kUnobserved moves
  // only along the motions the alignment frame's cloud leaves undetermined (a cylinder's
  // rotation about its axis, along which the ICP drifts with the noise): the loaded frames'
  // dents fix those, and the well-determined directions keep the ICP's values, so that the
  // alignment cannot absorb model error there.
  if (options.align && options.refine_alignment != AlignmentRefinementMode::kNone) {
    std::vector<const Cloud*> clouds;
    std::vector<SurfaceDistance> surfaces;
    const bool rest_apart =
        std::find(loaded.begin(), loaded.end(), align_frame) == loaded.end();
    if (rest_apart) {
      clouds.push_back(&filtered[align_frame]);
      surfaces.emplace_back(rec.mesh.points, boundary, TrianglesSeen(boundary, rest_visible),
                            options.refine);
    }
    // The loaded frames' clouds and their simulated surfaces at the first optimum.
    auto add_loaded_frames = [&] {
      evaluate(result.optimizer.u);
      ++evaluations;
      for (std::size_t k = 0; k < loaded.size(); ++k) {
        clouds.push_back(&filtered[loaded[k]]);
        surfaces.emplace_back(last_sims[k].positions, boundary,
                              TrianglesSeen(boundary, last_loose[k]), options.refine);
      }
    };
    if (stop != nullptr && stop->load()) return stopped();
    if (!rest_apart) add_loaded_frames();
    Eigen::Matrix<double, 6, Eigen::Dynamic> basis = Eigen::Matrix<double, 6, 6>::Identity();
    if (options.refine_alignment == AlignmentRefinementMode::kUnobserved) {
      // From the alignment frame alone, before any evaluation: nothing to do for an object
      // without a free motion.
      const int align_index =
          rest_apart ? 0
                     : static_cast<int>(std::find(loaded.begin(), loaded.end(), align_frame) -
                                        loaded.begin());
      std::vector<AlignmentRow> rows;
      AlignmentRows({clouds[align_index]}, {&surfaces[align_index]},
                    Eigen::Isometry3d::Identity(), options.icp.max_points,
                    options.icp.max_correspondence_distance, &rows);
      Eigen::Matrix<double, 6, 1> spectrum = Eigen::Matrix<double, 6, 1>::Zero();
      if (rows.size() >= 6)
        basis = UnobservedMotions(rows, box.diagonal().norm(), options.unobserved_ratio,
                                  &spectrum);
      result.alignment_spectrum = spectrum;
      Log(options, StrCat("alignment: ", basis.cols(), " motion(s) the '",
                          result.alignment_frame, "' cloud leaves undetermined (information "
                          "spectrum / largest: ", spectrum.transpose(), ")"));
    }
    if (stop != nullptr && stop->load()) return stopped();
    if (basis.cols() > 0) {
      if (rest_apart) add_loaded_frames();
      if (stop != nullptr && stop->load()) return stopped();
      std::vector<const SurfaceDistance*> surface_ptrs;
      for (const auto& sd : surfaces) surface_ptrs.push_back(&sd);
      const AlignmentRefinement ar =
          RefineAlignment(clouds, surface_ptrs, options.icp.max_points,
                          options.icp.max_correspondence_distance, &basis);
      result.alignment_refinement = ar.transform;
      result.alignment_refinement_iterations = ar.iterations;
      result.alignment_refinement_rms = ar.rms;
      const double angle = Eigen::AngleAxisd(ar.transform.rotation()).angle() * 180 / M_PI;
      Log(options, StrCat("alignment refined on all frames (", basis.cols(), " directions): ",
                          angle, " degrees, ", ar.transform.translation().norm() * 1e3,
                          " mm, rms ", ar.rms * 1e3, " mm, ", ar.iterations, " iterations"));
      for (auto& c : filtered) c = Transform(ar.transform, c);
      result.cloud_to_model = ar.transform * result.cloud_to_model;
      result.noise_sigma = EstimateNoise(filtered[align_frame], samples);
      make_trees();
      make_views();
      NelderMeadOptions refit = options.optimizer;
      refit.centres = {result.optimizer.u};
      refit.initial_step = std::min(refit.initial_step, 0.05);
      const int first = static_cast<int>(result.optimizer.starts.size());
      const int offset = evaluations;
      NelderMeadResult second = search(
          refit, [&](int start, int evaluation, double value, double best) {
            if (options.on_evaluation)
              options.on_evaluation(first + start, offset + evaluation, value, best);
          });
      evaluations += second.evaluations;
      for (auto& row : second.trace) {
        row.start += first;
        row.evaluation += offset;
        result.optimizer.trace.push_back(row);
      }
      result.optimizer.evaluations = evaluations;
      if (second.starts.empty()) return stopped();  // before its first call: the first optimum
      result.optimizer.starts.push_back(second.starts.front());
      result.optimizer.u = second.u;
      result.optimizer.value = second.value;
      if (second.stopped) return stopped();
    }
  }
  const Eigen::VectorXd u_best = result.optimizer.u;

  // 5. Hessian in the unit cube (stencil kept inside the cube), then natural coordinates.
  const double h = options.hessian_step;
  Eigen::VectorXd c = u_best;
  for (int i = 0; i < dim; ++i) c[i] = std::clamp(c[i], h, 1.0 - h);
  bool stencil_failed = false;  // a stencil point found no equilibrium: no curvature there
  bool stencil_stopped = false;
  auto at = [&](int i, double di, int j, double dj) {
    if (stop != nullptr && stop->load()) stencil_stopped = true;
    if (stencil_stopped) return std::numeric_limits<double>::quiet_NaN();
    Eigen::VectorXd u = c;
    if (i >= 0) u[i] += di;
    if (j >= 0) u[j] += dj;
    // With the linearised search, the model's error at the optimum: Gauss-Newton curvature
    // from the optimum's own sensitivities, without a solve.
    const bool model = !shape_model.empty();
    if (!model) ++evaluations;
    const double value = model ? shape_error(shape_model.Shapes(u)) : evaluate(u);
    stencil_failed = stencil_failed || value >= kHuge;
    return value;
  };
  const double f0 = at(-1, 0, -1, 0);
  Eigen::MatrixXd hu(dim, dim);
  Eigen::VectorXd gu(dim);  // the gradient at c, from the same stencil
  for (int i = 0; i < dim; ++i) {
    const double plus = at(i, h, -1, 0), minus = at(i, -h, -1, 0);
    hu(i, i) = (plus - 2 * f0 + minus) / (h * h);
    gu[i] = (plus - minus) / (2 * h);
    for (int j = 0; j < i; ++j) {
      hu(i, j) = hu(j, i) = (at(i, h, j, h) - at(i, h, j, -h) - at(i, -h, j, h) +
                             at(i, -h, j, -h)) / (4 * h * h);
    }
  }
  Eigen::MatrixXd hn(dim, dim);
  for (int i = 0; i < dim; ++i)
    for (int j = 0; j < dim; ++j)
      hn(i, j) = hu(i, j) / (fit[i].NaturalPerUnit() * fit[j].NaturalPerUnit());
  if (stencil_stopped || (stop != nullptr && stop->load())) return stopped();
  result.hessian = hn;

  // 6. The optimum again, for the residuals (and the warm state of the scenes).
  result.error = evaluate(u_best);
  result.rms_residual = std::sqrt(std::max(0.0, result.error) / (1 + options.alpha));
  ++evaluations;
  result.evaluations = evaluations;
  warn_failures();
  result.seconds = Seconds(t_start);
  result.seconds_per_evaluation = Seconds(t_fit) / evaluations;
  result.threads = pool.size();
  for (int t = 0; t < pool.size(); ++t) {
    result.visibility_seconds += vis_seconds[t];
    result.error_seconds += error_seconds[t];
  }

  result.residual_count = 0;
  // Independent residuals: the visible mesh vertices (the refined points between them are
  // interpolated, not independent).
  for (const auto& v : last_vis)
    result.residual_count += static_cast<int>(std::count(v.begin(), v.end(), true));
  const double sigma2 = result.noise_sigma * result.noise_sigma;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(hn);
  const bool pd = eig.eigenvalues().minCoeff() > 1e-12 * std::max(1e-300, eig.eigenvalues().cwiseAbs().maxCoeff());
  result.covariance = Eigen::MatrixXd::Constant(dim, dim, std::numeric_limits<double>::infinity());
  // e / (1 + alpha) is the mean squared residual (both terms with their weights), whose
  // Hessian over 2 is the Gauss-Newton information per residual.
  if (pd && result.residual_count > 0)
    result.covariance = sigma2 / result.residual_count * (hn / (2 * (1 + options.alpha))).inverse();
  // Correlated residuals: the sandwich over spatial blocks [White 1982; Liang & Zeger 1986,
  // clustered], Cov = H^-1 (sum_b g_b g_b^T) H^-1 b / (b - n), g_b the gradient of block b's
  // share of e by central differences on the stencil's centre (with the linearised search the
  // model's shapes there, else solves). Residuals that share a model error are correlated over
  // a block, which the depth-noise formula treats as independent.
  result.covariance_blocks =
      Eigen::MatrixXd::Constant(dim, dim, std::numeric_limits<double>::quiet_NaN());
  if (pd && !stencil_failed) {
    std::vector<Eigen::VectorXd> gb(kBlocks, Eigen::VectorXd::Zero(dim));
    // The optimum's frames, kept for the outputs.
    const auto sims = last_sims;
    const auto res = last_res;
    const auto vis = last_vis, loose = last_loose;
    want_blocks = true;
    const bool model = !shape_model.empty();
    for (int k = 0; k < dim; ++k)
      for (const double sign : {1.0, -1.0}) {
        Eigen::VectorXd u = c;
        u[k] += sign * h;
        if (model) {
          shape_error(shape_model.Shapes(u));
        } else {
          evaluate(u);
          ++evaluations;
        }
        for (std::size_t f = 0; f < nf; ++f)
          for (int b = 0; b < kBlocks && b < static_cast<int>(last_blocks[f].size()); ++b)
            gb[b][k] += sign * last_blocks[f][b] /
                        (2 * h * fit[k].NaturalPerUnit() * static_cast<double>(nf));
      }
    want_blocks = false;
    Eigen::MatrixXd meat = Eigen::MatrixXd::Zero(dim, dim);
    result.blocks = 0;
    for (const auto& g : gb)
      if (g.squaredNorm() > 0) {
        meat += g * g.transpose();
        ++result.blocks;
      }
    if (result.blocks >= dim + 2) {
      const Eigen::MatrixXd hinv = hn.inverse();
      result.covariance_blocks = hinv * meat * hinv * result.blocks / (result.blocks - dim);
    }
    last_sims = sims;
    last_res = res;
    last_vis = vis;
    last_loose = loose;
    result.evaluations = evaluations;
  }
  // 7. The profile along nu (profile.h): the valley's extent, which the Hessian does not see.
  // Its threshold makes a quadratic valley give back the interval of sigma_statistical.
  int i_nu = -1, i_young = -1;
  for (int k = 0; k < dim; ++k) {
    if (fit[k].path.ends_with(".poissonRatio") && fit[k].scale == ParameterScale::kLinear)
      i_nu = k;
    if (fit[k].path.ends_with(".youngModulus") && fit[k].scale == ParameterScale::kLog)
      i_young = k;
  }
  const double birge =
      result.noise_sigma > 0 ? std::max(1.0, result.rms_residual / result.noise_sigma) : 1.0;
  double profile_kappa = 0;  // the threshold's scale (step 6b)
  Eigen::VectorXd u_final = u_best;  // the profile may find a lower point
  if (options.profile_nu && i_nu >= 0 && i_young >= 0 && result.residual_count > 0 &&
      result.error < kHuge && !(stop != nullptr && stop->load())) {
    const double s_noise = std::sqrt(std::max(0.0, result.covariance(i_nu, i_nu)));
    const double s_blocks = std::sqrt(std::max(0.0, result.covariance_blocks(i_nu, i_nu)));
    double ratio = birge * birge;
    if (std::isfinite(s_noise) && s_noise > 0 && std::isfinite(s_blocks))
      ratio *= std::max(1.0, (s_blocks / s_noise) * (s_blocks / s_noise));
    profile_kappa = sigma2 * (1 + options.alpha) / result.residual_count * ratio;
    const auto sims = last_sims;
    const auto res = last_res;
    const auto vis = last_vis, loose = last_loose;
    ShapeSample optimum;
    optimum.ok = true;
    optimum.error = result.error;
    for (std::size_t k = 0; k < nf; ++k) optimum.shapes.push_back(Flatten(last_sims[k].positions));
    auto solve = [&](double young, double nu, const std::vector<Eigen::VectorXd>* guess) {
      Eigen::VectorXd u = u_best;
      u[i_young] = fit[i_young].ToUnit(young);
      u[i_nu] = fit[i_nu].ToUnit(nu);
      ++evaluations;
      return solve_shapes(u, guess);
    };
    ProfileOptions po = options.profile;
    po.stop = stop;
    const auto t_profile = std::chrono::steady_clock::now();
    result.nu_profile = ProfileAlongNu(
        solve, shape_error, rest_shapes, optimum, fit[i_young].FromUnit(u_best[i_young]),
        fit[i_nu].FromUnit(u_best[i_nu]), fit[i_young].lower, fit[i_young].upper,
        fit[i_nu].lower, fit[i_nu].upper, 3.84 * profile_kappa, po);
    const NuProfile& np = result.nu_profile;
    Log(options, StrCat("profile along nu: ", np.points.size(), " points, ", np.solves,
                        " solves, ", np.model_evaluations, " model evaluations, ",
                        Seconds(t_profile), " s; within the 95 % threshold for nu in [",
                        np.low, np.low_open ? " (open)" : "", ", ", np.high,
                        np.high_open ? " (open)" : "", "]", np.note.empty() ? "" : ": ", np.note));
    for (const auto& c : np.checks)
      Log(options, StrCat("  check at nu = ", c.nu, ", E = ", c.young, ": e - e* = ",
                          c.model_error - np.optimum_error, " modelled, ",
                          c.real_error - np.optimum_error, " solved (threshold ",
                          np.threshold - np.optimum_error, ")"));
    if (stop != nullptr && stop->load()) return stopped();
    // Where the profile found a lower error than the search (which stops short in a rough
    // valley), its least point, solved, is the optimum if its real error is lower too.
    bool moved = false;
    if (np.least_error < np.optimum_error) {
      Eigen::VectorXd u = u_best;
      u[i_young] = fit[i_young].ToUnit(np.least_young);
      u[i_nu] = fit[i_nu].ToUnit(np.least_nu);
      ++evaluations;
      const double e = solve_shapes(u, nullptr).error;
      moved = e < result.error;
      result.warnings.push_back(StrCat(
          "the profile along nu found a lower error than the search (", np.least_error,
          " m^2 modelled at nu = ", np.least_nu, ", E = ", np.least_young, " Pa, against ",
          np.optimum_error, " m^2): ",
          moved ? StrCat("solved there, e = ", e, " m^2, it is the optimum")
                : StrCat("solved there, e = ", e, " m^2 is not lower: the optimum stays")));
      Log(options, result.warnings.back());
      if (moved) {
        u_final = u;
        result.error = e;
        result.rms_residual = std::sqrt(std::max(0.0, e) / (1 + options.alpha));
      }
    }
    if (!moved) {
      last_sims = sims;
      last_res = res;
      last_vis = vis;
      last_loose = loose;
    }
    result.evaluations = evaluations;
  }
  // The E along the valley where the profile crosses `nu` (interpolated between its points).
  auto valley_young = [&](double nu) {
    const auto& pts = result.nu_profile.points;
    for (std::size_t k = 1; k < pts.size(); ++k)
      if (nu <= pts[k].nu || k + 1 == pts.size()) {
        const double t = std::clamp((nu - pts[k - 1].nu) / (pts[k].nu - pts[k - 1].nu), 0.0, 1.0);
        return std::exp((1 - t) * std::log(pts[k - 1].young) + t * std::log(pts[k].young));
      }
    return pts.front().young;
  };
  for (int k = 0; k < dim; ++k) {
    ParameterFit p;
    p.parameter = fit[k];
    p.value = fit[k].FromUnit(u_final[k]);
    const bool log = fit[k].scale == ParameterScale::kLog;
    auto units = [&](double s_nat) { return log ? s_nat * p.value : s_nat; };
    const double s_noise = std::sqrt(std::max(0.0, result.covariance(k, k)));
    const double s_blocks = std::sqrt(std::max(0.0, result.covariance_blocks(k, k)));
    // A residual above the noise says the model misses something the noise formula does not
    // count: the statistical sigma is scaled by their ratio (the Birge ratio, the square root
    // of the reduced chi-square; Birge 1932), never shrunk by it.
    const double s_stat =
        birge * (std::isfinite(s_blocks) ? std::max(s_noise, s_blocks) : s_noise);
    // The discretisation estimate: the shift from the coarser model's fit.
    double s_sys = 0;
    if (static_cast<int>(options.coarser_values.size()) == dim) {
      const double coarse = options.coarser_values[k];
      s_sys = log ? std::abs(std::log(p.value / coarse)) : std::abs(p.value - coarse);
      p.systematic = p.value - coarse;
    }
    const double s_nat = std::hypot(s_stat, s_sys);
    p.sigma_noise = units(s_noise);
    p.sigma_blocks = std::isfinite(s_blocks) ? units(s_blocks) : s_blocks;
    p.sigma_statistical = units(s_stat);
    if (log) {
      p.relative_sigma = s_nat;  // sigma of ln p
      p.sigma = s_nat * p.value;
      p.interval_low = std::max(fit[k].lower, p.value * std::exp(-1.96 * s_nat));
      p.interval_high = std::min(fit[k].upper, p.value * std::exp(1.96 * s_nat));
    } else {
      p.sigma = s_nat;
      p.relative_sigma = p.value != 0 ? s_nat / std::abs(p.value)
                                      : std::numeric_limits<double>::infinity();
      p.interval_low = std::max(fit[k].lower, p.value - 1.96 * s_nat);
      p.interval_high = std::min(fit[k].upper, p.value + 1.96 * s_nat);
    }
    if (!std::isfinite(s_nat)) {
      p.interval_low = fit[k].lower;
      p.interval_high = fit[k].upper;
    }
    // With a profile, the statistical interval of nu is where the profile crosses its
    // threshold, and that of E the E along the valley between those nu (for a quadratic
    // valley both equal the sigma_statistical intervals); the systematic is added to each
    // side in quadrature, in natural coordinates.
    const NuProfile& np = result.nu_profile;
    if (np.computed && (k == i_nu || k == i_young)) {
      double lo = np.low, hi = np.high;
      if (k == i_young) {
        lo = hi = p.value;
        for (const auto& pt : np.points)
          if (pt.nu >= np.low && pt.nu <= np.high) lo = std::min(lo, pt.young), hi = std::max(hi, pt.young);
        for (const double at : {np.low, np.high}) {
          lo = std::min(lo, valley_young(at));
          hi = std::max(hi, valley_young(at));
        }
      }
      const double nat = log ? std::log(p.value) : p.value;
      double d_lo = nat - (log ? std::log(lo) : lo), d_hi = (log ? std::log(hi) : hi) - nat;
      if (k == i_young) {
        // The valley's E range is the interval's part along the valley; across it, at fixed
        // nu, the conditional interval 1.96 sqrt(2 kappa / H_EE) (by the Schur complement, the
        // two add up to the marginal interval of a quadratic valley).
        const double across = hn(k, k) > 0
                                  ? 1.96 * std::sqrt(2 * profile_kappa / hn(k, k))
                                  : std::numeric_limits<double>::infinity();
        d_lo = std::hypot(d_lo, across);
        d_hi = std::hypot(d_hi, across);
        lo = std::exp(nat - d_lo);
        hi = std::exp(nat + d_hi);
      }
      p.profiled = true;
      p.profile_low = lo;
      p.profile_high = hi;
      const double t_lo = nat - std::hypot(d_lo, 1.96 * s_sys);
      const double t_hi = nat + std::hypot(d_hi, 1.96 * s_sys);
      p.interval_low = std::max(fit[k].lower, log ? std::exp(t_lo) : t_lo);
      p.interval_high = std::min(fit[k].upper, log ? std::exp(t_hi) : t_hi);
      const double s_profile = (d_lo + d_hi) / (2 * 1.96);
      const double s_total = std::hypot(s_profile, s_sys);
      p.sigma = log ? s_total * p.value : s_total;
      p.relative_sigma = log ? s_total
                             : (p.value != 0 ? s_total / std::abs(p.value)
                                             : std::numeric_limits<double>::infinity());
    }
    // At a bound: within two stopping steps of it (Nelder-Mead stops up to xtol short of a
    // bound it presses against), or the stencil's quadratic model has its minimum along this
    // coordinate outside the box (the error still falls towards the bound).
    const double near = std::max(1e-3, 2 * options.optimizer.xtol_abs);
    const double model_min = hu(k, k) > 0 ? c[k] - gu[k] / hu(k, k) : c[k];
    p.at_bound = u_final[k] < near || u_final[k] > 1 - near ||
                 (hu(k, k) > 0 && (model_min < 0 || model_min > 1));
    // A profiled parameter's sigma is the profile's (the Hessian's curvature at the optimum
    // does not decide it: on a rough error it can be indefinite where the valley is not).
    const double s_final = p.profiled ? (log ? p.relative_sigma : p.sigma) : s_nat;
    const double range_sigma = fit[k].scale == ParameterScale::kLog
                                   ? s_final / fit[k].NaturalPerUnit()
                                   : s_final / (fit[k].upper - fit[k].lower);
    if (stencil_failed) {
      p.identifiable = false;
      p.note = "an evaluation of the Hessian stencil found no equilibrium";
    } else if (!pd && !p.profiled) {
      p.identifiable = false;
      p.note = "the error is flat or not convex here (Hessian not positive definite)";
    } else if (range_sigma > 0.5) {
      p.identifiable = false;
      p.note = "1-sigma interval wider than half the search range";
    } else if (fit[k].scale == ParameterScale::kLog && p.relative_sigma > 0.5) {
      p.identifiable = false;
      p.note = "relative uncertainty above 50 %";
    } else if (k == i_nu && np.computed) {
      if (np.extent() > kPoissonValley) {
        p.identifiable = false;
        char range[96];
        std::snprintf(range, sizeof range, "[%.3f%s, %.3f%s] (%.2f wide", np.low,
                      np.low_open ? " or below" : "", np.high, np.high_open ? " or above" : "",
                      np.extent());
        p.note = StrCat("the profile of e along nu stays within its 95 % threshold for nu in ",
                        range, ", more than ", kPoissonValley,
                        "): the recording leaves a valley along nu");
      }
    } else if (fit[k].path.ends_with(".poissonRatio") &&
               p.interval_high - p.interval_low > kPoissonValley) {
      p.identifiable = false;
      char width[32];
      std::snprintf(width, sizeof width, "%.2f", p.interval_high - p.interval_low);
      p.note = StrCat("the 95 % interval spans ", width, " of nu (more than ", kPoissonValley,
                      "): the recording leaves a valley along nu");
    }
    if (p.at_bound) {
      // The interval is clipped at the bound the data pushes against: no honest width.
      p.identifiable = false;
      p.note += std::string(p.note.empty() ? "" : "; ") +
                "the optimum is at a search bound (the interval is clipped there)";
    }
    result.parameters.push_back(p);
  }

  for (std::size_t k = 0; k < loaded.size(); ++k) {
    FrameFit ff;
    ff.frame = loaded[k];
    ff.name = rec.frames[loaded[k]].name;
    ff.raw_points = raw[loaded[k]];
    ff.object_points = static_cast<int>(filtered[loaded[k]].size());
    ff.residuals = last_res[k];
    ff.positions = last_sims[k].positions;
    ff.visible = last_vis[k];
    ff.cloud = filtered[loaded[k]];
    ff.solver_status = last_sims[k].status;
    std::vector<bool> on_surface(ff.positions.size(), false);
    for (const auto& t : boundary)
      for (int i : t) on_surface[i] = true;
    ff.surface_residual.assign(ff.positions.size(), std::numeric_limits<double>::quiet_NaN());
    for (std::size_t i = 0; i < ff.positions.size(); ++i) {
      if (!on_surface[i]) continue;
      double d2 = 0;
      trees[k].Nearest(ff.positions[i], &d2);
      ff.surface_residual[i] = std::sqrt(d2);
    }
    result.frames.push_back(std::move(ff));
  }
  return result;
}

namespace {

void WriteResidualPicture(const Recording& rec, const CalibrationResult& result,
                          const FrameFit& ff, const std::vector<fem::Triangle>& boundary,
                          render::Renderer& renderer, const std::filesystem::path& png) {
  const double scale = 1e3;  // mm
  double top = 3 * result.noise_sigma;
  for (double r : ff.residuals.cloud_residual) top = std::max(top, 0.0 * r);
  std::vector<double> sorted = ff.residuals.cloud_residual;
  std::sort(sorted.begin(), sorted.end());
  if (!sorted.empty()) top = std::max(top, sorted[sorted.size() * 95 / 100]);
  top = std::max(top, 1e-4) * scale;
  render::Vertices v(static_cast<int>(ff.positions.size()), 3);
  Eigen::VectorXd values(v.rows());
  for (int i = 0; i < v.rows(); ++i) {
    v.row(i) = ff.positions[i].transpose();
    values[i] = std::isnan(ff.surface_residual[i]) ? 0.0 : ff.surface_residual[i] * scale;
  }
  render::Triangles t(static_cast<int>(boundary.size()), 3);
  for (int f = 0; f < t.rows(); ++f)
    for (int c = 0; c < 3; ++c) t(f, c) = boundary[f][c];
  render::Scene scene;
  scene.surfaces.emplace_back(v, t);
  scene.surfaces.back().SetScalarField(values, render::ColorMap::kViridis,
                                       render::ScalarRange::Fixed(0.0, top), true,
                                       "residual (mm)");
  render::PointCloud pc;
  pc.points.resize(static_cast<int>(ff.cloud.size()), 3);
  pc.colors.resize(static_cast<int>(ff.cloud.size()), 3);
  for (int j = 0; j < pc.points.rows(); ++j) {
    pc.points.row(j) = ff.cloud[j].transpose();
    pc.colors.row(j) = render::EvaluateColorMap(render::ColorMap::kJet,
                                                ff.residuals.cloud_residual[j] * scale / top)
                           .transpose();
  }
  pc.point_size_px = 3.0f;
  scene.clouds.push_back(std::move(pc));
  render::Intrinsics k{525, 525, 319.5, 239.5, 640, 480};
  Eigen::Isometry3d X_WC;
  if (rec.camera) {
    k = {rec.camera->fx, rec.camera->fy, rec.camera->cx, rec.camera->cy, rec.camera->width,
         rec.camera->height};
    X_WC = result.cloud_to_model * rec.camera->X_WC;
  } else {
    Eigen::AlignedBox3d b;
    for (const auto& p : ff.positions) b.extend(p);
    const double d = 2.5 * b.diagonal().norm();
    X_WC = render::Camera::LookAt(k, b.center() + d * Eigen::Vector3d(0.6, -0.8, 0.6).normalized(),
                                  b.center())
               .X_WC();
  }
  // Zoom on the object: scale the focal length so that its projection fills ~70 % of the
  // picture, and centre it (same viewpoint as the camera).
  {
    const Eigen::Isometry3d X_CW = X_WC.inverse();
    double u0 = 1e300, u1 = -1e300, v0 = 1e300, v1 = -1e300;
    for (const auto& p : ff.positions) {
      const Eigen::Vector3d c = X_CW * p;
      if (c.z() <= 0) continue;
      const double u = k.fx * c.x() / c.z(), v = k.fy * c.y() / c.z();
      u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
    }
    if (u1 > u0 && v1 > v0) {
      const double zoom = 0.7 * std::min(k.width / (u1 - u0), k.height / (v1 - v0));
      k.fx *= zoom;
      k.fy *= zoom;
      k.cx = 0.5 * (k.width - 1) - zoom * 0.5 * (u0 + u1) - 0.06 * k.width;  // room for the legend
      k.cy = 0.5 * (k.height - 1) - zoom * 0.5 * (v0 + v1);
    }
  }
  render::Camera camera(k, X_WC);
  render::WritePng(png.string(), renderer.RenderColor(scene, camera));
}

}  // namespace

void WriteCalibrationOutputs(const Recording& rec, const CalibrationOptions& options,
                             const CalibrationResult& r, const std::filesystem::path& dir,
                             bool pictures) {
  std::filesystem::create_directories(dir);
  using nlohmann::json;
  json j;
  j["format"] = "pliant.calibration/1";
  j["recording"] = rec.dir.string();
  j["template"] = options.template_xml.empty() ? "built-in press.xml" : options.template_name;
  j["alpha"] = options.alpha;
  auto finite_or_null = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json params = json::array();
  for (const auto& p : r.parameters) {
    params.push_back({{"field", p.parameter.path},
                      {"value", p.value},
                      {"sigma", std::isfinite(p.sigma) ? json(p.sigma) : json(nullptr)},
                      {"relative_sigma",
                       std::isfinite(p.relative_sigma) ? json(p.relative_sigma) : json(nullptr)},
                      {"sigma_noise", finite_or_null(p.sigma_noise)},
                      {"sigma_blocks", finite_or_null(p.sigma_blocks)},
                      {"sigma_statistical", finite_or_null(p.sigma_statistical)},
                      {"systematic", finite_or_null(p.systematic)},
                      {"interval_95", json::array({p.interval_low, p.interval_high})},
                      {"identifiable", p.identifiable},
                      {"profiled", p.profiled},
                      {"profile_interval_95",
                       p.profiled ? json::array({p.profile_low, p.profile_high}) : json(nullptr)},
                      {"at_bound", p.at_bound},
                      {"note", p.note},
                      {"lower", p.parameter.lower},
                      {"upper", p.parameter.upper},
                      {"scale", p.parameter.scale == ParameterScale::kLog ? "log" : "lin"}});
  }
  j["parameters"] = params;
  j["error_m2"] = r.error;
  j["rms_residual_m"] = r.rms_residual;
  j["noise_sigma_m"] = r.noise_sigma;
  json frames = json::array();
  for (const auto& f : r.frames) {
    frames.push_back({{"name", f.name},
                      {"error_m2", f.residuals.error},
                      {"model_to_cloud_m2", f.residuals.term_x},
                      {"cloud_to_model_m2", f.residuals.term_y},
                      {"rms_model_to_cloud_m", std::sqrt(f.residuals.term_x)},
                      {"visible_vertices",
                       static_cast<int>(std::count(f.visible.begin(), f.visible.end(), true))},
                      {"visible_points_refined", f.residuals.n_visible},
                      {"cloud_points_raw", f.raw_points},
                      {"cloud_points_object", f.object_points},
                      {"solver_status", f.solver_status}});
  }
  j["frames"] = frames;
  json starts = json::array();
  for (const auto& s : r.optimizer.starts) {
    json p0 = json::array(), p1 = json::array();
    for (int k = 0; k < s.u.size(); ++k) {
      p0.push_back(r.parameters[k].parameter.FromUnit(s.u0[k]));
      p1.push_back(r.parameters[k].parameter.FromUnit(s.u[k]));
    }
    starts.push_back({{"start", p0}, {"end", p1}, {"error_m2", s.value},
                      {"evaluations", s.evaluations}, {"nlopt_result", s.nlopt_result},
                      {"merged_into", s.merged_into},
                      {"basin_test_evaluations", s.basin_test_evaluations}});
  }
  j["starts"] = starts;
  j["iterations"] = static_cast<int>(r.optimizer.trace.size());
  j["evaluations"] = r.evaluations;
  j["failed_evaluations"] = r.failed_evaluations;
  j["seconds"] = r.seconds;
  j["setup_seconds"] = r.setup_seconds;
  j["seconds_per_evaluation"] = r.seconds_per_evaluation;
  j["threads"] = r.threads;
  j["seconds_in_evaluations"] = {{"simulation", r.simulation_seconds},
                                 {"visibility", r.visibility_seconds},
                                 {"error", r.error_seconds}};
  j["newton_iterations"] = r.newton_iterations;
  j["factorizations"] = r.factorizations;
  j["alignment"] = {{"frame", r.alignment_frame},
                    {"icp_rms_m", r.icp.rms},
                    {"icp_inlier_fraction", r.icp.inlier_fraction},
                    {"icp_iterations", r.icp.iterations},
                    {"converged", r.icp.converged},
                    {"refined_on_all_frames", r.alignment_refinement_iterations > 0},
                    {"refinement_iterations", r.alignment_refinement_iterations},
                    {"refinement_rms_m", r.alignment_refinement_rms},
                    {"refinement_rotation_deg",
                     Eigen::AngleAxisd(r.alignment_refinement.rotation()).angle() * 180 / M_PI},
                    {"refinement_translation_m", r.alignment_refinement.translation().norm()},
                    {"information_spectrum",
                     std::vector<double>(r.alignment_spectrum.data(),
                                         r.alignment_spectrum.data() + 6)}};
  json m = json::array();
  for (int a = 0; a < 4; ++a) {
    json row = json::array();
    for (int b = 0; b < 4; ++b) row.push_back(r.cloud_to_model.matrix()(a, b));
    m.push_back(row);
  }
  j["alignment"]["cloud_to_model"] = m;
  json h = json::array(), cov = json::array(), cov_blocks = json::array();
  for (int a = 0; a < r.hessian.rows(); ++a) {
    json hr = json::array(), cr = json::array(), br = json::array();
    for (int b = 0; b < r.hessian.cols(); ++b) {
      hr.push_back(r.hessian(a, b));
      cr.push_back(finite_or_null(r.covariance(a, b)));
      br.push_back(r.covariance_blocks.rows() == r.hessian.rows()
                       ? finite_or_null(r.covariance_blocks(a, b))
                       : json(nullptr));
    }
    h.push_back(hr);
    cov.push_back(cr);
    cov_blocks.push_back(br);
  }
  j["uncertainty"] = {
      {"coordinates", "ln(value) for log-scaled, value for linear"},
      {"hessian", h},
      {"hessian_from", r.search == SearchMethod::kLinearisedModel
                           ? "the linearised shapes at the optimum (Gauss-Newton)"
                           : "solves at the stencil points"},
      {"covariance", cov},
      {"residual_count", r.residual_count},
      {"formula", "Cov = sigma^2 / N (H / 2)^-1"},
      {"covariance_blocks", cov_blocks},
      {"blocks", r.blocks},
      {"formula_blocks", "Cov_b = H^-1 (sum_b g_b g_b^T) H^-1 b / (b - n)"},
      {"total", "sigma = sqrt(max(sigma_noise, sigma_blocks)^2 + systematic^2) in natural "
                "coordinates; interval_95 = value -+ 1.96 sigma (log: value exp(-+1.96 "
                "sigma)), inside the bounds"}};
  if (r.nu_profile.computed) {
    const NuProfile& np = r.nu_profile;
    json pts = json::array();
    for (const auto& pt : np.points)
      pts.push_back({{"nu", pt.nu}, {"error_m2", pt.error}, {"young_modulus", pt.young}});
    json checks = json::array();
    for (const auto& c : np.checks)
      checks.push_back({{"nu", c.nu},
                        {"young_modulus", c.young},
                        {"model_error_m2", c.model_error},
                        {"real_error_m2", finite_or_null(c.real_error)}});
    j["profile_nu"] = {
        {"definition", "e_p(nu) = min over E of e(E, nu), the other fitted fields at the optimum"},
        {"optimum_error_m2", np.optimum_error},
        {"least", {{"error_m2", np.least_error},
                   {"nu", np.least_nu},
                   {"young_modulus", np.least_young}}},
        {"threshold_m2", np.threshold},
        {"interval_95", json::array({np.low, np.high})},
        {"open", json::array({np.low_open, np.high_open})},
        {"extent", np.extent()},
        {"valley", np.extent() > kPoissonValley},
        {"nodes", np.nodes},
        {"solves", np.solves},
        {"model_evaluations", np.model_evaluations},
        {"note", np.note},
        {"checks", checks},
        {"points", pts}};
  }
  j["search"] = r.search == SearchMethod::kLinearisedModel ? "linearised" : "nelder-mead";
  j["model_evaluations"] = r.model_evaluations;
  j["search_converged"] = r.search_converged;
  j["warnings"] = r.warnings;
  j["complete"] = r.complete;
  if (!r.complete) j["stopped_by"] = r.stopped_by;
  // result.json is written last (below): its presence means every other output is complete.

  core::AtomicOutputFile trace((dir / "trace.csv").string(), /*binary=*/false);
  std::ostream& csv = trace.stream();
  csv << "start,iteration,evaluation,best,intermediate,worst";
  for (const auto& p : r.parameters) csv << "," << p.parameter.path;
  csv << "\n";
  csv.precision(10);
  for (const auto& row : r.optimizer.trace) {
    csv << row.start << "," << row.iteration << "," << row.evaluation << "," << row.best << ","
        << row.intermediate << "," << row.worst;
    for (int k = 0; k < row.best_u.size(); ++k)
      csv << "," << r.parameters[k].parameter.FromUnit(row.best_u[k]);
    csv << "\n";
  }
  trace.Commit();
  std::vector<FitParameter> fitted;
  for (const auto& p : r.parameters) fitted.push_back(p.parameter);
  WriteConvergencePlot(r.optimizer.trace, fitted, static_cast<int>(r.optimizer.starts.size()),
                       dir / "convergence.png");
  if (r.nu_profile.computed) WriteProfilePlot(r.nu_profile, dir / "profile-nu.png");
  if (!r.complete) {  // no shapes at an optimum to draw or hand over
    core::WriteFileAtomically((dir / "result.json").string(), j.dump(1) + "\n");
    return;
  }

  // calibrated.xml: the template with the fitted values and this recording's mesh and table.
  const std::string template_xml = options.template_xml.empty()
                                       ? std::string(DefaultPressTemplate())
                                       : options.template_xml;
  auto scene = core::Scene::LoadString(template_xml, options.template_name, options.template_dir);
  std::vector<std::string> fields, values;
  for (const auto& p : r.parameters) {
    fields.push_back(p.parameter.path);
    values.push_back(scene->FindField(p.parameter.path)->type_name() == "int"
                         ? std::to_string(std::lround(p.value))
                         : core::FormatDouble(p.value));
  }
  for (const auto& [path, value] : options.sets) {
    fields.push_back(path);
    values.push_back(value);
  }
  fields.push_back("object/loader.filename");
  values.push_back(rec.mesh_file.string());
  if (rec.support) {
    const Eigen::Vector3d n = rec.support->normal.normalized();
    fields.push_back("object/table.normal");
    values.push_back(StrCat(core::FormatDouble(n.x()), " ", core::FormatDouble(n.y()), " ",
                            core::FormatDouble(n.z())));
    fields.push_back("object/table.offset");
    values.push_back(core::FormatDouble(n.dot(rec.support->point)));
    const SupportAnchors a = ChooseSupportAnchors(rec.mesh, *rec.support, 1e-6, {});
    auto axes = [](const Eigen::Vector3d& v) {
      return StrCat(int(v.x()), " ", int(v.y()), " ", int(v.z()));
    };
    fields.insert(fields.end(), {"object/anchor.indices", "object/anchor.fixedDirections",
                                 "object/spin.indices", "object/spin.fixedDirections"});
    values.insert(values.end(), {std::to_string(a.anchor), axes(a.anchor_axes),
                                 std::to_string(a.spin), axes(a.spin_axes)});
  }
  core::WriteFileAtomically((dir / "calibrated.xml").string(),
                            RewriteSceneFields(template_xml, *scene, fields, values));

  // Per-vertex residuals (for display and the diagnosis of what the model misses).
  for (const auto& f : r.frames) {
    core::AtomicOutputFile file((dir / ("residuals-" + f.name + ".csv")).string(),
                                /*binary=*/false);
    std::ostream& out = file.stream();
    out.precision(9);
    out << "vertex,x,y,z,visible,residual\n";
    for (std::size_t i = 0; i < f.positions.size(); ++i) {
      if (std::isnan(f.surface_residual[i])) continue;
      out << i << "," << f.positions[i].x() << "," << f.positions[i].y() << ","
          << f.positions[i].z() << "," << int(f.visible[i]) << "," << f.surface_residual[i]
          << "\n";
    }
    file.Commit();
  }
  if (pictures) {
    const std::vector<fem::Triangle> boundary = fem::SurfaceTriangles(rec.mesh);
    render::Renderer renderer;
    for (const auto& f : r.frames)
      WriteResidualPicture(rec, r, f, boundary, renderer, dir / ("frame-" + f.name + ".png"));
  }
  core::WriteFileAtomically((dir / "result.json").string(), j.dump(1) + "\n");
}

}  // namespace pliant::calibration
