#include "pliant/calibration/press_simulation.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <cmath>
#include <regex>
#include <unistd.h>

#include <Eigen/Geometry>

#include "pliant/fem/mesh_io.h"
#include "pliant/fem/thread_pool.h"

#include "pliant/calibration/components.h"
#include "pliant/core/field_traits.h"
#include "pliant/fem/mechanics_components.h"
#include "pliant/fem/mesh_components.h"

namespace pliant::calibration {

using core::InputError;
using core::SourceLocation;
using core::StrCat;

namespace {

constexpr const char* kPressTemplate =
#include "press_template.inc"
    ;

std::string Join(const std::vector<double>& v) {
  std::string s;
  for (double x : v) {
    if (!s.empty()) s += ' ';
    s += core::FormatDouble(x);
  }
  return s;
}

std::string JoinVec(const Eigen::Vector3d& v) { return Join({v.x(), v.y(), v.z()}); }

bool ParseNumber(std::string_view text, double* out) {
  const std::string s(text);
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size() && std::isfinite(*out);
}

}  // namespace

std::string_view DefaultPressTemplate() { return kPressTemplate; }

double FitParameter::FromUnit(double u) const {
  if (scale == ParameterScale::kLog)
    return std::exp(std::log(lower) + u * (std::log(upper) - std::log(lower)));
  return lower + u * (upper - lower);
}

double FitParameter::ToUnit(double value) const {
  if (scale == ParameterScale::kLog)
    return (std::log(value) - std::log(lower)) / (std::log(upper) - std::log(lower));
  return (value - lower) / (upper - lower);
}

double FitParameter::NaturalPerUnit() const {
  return scale == ParameterScale::kLog ? std::log(upper) - std::log(lower) : upper - lower;
}

FitParameter ParseFitParameter(std::string_view spec, const SourceLocation& where) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t colon = spec.find(':', start);
    parts.emplace_back(spec.substr(start, colon == std::string_view::npos ? spec.npos
                                                                          : colon - start));
    if (colon == std::string_view::npos) break;
    start = colon + 1;
  }
  FitParameter p;
  p.path = parts[0];
  const std::size_t dot = p.path.rfind('.');
  PLIANT_CHECK_INPUT(!p.path.empty() && dot != std::string::npos && dot > 0 &&
                         dot + 1 < p.path.size(),
                     where, "'", spec, "': expected path.field[:lower:upper[:log|lin]], e.g. ",
                     "object/fem.youngModulus:100:1e7:log");
  const std::string field = p.path.substr(dot + 1);
  PLIANT_CHECK_INPUT(parts.size() == 1 || parts.size() == 3 || parts.size() == 4, where, "'",
                     spec, "': expected path.field[:lower:upper[:log|lin]] (", parts.size() - 1,
                     " ':' found)");
  if (parts.size() == 1) {
    if (field == "youngModulus") {
      p.lower = 100;
      p.upper = 1e7;
      p.scale = ParameterScale::kLog;
    } else if (field == "poissonRatio") {
      p.lower = 0;
      p.upper = 0.49;
      p.scale = ParameterScale::kLinear;
    } else {
      throw InputError(where, StrCat("'", spec, "': no default bounds for field '", field,
                                     "': give them as ", p.path, ":lower:upper[:log|lin]"));
    }
    return p;
  }
  PLIANT_CHECK_INPUT(ParseNumber(parts[1], &p.lower), where, "'", spec, "': lower bound '",
                     parts[1], "' is not a finite number");
  PLIANT_CHECK_INPUT(ParseNumber(parts[2], &p.upper), where, "'", spec, "': upper bound '",
                     parts[2], "' is not a finite number");
  PLIANT_CHECK_INPUT(p.lower < p.upper, where, "'", spec, "': lower bound ", parts[1],
                     " must be below the upper bound ", parts[2]);
  if (parts.size() == 4) {
    PLIANT_CHECK_INPUT(parts[3] == "log" || parts[3] == "lin", where, "'", spec, "': scale '",
                       parts[3], "' must be log or lin");
    p.scale = parts[3] == "log" ? ParameterScale::kLog : ParameterScale::kLinear;
  } else {
    p.scale = field == "youngModulus" ? ParameterScale::kLog : ParameterScale::kLinear;
  }
  PLIANT_CHECK_INPUT(p.scale == ParameterScale::kLinear || p.lower > 0, where, "'", spec,
                     "': a log scale needs a lower bound > 0");
  return p;
}

