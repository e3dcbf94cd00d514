#include "pliant/calibration/calibrate.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>

#include "pliant/calibration/visibility.h"
#include "pliant/core/error.h"
#include "pliant/core/field_traits.h"
#include "pliant/fem/mesh_topology.h"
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

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void Log(const CalibrationOptions& o, const std::string& s) {
  if (o.log) o.log(s);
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
    std::set<std::pair<int, int>> edges;
    for (const auto& t : triangles_)
      for (int e = 0; e < 3; ++e)
        edges.insert({std::min(t[e], t[(e + 1) % 3]), std::max(t[e], t[(e + 1) % 3])});
    edges_.assign(edges.begin(), edges.end());
  }
  /// With `normals` (#V unit vertex normals) given, `out_normals` gets the interpolated,
  /// renormalised normal of each point.
  std::vector<Eigen::Vector3d> Points(const std::vector<Eigen::Vector3d>& x,
                                      const std::vector<bool>& visible,
                                      const std::vector<Eigen::Vector3d>* normals = nullptr,
                                      std::vector<Eigen::Vector3d>* out_normals = nullptr) const {
    std::vector<Eigen::Vector3d> out = Interpolate(x, visible);
    if (normals && out_normals) {
      *out_normals = Interpolate(*normals, visible);
      for (auto& n : *out_normals) n.normalize();
    }
    return out;
  }

 private:
  std::vector<Eigen::Vector3d> Interpolate(const std::vector<Eigen::Vector3d>& x,
                                           const std::vector<bool>& visible) const {
    std::vector<Eigen::Vector3d> out;
    for (std::size_t i = 0; i < x.size(); ++i)
      if (visible[i]) out.push_back(x[i]);
    if (k_ == 1) return out;
    std::vector<bool> tri_visible(triangles_.size());
    std::set<std::pair<int, int>> visible_edges;
    for (std::size_t f = 0; f < triangles_.size(); ++f) {
      const auto& t = triangles_[f];
      tri_visible[f] = visible[t[0]] && visible[t[1]] && visible[t[2]];
      if (!tri_visible[f]) continue;
      for (int e = 0; e < 3; ++e)
        visible_edges.insert({std::min(t[e], t[(e + 1) % 3]), std::max(t[e], t[(e + 1) % 3])});
    }
    for (const auto& [a, b] : visible_edges)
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
  std::vector<std::pair<int, int>> edges_;
  int k_;
};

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