std::vector<FitParameter> DefaultFitParameters() {
  return {ParseFitParameter("object/fem.youngModulus", {}),
          ParseFitParameter("object/fem.poissonRatio", {})};
}

std::vector<int> NodesOnSupport(const fem::TetMesh& mesh, const Support& support,
                                double tolerance) {
  const Eigen::Vector3d n = support.normal.normalized();
  std::vector<int> on;
  for (int i = 0; i < static_cast<int>(mesh.points.size()); ++i)
    if (std::abs(n.dot(mesh.points[i] - support.point)) <= tolerance) on.push_back(i);
  return on;
}

void RemoveInPlaneRigidMotion(const std::vector<Eigen::Vector3d>& rest,
                              const std::vector<int>& base, const Eigen::Vector3d& normal,
                              std::vector<Eigen::Vector3d>* positions) {
  PLIANT_ASSERT(positions->size() == rest.size() && normal.norm() > 0);
  if (base.empty()) return;
  const Eigen::Vector3d n = normal.normalized();
  Eigen::Vector3d c = Eigen::Vector3d::Zero(), mean_u = Eigen::Vector3d::Zero();
  for (int i : base) {
    c += rest[i];
    mean_u += (*positions)[i] - rest[i];
  }
  c /= static_cast<double>(base.size());
  mean_u /= static_cast<double>(base.size());
  double num = 0, den = 0;
  for (int i : base) {
    const Eigen::Vector3d r = n.cross(rest[i] - c);
    num += r.dot((*positions)[i] - rest[i]);
    den += r.squaredNorm();
  }
  const Eigen::Vector3d t = mean_u - n * n.dot(mean_u);
  const double theta = den > 0 ? num / den : 0.0;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(-theta, n).toRotationMatrix();
  for (Eigen::Vector3d& x : *positions) x = c + R * (x - t - c);
}

SupportAnchors ChooseSupportAnchors(const fem::TetMesh& mesh, const Support& support,
                                    double tolerance, const SourceLocation& where) {
  const Eigen::Vector3d n = support.normal.normalized();
  int a = 0;
  n.cwiseAbs().maxCoeff(&a);
  PLIANT_CHECK_INPUT(std::abs(n[a]) >= std::cos(5.0 * M_PI / 180.0), where,
                     "the support normal (", JoinVec(n),
                     ") is more than 5 degrees from a world axis: the press template holds the "
                     "in-plane rigid modes along world axes");
  const int b = (a + 1) % 3, c = (a + 2) % 3;
  std::vector<int> on;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (int i = 0; i < static_cast<int>(mesh.points.size()); ++i) {
    if (std::abs(n.dot(mesh.points[i] - support.point)) <= tolerance) {
      on.push_back(i);
      centroid += mesh.points[i];
    }
  }
  PLIANT_CHECK_INPUT(on.size() >= 2, where, on.size(), " mesh node(s) within ", tolerance,
                     " m of the support plane: the object must rest on it");
  centroid /= static_cast<double>(on.size());
  SupportAnchors s;
  double best = 1e300;
  for (int i : on) {
    const double d = (mesh.points[i] - centroid).norm();
    if (d < best) best = d, s.anchor = i;
  }
  best = -1;
  for (int i : on) {
    const double d = std::abs(mesh.points[i][b] - mesh.points[s.anchor][b]);
    if (d > best) best = d, s.spin = i;
  }
  s.anchor_axes[b] = s.anchor_axes[c] = 1;
  s.spin_axes[c] = 1;
  return s;
}

PressSimulation::PressSimulation(const Recording& recording, std::vector<int> frames,
                                 std::string_view template_xml, const std::string& template_name,
                                 const std::string& base_dir,
                                 std::vector<FitParameter> parameters,
                                 const std::vector<std::pair<std::string, std::string>>& sets)
    : frames_(std::move(frames)), parameters_(std::move(parameters)) {
  const SourceLocation manifest{(recording.dir / "recording.json").string()};
  PLIANT_CHECK_INPUT(recording.support.has_value(), manifest,
                     "world.support: the press model needs the support plane the object rests "
                     "on (none given)");
  Eigen::AlignedBox3d box;
  for (const auto& p : recording.mesh.points) box.extend(p);
  const double on_plane = std::max(1e-6, 1e-4 * box.diagonal().norm());
  anchors_ = ChooseSupportAnchors(recording.mesh, *recording.support, on_plane, manifest);
  base_nodes_ = NodesOnSupport(recording.mesh, *recording.support, on_plane);
  support_normal_ = recording.support->normal;
  // A recording built in memory (no mesh file yet): hand the loader a copy of its mesh.
  std::string mesh_file = recording.mesh_file.string();
  if (mesh_file.empty() || !std::filesystem::is_regular_file(recording.mesh_file)) {
    static int counter = 0;
    const auto file = std::filesystem::temp_directory_path() /
                      StrCat("pliant-calibration-", ::getpid(), "-", counter++, ".msh");
    fem::WriteGmshMesh(recording.mesh, file);
    mesh_file = file.string();
  }
  const Support& sup = *recording.support;
  const Eigen::Vector3d normal = sup.normal.normalized();
  for (int f : frames_) {
    const Frame& frame = recording.frames.at(f);
    auto scene = core::Scene::LoadString(template_xml, template_name, base_dir);
    auto set = [&](const std::string& path, const std::string& value) {
      try {
        scene->SetField(path, value);
      } catch (const InputError& e) {
        throw InputError({template_name}, StrCat("the press template must have '", path,
                                                 "' (set per frame): ", e.message()));
      }
    };
    set("object/loader.filename", mesh_file);
    set("gravity", JoinVec(recording.gravity));
    std::vector<double> nodes, loads;
    for (const PointLoad& l : frame.loads) {
      nodes.push_back(l.node);
      loads.insert(loads.end(), {l.force.x(), l.force.y(), l.force.z()});
    }
    std::string node_text;
    for (double v : nodes) node_text += (node_text.empty() ? "" : " ") + std::to_string(int(v));
    set("object/spread.nodes", node_text);
    set("object/spread.loads", Join(loads));
    set("object/table.normal", JoinVec(normal));
    set("object/table.offset", core::FormatDouble(normal.dot(sup.point)));
    set("object/anchor.indices", std::to_string(anchors_.anchor));
    set("object/anchor.fixedDirections", JoinVec(anchors_.anchor_axes));
    set("object/spin.indices", std::to_string(anchors_.spin));
    set("object/spin.fixedDirections", JoinVec(anchors_.spin_axes));
    for (const auto& [path, value] : sets) {
      try {
        scene->SetField(path, value, {"--set"});
      } catch (const InputError& e) {
        throw InputError({"--set"}, StrCat("'", path, "=", value, "': ", e.message()));
      }
    }
    if (scenes_.empty()) {
      // Each fitted field must be a number of the scene, with bounds inside its own range.
      template_values_.resize(static_cast<int>(parameters_.size()));
      for (std::size_t k = 0; k < parameters_.size(); ++k) {
        const FitParameter& p = parameters_[k];
        const SourceLocation fit{"--fit"};
        core::BaseField* field = nullptr;
        try {
          field = scene->FindField(p.path);
        } catch (const InputError& e) {
          throw InputError(fit, StrCat("'", p.path, "': not a field of the scene ",
                                       template_name, ": ", e.message()));
        }
        const std::string type = field->type_name();
        PLIANT_CHECK_INPUT(type == "double" || type == "int", fit, "'", p.path, "' is a ", type,
                           " field: only int and double fields can be fitted");
        PLIANT_CHECK_INPUT(field->options().kind == core::FieldKind::kParameter, fit, "'",
                           p.path, "' is an output or state field, not a parameter");
        const auto& o = field->options();
        const bool lo_ok = !o.min || (o.min_open ? p.lower > *o.min : p.lower >= *o.min);
        const bool hi_ok = !o.max || (o.max_open ? p.upper < *o.max : p.upper <= *o.max);
        PLIANT_CHECK_INPUT(lo_ok && hi_ok, fit, "'", p.path, "': bounds [", p.lower, ", ",
                           p.upper, "] leave the field's range (",
                           o.min ? StrCat(o.min_open ? "> " : ">= ", *o.min) : "",
                           o.min && o.max ? ", " : "",
                           o.max ? StrCat(o.max_open ? "< " : "<= ", *o.max) : "", ")");
        double v = 0;
        ParseNumber(field->ValueString(), &v);
        template_values_[k] = std::clamp(v, p.lower, p.upper);
      }
    }
    scene->Init();
    auto* loader = scene->Find<fem::VolumeMeshComponent>("object/loader");
    PLIANT_CHECK_INPUT(loader != nullptr && scene->Find<CalibrationSolver>("object/solver") &&
                           scene->Find<fem::MechanicalObject>("object/dof"),
                       SourceLocation{template_name},
                       "the press template needs object/loader (a mesh loader), object/dof "
                       "(MechanicalObject) and object/solver (CalibrationSolver)");
    const auto& pts = loader->mesh().points;
    bool same = pts.size() == recording.mesh.points.size();
    for (std::size_t i = 0; same && i < pts.size(); ++i)
      same = (pts[i] - recording.mesh.points[i]).norm() <= 1e-12 * (1 + pts[i].norm());
    PLIANT_CHECK_INPUT(same, SourceLocation{template_name},
                       "object/loader did not load the recording's mesh node for node (",
                       pts.size(), " vs ", recording.mesh.points.size(), " nodes)");
    scenes_.push_back(std::move(scene));
  }
}