CalibrationResult Calibrate(const Recording& rec, const CalibrationOptions& options) {
  const auto t_start = std::chrono::steady_clock::now();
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

  // The model's surface, and where it sits.
  const std::vector<fem::Triangle> boundary = fem::ExtractBoundary(rec.mesh).triangles;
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
  std::vector<std::vector<Eigen::Vector3d>> normals;
  for (int f : loaded) {
    trees.emplace_back(filtered[f]);
    normals.push_back(options.point_to_plane ? trees.back().EstimateNormals(options.normal_neighbours)
                                             : std::vector<Eigen::Vector3d>{});
  }
  std::optional<VisibilityRenderer> view;
  if (rec.camera)
    view.emplace(*rec.camera, result.cloud_to_model * rec.camera->X_WC, boundary,
                 options.visibility_tolerance);
  result.setup_seconds = Seconds(t_start);

  const RefinedSurface refined(boundary, options.refine);
  const double support_clearance = 1.5 * options.filter.plane_keep_above;
  std::vector<FrameSimulation> last_sims;
  std::vector<ChamferResult> last_res;
  std::vector<std::vector<bool>> last_vis;
  auto evaluate = [&](const Eigen::VectorXd& u) {
    Eigen::VectorXd values(dim);
    for (int k = 0; k < dim; ++k) values[k] = fit[k].FromUnit(std::clamp(u[k], 0.0, 1.0));
    auto t0 = std::chrono::steady_clock::now();
    sim.SetParameters(values);
    last_sims = sim.Simulate();
    result.simulation_seconds += Seconds(t0);
    for (const auto& fs : last_sims) result.newton_iterations += fs.newton_iterations;
    last_res.clear();
    last_vis.clear();
    double total = 0;
    bool ok = true;
    for (std::size_t k = 0; k < last_sims.size(); ++k) {
      const auto& s = last_sims[k];
      ok = ok && s.ok;
      t0 = std::chrono::steady_clock::now();
      std::vector<bool> vis, loose;
      if (view) {
        view->Visible(s.positions, &vis, &loose);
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
      result.visibility_seconds += Seconds(t0);
      t0 = std::chrono::steady_clock::now();
      std::vector<Eigen::Vector3d> vertex_normals, y_normals;
      if (options.point_to_plane) vertex_normals = fem::VertexNormals(s.positions, boundary);
      const std::vector<Eigen::Vector3d> model_y =
          refined.Points(s.positions, loose, options.point_to_plane ? &vertex_normals : nullptr,
                         &y_normals);
      last_res.push_back(ChamferError(refined.Points(s.positions, vis), model_y, trees[k],
                                      options.alpha,
                                      options.point_to_plane ? &normals[k] : nullptr,
                                      options.point_to_plane ? &y_normals : nullptr));
      result.error_seconds += Seconds(t0);
      last_vis.push_back(std::move(vis));
      total += last_res.back().error;
    }
    if (!ok || !std::isfinite(total)) return kHuge;
    return total / static_cast<double>(last_sims.size());
  };

  // 4. Nelder-Mead from several starts.
  const auto t_fit = std::chrono::steady_clock::now();
  result.optimizer = MinimizeNelderMead(evaluate, dim, options.optimizer, options.on_evaluation);
  int evaluations = result.optimizer.evaluations;
  const Eigen::VectorXd u_best = result.optimizer.u;

  // 5. Hessian in the unit cube (stencil kept inside the cube), then natural coordinates.
  const double h = options.hessian_step;
  Eigen::VectorXd c = u_best;
  for (int i = 0; i < dim; ++i) c[i] = std::clamp(c[i], h, 1.0 - h);
  auto at = [&](int i, double di, int j, double dj) {
    Eigen::VectorXd u = c;
    if (i >= 0) u[i] += di;
    if (j >= 0) u[j] += dj;
    ++evaluations;
    return evaluate(u);
  };
  const double f0 = at(-1, 0, -1, 0);
  Eigen::MatrixXd hu(dim, dim);
  for (int i = 0; i < dim; ++i) {
    hu(i, i) = (at(i, h, -1, 0) - 2 * f0 + at(i, -h, -1, 0)) / (h * h);
    for (int j = 0; j < i; ++j) {
      hu(i, j) = hu(j, i) = (at(i, h, j, h) - at(i, h, j, -h) - at(i, -h, j, h) +
                             at(i, -h, j, -h)) / (4 * h * h);
    }
  }
  Eigen::MatrixXd hn(dim, dim);
  for (int i = 0; i < dim; ++i)
    for (int j = 0; j < dim; ++j)
      hn(i, j) = hu(i, j) / (fit[i].NaturalPerUnit() * fit[j].NaturalPerUnit());
  result.hessian = hn;

  // 6. The optimum again, for the residuals (and the warm state of the scenes).
  result.error = evaluate(u_best);
  ++evaluations;
  result.evaluations = evaluations;
  result.seconds = Seconds(t_start);
  result.seconds_per_evaluation = Seconds(t_fit) / evaluations;

  result.residual_count = 0;
  // Independent residuals: the visible mesh vertices (the refined points between them are
  // interpolated, not independent).
  for (const auto& v : last_vis)
    result.residual_count += static_cast<int>(std::count(v.begin(), v.end(), true));
  const double sigma2 = result.noise_sigma * result.noise_sigma;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(hn);
  const bool pd = eig.eigenvalues().minCoeff() > 1e-12 * std::max(1e-300, eig.eigenvalues().cwiseAbs().maxCoeff());
  result.covariance = Eigen::MatrixXd::Constant(dim, dim, std::numeric_limits<double>::infinity());
  if (pd && result.residual_count > 0)
    result.covariance = sigma2 / result.residual_count * (hn / 2).inverse();
  for (int k = 0; k < dim; ++k) {
    ParameterFit p;
    p.parameter = fit[k];
    p.value = fit[k].FromUnit(u_best[k]);
    const double s_nat = std::sqrt(std::max(0.0, result.covariance(k, k)));
    if (fit[k].scale == ParameterScale::kLog) {
      p.relative_sigma = s_nat;  // sigma of ln p
      p.sigma = s_nat * p.value;
    } else {
      p.sigma = s_nat;
      p.relative_sigma = p.value != 0 ? s_nat / std::abs(p.value)
                                      : std::numeric_limits<double>::infinity();
    }
    p.at_bound = u_best[k] < 1e-3 || u_best[k] > 1 - 1e-3;
    const double range_sigma = fit[k].scale == ParameterScale::kLog
                                   ? s_nat / fit[k].NaturalPerUnit()
                                   : s_nat / (fit[k].upper - fit[k].lower);
    if (!pd) {
      p.identifiable = false;
      p.note = "the error is flat or not convex here (Hessian not positive definite)";
    } else if (range_sigma > 0.5) {
      p.identifiable = false;
      p.note = "1-sigma interval wider than half the search range";
    } else if (fit[k].scale == ParameterScale::kLog && p.relative_sigma > 0.5) {
      p.identifiable = false;
      p.note = "relative uncertainty above 50 %";
    }
    if (p.at_bound)
      p.note += std::string(p.note.empty() ? "" : "; ") + "the optimum is at a search bound";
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
  json params = json::array();
  for (const auto& p : r.parameters) {
    params.push_back({{"field", p.parameter.path},
                      {"value", p.value},
                      {"sigma", std::isfinite(p.sigma) ? json(p.sigma) : json(nullptr)},
                      {"relative_sigma",
                       std::isfinite(p.relative_sigma) ? json(p.relative_sigma) : json(nullptr)},
                      {"identifiable", p.identifiable},
                      {"at_bound", p.at_bound},
                      {"note", p.note},
                      {"lower", p.parameter.lower},
                      {"upper", p.parameter.upper},
                      {"scale", p.parameter.scale == ParameterScale::kLog ? "log" : "lin"}});
  }
  j["parameters"] = params;
  j["error_m2"] = r.error;
  j["rms_residual_m"] = std::sqrt(std::max(0.0, r.error));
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
                      {"evaluations", s.evaluations}, {"nlopt_result", s.nlopt_result}});
  }
  j["starts"] = starts;
  j["iterations"] = static_cast<int>(r.optimizer.trace.size());
  j["evaluations"] = r.evaluations;
  j["seconds"] = r.seconds;
  j["setup_seconds"] = r.setup_seconds;
  j["seconds_per_evaluation"] = r.seconds_per_evaluation;
  j["seconds_in_evaluations"] = {{"simulation", r.simulation_seconds},
                                 {"visibility", r.visibility_seconds},
                                 {"error", r.error_seconds}};
  j["newton_iterations"] = r.newton_iterations;
  j["alignment"] = {{"frame", r.alignment_frame},
                    {"icp_rms_m", r.icp.rms},
                    {"icp_inlier_fraction", r.icp.inlier_fraction},
                    {"icp_iterations", r.icp.iterations},
                    {"converged", r.icp.converged}};
  json m = json::array();
  for (int a = 0; a < 4; ++a) {
    json row = json::array();
    for (int b = 0; b < 4; ++b) row.push_back(r.cloud_to_model.matrix()(a, b));
    m.push_back(row);
  }
  j["alignment"]["cloud_to_model"] = m;
  json h = json::array(), cov = json::array();
  for (int a = 0; a < r.hessian.rows(); ++a) {
    json hr = json::array(), cr = json::array();
    for (int b = 0; b < r.hessian.cols(); ++b) {
      hr.push_back(r.hessian(a, b));
      cr.push_back(std::isfinite(r.covariance(a, b)) ? json(r.covariance(a, b)) : json(nullptr));
    }
    h.push_back(hr);
    cov.push_back(cr);
  }
  j["uncertainty"] = {{"coordinates", "ln(value) for log-scaled, value for linear"},
                      {"hessian", h},
                      {"covariance", cov},
                      {"residual_count", r.residual_count},
                      {"formula", "Cov = sigma^2 / N (H / 2)^-1"}};
  j["warnings"] = r.warnings;
  std::ofstream(dir / "result.json") << j.dump(1) << "\n";

  std::ofstream csv(dir / "trace.csv");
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
  WriteConvergencePlot(r.optimizer.trace, static_cast<int>(r.optimizer.starts.size()),
                       dir / "convergence.png");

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
  std::ofstream(dir / "calibrated.xml")
      << RewriteSceneFields(template_xml, *scene, fields, values);

  // Per-vertex residuals (for display and the diagnosis of what the model misses).
  for (const auto& f : r.frames) {
    std::ofstream out(dir / ("residuals-" + f.name + ".csv"));
    out.precision(9);
    out << "vertex,x,y,z,visible,residual\n";
    for (std::size_t i = 0; i < f.positions.size(); ++i) {
      if (std::isnan(f.surface_residual[i])) continue;
      out << i << "," << f.positions[i].x() << "," << f.positions[i].y() << ","
          << f.positions[i].z() << "," << int(f.visible[i]) << "," << f.surface_residual[i]
          << "\n";
    }
  }
  if (pictures) {
    const std::vector<fem::Triangle> boundary = fem::ExtractBoundary(rec.mesh).triangles;
    render::Renderer renderer;
    for (const auto& f : r.frames)
      WriteResidualPicture(rec, r, f, boundary, renderer, dir / ("frame-" + f.name + ".png"));
  }
}

}  // namespace pliant::calibration