PressSimulation::~PressSimulation() = default;

Eigen::VectorXd PressSimulation::TemplateValues() const { return template_values_; }

void PressSimulation::SetParameters(const Eigen::VectorXd& values) {
  PLIANT_ASSERT(values.size() == static_cast<int>(parameters_.size()));
  // Warm start only after a small step: from far away, Newton may reach another equilibrium
  // (e.g. with elements inverted under the load), and the error would depend on the path.
  Eigen::VectorXd u(values.size());
  for (int k = 0; k < u.size(); ++k) u[k] = parameters_[k].ToUnit(values[k]);
  cold_start_ = last_unit_.size() != u.size() ||
                (u - last_unit_).lpNorm<Eigen::Infinity>() > warm_start_radius_;
  last_unit_ = u;
  for (auto& scene : scenes_) {
    for (std::size_t k = 0; k < parameters_.size(); ++k) {
      core::BaseField* field = scene->FindField(parameters_[k].path);
      const std::string text = field->type_name() == "int"
                                   ? std::to_string(std::lround(values[k]))
                                   : core::FormatDouble(values[k]);
      if (field->ValueString() != text) scene->SetField(parameters_[k].path, text);
    }
  }
}

void PressSimulation::SetInitialShapes(std::vector<std::vector<Eigen::Vector3d>> shapes) {
  PLIANT_ASSERT(shapes.size() == scenes_.size());
  for (std::size_t k = 0; k < shapes.size(); ++k)
    PLIANT_ASSERT(shapes[k].size() == scenes_[k]->Find<fem::MechanicalObject>("object/dof")
                                          ->position.value().size());
  initial_shapes_ = std::move(shapes);
}

FrameSimulation PressSimulation::SimulateFrame(int k) {
  const auto t0 = std::chrono::steady_clock::now();
  core::Scene& scene = *scenes_[k];
  auto* solver = scene.Find<CalibrationSolver>("object/solver");
  auto* dof = scene.Find<fem::MechanicalObject>("object/dof");
  if (!initial_shapes_.empty()) {  // from the caller's prediction
    solver->SetValid();
    dof->position.set(initial_shapes_[k]);
  } else if (!solver->valid() || cold_start_) {  // from the rest shape
    solver->SetValid();
    dof->position.set(scene.Find<fem::VolumeMeshComponent>("object/loader")->mesh().points);
  }
  const int factorizations = solver->factorizations.value();
  scene.Step();
  FrameSimulation s;
  const int after = solver->factorizations.value();  // restarts when the solver is rebuilt
  s.factorizations = after >= factorizations ? after - factorizations : after;
  s.positions = dof->position.value();
  // The anchors fix the in-plane rigid motion arbitrarily: report the shape in the base's gauge.
  RemoveInPlaneRigidMotion(scene.Find<fem::VolumeMeshComponent>("object/loader")->mesh().points,
                           base_nodes_, support_normal_, &s.positions);
  s.status = solver->status.value();
  s.ok = solver->valid() && s.status == "converged";
  s.newton_iterations = solver->newtonIterations.value();
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

std::vector<FrameSimulation> PressSimulation::Simulate(fem::ThreadPool* pool,
                                                       const AfterFrame& after) {
  const int n = static_cast<int>(scenes_.size());
  std::vector<FrameSimulation> out(n);
  // The first solve of each scene runs its symbolic analysis (METIS): kept serial.
  const bool parallel = pool != nullptr && pool->size() > 1 && n > 1 && analysed_;
  std::atomic<int> next{0};
  std::vector<std::exception_ptr> errors(parallel ? pool->size() : 1);
  // Longest first; ties (the first call: no times yet) in frame order.
  last_seconds_.resize(n, 0.0);
  std::vector<int> order(n);
  for (int k = 0; k < n; ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return last_seconds_[a] > last_seconds_[b]; });
  auto work = [&](int t) {
    try {
      for (int i = next.fetch_add(1); i < n; i = next.fetch_add(1)) {
        const int k = order[i];
        const auto t0 = std::chrono::steady_clock::now();
        out[k] = SimulateFrame(k);
        if (after) after(k, out[k], t);
        last_seconds_[k] =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      }
    } catch (...) {
      errors[t] = std::current_exception();
      next.store(n);
    }
  };
  if (parallel) {
    pool->Run(work);
  } else {
    work(0);
  }
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  analysed_ = true;
  initial_shapes_.clear();
  cold_start_ = false;  // the states are now the equilibria of the current values
  return out;
}

std::string RewriteSceneFields(std::string_view template_xml, const core::Scene& scene,
                               const std::vector<std::string>& fields,
                               const std::vector<std::string>& values) {
  std::string text(template_xml);
  for (std::size_t k = 0; k < fields.size(); ++k) {
    const core::BaseField* field = scene.FindField(fields[k]);
    const core::Base* owner = field->owner();
    const int line = owner->location().line;
    PLIANT_CHECK_INPUT(line > 0, owner->location(), owner->Describe(),
                       ": no line in the template to write ", fields[k], " to");
    std::size_t pos = 0;
    for (int l = 1; l < line && pos != std::string::npos; ++l) {
      pos = text.find('\n', pos);
      if (pos != std::string::npos) ++pos;
    }
    const std::string tag = "<" + owner->class_name();
    const std::size_t start = text.find(tag, pos == std::string::npos ? 0 : pos);
    PLIANT_CHECK_INPUT(start != std::string::npos, owner->location(), "no element ", tag,
                       " at this line");
    std::size_t end = start;
    char quote = 0;
    for (; end < text.size(); ++end) {
      const char ch = text[end];
      if (quote) {
        if (ch == quote) quote = 0;
      } else if (ch == '"' || ch == '\'') {
        quote = ch;
      } else if (ch == '>') {
        break;
      }
    }
    const std::string element = text.substr(start, end - start);
    const std::regex attr("(\\s)" + field->name() + "\\s*=\\s*(\"[^\"]*\"|'[^']*')");
    std::smatch m;
    std::string replaced;
    if (std::regex_search(element, m, attr)) {
      replaced = element.substr(0, m.position(0)) + m.str(1) + field->name() + "=\"" +
                 values[k] + "\"" + element.substr(m.position(0) + m.length(0));
    } else {
      const bool self_closing = !element.empty() && element.back() == '/';
      replaced = element.substr(0, element.size() - (self_closing ? 1 : 0)) + " " +
                 field->name() + "=\"" + values[k] + "\"" + (self_closing ? "/" : "");
    }
    text.replace(start, end - start, replaced);
  }
  return text;
}

}  // namespace pliant::calibration
