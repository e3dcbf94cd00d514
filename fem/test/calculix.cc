#include "calculix.h"

#include <sys/wait.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <stdexcept>

#include "pliant/fem/mesh_topology.h"

namespace pliant::fem::calculix {
namespace {

std::string ReadAll(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return {};
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::string Tail(const std::string& text, size_t n = 3000) {
  return text.size() <= n ? text : "..." + text.substr(text.size() - n);
}

// ccx reads a number from at most 20 characters: the shortest of 17, 15, 13 significant digits
// that fits (13 always does).
std::string Num(double x) {
  char buf[40];
  for (const char* format : {"%.17g", "%.15g", "%.13g"}) {
    std::snprintf(buf, sizeof buf, format, x);
    if (std::strlen(buf) <= 20) break;
  }
  return buf;
}

}  // namespace

std::vector<std::array<int, 2>> MidEdges(const TetMesh& mesh) {
  std::vector<std::array<int, 2>> edges;
  edges.reserve(mesh.tetrahedra.size() * 6);
  for (const Tetra& t : mesh.tetrahedra) {
    for (int a = 0; a < 4; ++a) {
      for (int b = a + 1; b < 4; ++b) {
        edges.push_back({std::min(t[a], t[b]), std::max(t[a], t[b])});
      }
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  return edges;
}

std::string WriteDeck(const Problem& p) {
  if (!(p.young_modulus > 0.0) || !(p.poisson_ratio > -1.0 && p.poisson_ratio < 0.5)) {
    throw std::invalid_argument("calculix: E must be > 0 and nu in (-1, 0.5)");
  }
  const TetMesh& m = p.mesh;
  const int nv = static_cast<int>(m.points.size());
  const bool quadratic = p.element == Element::kC3D10;
  std::vector<std::array<int, 2>> edges;
  std::map<std::array<int, 2>, int> mid;  // edge -> node number (1-based)
  if (quadratic) {
    edges = MidEdges(m);
    for (size_t e = 0; e < edges.size(); ++e) mid[edges[e]] = nv + static_cast<int>(e) + 1;
  }
  const auto mid_of = [&](int a, int b) { return mid.at({std::min(a, b), std::max(a, b)}); };

  std::ostringstream out;
  out << "*HEADING\nPliant CalculiX harness\n*NODE, NSET=NALL\n";
  for (int v = 0; v < nv; ++v) {
    const Vec3& x = m.points[v];
    out << v + 1 << ", " << Num(x.x()) << ", " << Num(x.y()) << ", " << Num(x.z()) << "\n";
  }
  for (size_t e = 0; e < edges.size(); ++e) {
    const Vec3 x = 0.5 * (m.points[edges[e][0]] + m.points[edges[e][1]]);
    out << nv + e + 1 << ", " << Num(x.x()) << ", " << Num(x.y()) << ", " << Num(x.z()) << "\n";
  }
  out << "*ELEMENT, TYPE=" << (quadratic ? "C3D10" : "C3D4") << ", ELSET=EALL\n";
  for (size_t t = 0; t < m.tetrahedra.size(); ++t) {
    const Tetra& n = m.tetrahedra[t];
    out << t + 1 << ", " << n[0] + 1 << ", " << n[1] + 1 << ", " << n[2] + 1 << ", " << n[3] + 1;
    if (quadratic) {
      out << ", " << mid_of(n[0], n[1]) << ", " << mid_of(n[1], n[2]) << ", " << mid_of(n[2], n[0])
          << ", " << mid_of(n[0], n[3]) << ", " << mid_of(n[1], n[3]) << ", " << mid_of(n[2], n[3]);
    }
    out << "\n";
  }
  out << "*MATERIAL, NAME=MAT\n*ELASTIC\n"
      << Num(p.young_modulus) << ", " << Num(p.poisson_ratio) << "\n"
      << "*SOLID SECTION, ELSET=EALL, MATERIAL=MAT\n";
  // The table: per node, a ground node on the plane (fixed) and a GAPUNI element (ground, node)
  // whose clearance is the node's rest distance; one *GAP card per distinct clearance.
  std::vector<int> ground_nodes;
  if (!p.table.points.empty()) {
    if (!p.nlgeom) throw std::invalid_argument("calculix: a table needs nlgeom");
    if (!(p.table.stiffness > 0.0)) throw std::invalid_argument("calculix: table stiffness <= 0");
    const Vec3 n = p.table.normal.normalized();
    std::vector<char> on(nv, 0);
    for (int v : p.table.points) on.at(v) = 1;
    std::vector<std::pair<int, Vec3>> touching;  // node number, rest position
    for (int v = 0; v < nv; ++v)
      if (on[v]) touching.push_back({v + 1, m.points[v]});
    for (size_t e = 0; e < edges.size(); ++e)
      if (on[edges[e][0]] && on[edges[e][1]])
        touching.push_back({nv + static_cast<int>(e) + 1,
                            0.5 * (m.points[edges[e][0]] + m.points[edges[e][1]])});
    const int first_ground = nv + static_cast<int>(edges.size()) + 1;
    out << "*NODE, NSET=NGROUND\n";
    std::map<std::string, std::vector<std::pair<int, int>>> by_clearance;  // -> (ground, node)
    for (size_t i = 0; i < touching.size(); ++i) {
      const auto& [node, x] = touching[i];
      const double clearance = n.dot(x) - p.table.offset;
      const Vec3 g = x - clearance * n;
      const int ground = first_ground + static_cast<int>(i);
      out << ground << ", " << Num(g.x()) << ", " << Num(g.y()) << ", " << Num(g.z()) << "\n";
      by_clearance[Num(clearance)].push_back({ground, node});
      ground_nodes.push_back(ground);
    }
    int element = static_cast<int>(m.tetrahedra.size()) + 1, set = 0;
    for (const auto& [clearance, pairs] : by_clearance) {
      out << "*ELEMENT, TYPE=GAPUNI, ELSET=EGAP" << ++set << "\n";
      for (const auto& [ground, node] : pairs) out << element++ << ", " << ground << ", " << node << "\n";
      out << "*GAP, ELSET=EGAP" << set << "\n"
          << clearance << ", " << Num(n.x()) << ", " << Num(n.y()) << ", " << Num(n.z()) << ", , "
          << Num(p.table.stiffness) << ", " << Num(p.table.open_force) << "\n";
    }
  }
  // Fixed dofs as bit masks per point; a C3D10 mid-edge node inherits the dofs fixed at both
  // ends of its edge, so that a constrained face of the linear mesh is the whole quadratic face.
  std::vector<int> fixed(nv, 0);
  for (int v : p.fixed_points) fixed.at(v) = 7;
  for (const auto& [v, d] : p.fixed_dofs) fixed.at(v) |= 1 << d;
  std::ostringstream boundary;
  const auto write_fixed = [&](int node, int mask) {
    if (mask == 7) {
      boundary << node << ", 1, 3\n";
      return;
    }
    for (int d = 0; d < 3; ++d) {
      if (mask & (1 << d)) boundary << node << ", " << d + 1 << ", " << d + 1 << "\n";
    }
  };
  for (int v = 0; v < nv; ++v) write_fixed(v + 1, fixed[v]);
  for (size_t e = 0; e < edges.size(); ++e) {
    write_fixed(nv + static_cast<int>(e) + 1, fixed[edges[e][0]] & fixed[edges[e][1]]);
  }
  for (int g : ground_nodes) write_fixed(g, 7);
  if (!boundary.str().empty()) out << "*BOUNDARY\n" << boundary.str();
  const bool multi = !p.steps.empty();
  if (multi && (!p.point_forces.empty() || !p.tractions.empty())) {
    throw std::invalid_argument("calculix: with steps, the loads belong to the steps");
  }
  if (p.print_reactions) {
    std::vector<int> nodes;
    for (int v = 0; v < nv; ++v)
      if (fixed[v] != 0) nodes.push_back(v + 1);
    for (size_t e = 0; e < edges.size(); ++e)
      if ((fixed[edges[e][0]] & fixed[edges[e][1]]) != 0) nodes.push_back(nv + e + 1);
    nodes.insert(nodes.end(), ground_nodes.begin(), ground_nodes.end());
    if (nodes.empty()) throw std::invalid_argument("calculix: print_reactions without fixed dofs");
    out << "*NSET, NSET=NREACT\n";
    for (size_t i = 0; i < nodes.size(); ++i)
      out << nodes[i] << ((i + 1) % 16 == 0 || i + 1 == nodes.size() ? "\n" : ", ");
  }
  // Nodal loads: point forces plus the consistent loads of the tractions, summed per node.
  const auto write_loads = [&](const std::vector<std::pair<int, Vec3>>& point_forces,
                               const std::vector<Traction>& tractions, bool replace) {
    std::map<int, Vec3> loads;  // node number -> force
    for (const auto& [v, f] : point_forces) {
      auto [it, inserted] = loads.try_emplace(v + 1, Vec3::Zero());
      it->second += f;
    }
    for (const Traction& tr : tractions) {
      const Triangle& t = tr.triangle;
      const double area =
          0.5 * (m.points[t[1]] - m.points[t[0]]).cross(m.points[t[2]] - m.points[t[0]]).norm();
      const Vec3 share = area * tr.traction / 3.0;
      for (int k = 0; k < 3; ++k) {
        const int node = quadratic ? mid_of(t[k], t[(k + 1) % 3]) : t[k] + 1;
        auto [it, inserted] = loads.try_emplace(node, Vec3::Zero());
        it->second += share;
      }
    }
    if (!loads.empty() || replace) {
      out << (replace ? "*CLOAD, OP=NEW\n" : "*CLOAD\n");
      for (const auto& [node, f] : loads) {
        for (int d = 0; d < 3; ++d) {
          if (f[d] != 0.0) out << node << ", " << d + 1 << ", " << Num(f[d]) << "\n";
        }
      }
    }
  };
  const auto step_header = [&]() {
    if (p.nlgeom) {
      out << "*STEP, NLGEOM, INC=1000\n*STATIC\n"
          << Num(p.initial_increment) << ", 1.0, "
        << (p.min_increment == 1e-6 ? std::string("1e-6") : Num(p.min_increment)) << ", "
        << Num(p.max_increment) << "\n";
      // The table's gap elements open and close during the first iterations of an increment:
      // CalculiX's default of 4 iterations before it judges divergence (I_0) cuts the
      // increment until it gives up; 8 (and I_R 10 before the rate test) lets them settle.
      if (!p.table.points.empty())
        out << "*CONTROLS, PARAMETERS=TIME INCREMENTATION\n8,10,9,16,10,4,,5,,\n";
    } else {
      out << "*STEP\n*STATIC\n";
    }
  };
  if (!multi) {
    step_header();
    write_loads(p.point_forces, p.tractions, false);
    out << "*NODE PRINT, NSET=NALL\nU\n";
    if (p.print_reactions) out << "*NODE PRINT, NSET=NREACT, TOTALS=ONLY\nRF\n";
    out << "*NODE FILE\nU\n*END STEP\n";
    return out.str();
  }
  for (size_t k = 0; k < p.steps.size(); ++k) {
    step_header();
    write_loads(p.steps[k].point_forces, p.steps[k].tractions, k > 0);
    // FREQUENCY beyond INC: printed at the end of the step only.
    out << "*NODE PRINT, NSET=NALL, FREQUENCY=100000\nU\n";
    if (p.print_reactions)
      out << "*NODE PRINT, NSET=NREACT, TOTALS=ONLY, FREQUENCY=100000\nRF\n";
    out << "*END STEP\n";
  }
  return out.str();
}

bool CalculixAvailable() { return std::system("command -v ccx > /dev/null 2>&1") == 0; }

std::vector<Vec3> ParseDat(const std::string& text, int num_nodes, double* final_time,
                           int* increments) {
  constexpr std::string_view kHeader = "displacements (vx,vy,vz)";
  size_t last = std::string::npos;
  int blocks = 0;
  for (size_t at = text.find(kHeader); at != std::string::npos; at = text.find(kHeader, at + 1)) {
    last = at;
    ++blocks;
  }
  if (last == std::string::npos) throw std::runtime_error("calculix: no displacements in .dat");
  std::istringstream in(text.substr(last));
  std::string line;
  std::getline(in, line);  // " displacements (vx,vy,vz) for set NALL and time  0.1000000E+01"
  const size_t time_at = line.find("time");
  const double time = time_at == std::string::npos ? 0.0 : std::strtod(&line[time_at + 4], nullptr);
  std::vector<Vec3> u(num_nodes, Vec3::Constant(std::nan("")));
  int read = 0;
  bool started = false;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    long node;
    double x, y, z;
    if (!(ls >> node >> x >> y >> z)) {
      if (started) break;  // the blank line after the block
      continue;            // the blank line after the header
    }
    started = true;
    if (node >= 1 && node <= num_nodes) {
      u[node - 1] = Vec3(x, y, z);
      ++read;
    }
  }
  if (read != num_nodes) {
    throw std::runtime_error("calculix: .dat block has " + std::to_string(read) + " of " +
                             std::to_string(num_nodes) + " nodes");
  }
  if (final_time != nullptr) *final_time = time;
  if (increments != nullptr) *increments = blocks;
  return u;
}

std::vector<Vec3> ParseFrd(const std::string& text, int num_nodes) {
  size_t last = std::string::npos;
  for (size_t at = text.find(" -4  DISP"); at != std::string::npos;
       at = text.find(" -4  DISP", at + 1)) {
    last = at;
  }
  if (last == std::string::npos) throw std::runtime_error("calculix: no DISP block in .frd");
  std::istringstream in(text.substr(last));
  std::string line;
  std::vector<Vec3> u(num_nodes, Vec3::Constant(std::nan("")));
  int read = 0;
  while (std::getline(in, line)) {
    if (line.rfind(" -3", 0) == 0) break;
    if (line.rfind(" -1", 0) != 0 || line.size() < 13 + 36) continue;
    const long node = std::strtol(line.substr(3, 10).c_str(), nullptr, 10);
    Vec3 v;
    for (int d = 0; d < 3; ++d) v[d] = std::strtod(line.substr(13 + 12 * d, 12).c_str(), nullptr);
    if (node >= 1 && node <= num_nodes) {
      u[node - 1] = v;
      ++read;
    }
  }
  if (read != num_nodes) {
    throw std::runtime_error("calculix: .frd DISP block has " + std::to_string(read) + " of " +
                             std::to_string(num_nodes) + " nodes");
  }
  return u;
}

namespace {

// (time, total) of every "total force (fx,fy,fz) for set ... and time t" block of a .dat text.
std::vector<std::pair<double, Vec3>> ParseTotals(const std::string& text) {
  constexpr std::string_view kHeader = "total force (fx,fy,fz)";
  std::vector<std::pair<double, Vec3>> out;
  for (size_t at = text.find(kHeader); at != std::string::npos; at = text.find(kHeader, at + 1)) {
    const size_t eol = text.find('\n', at);
    const std::string line = text.substr(at, eol - at);
    const size_t time_at = line.find("time");
    const double time =
        time_at == std::string::npos ? 0.0 : std::strtod(&line[time_at + 4], nullptr);
    std::istringstream in(text.substr(eol + 1, 400));
    Vec3 f;
    if (!(in >> f.x() >> f.y() >> f.z())) throw std::runtime_error("calculix: bad total force");
    out.emplace_back(time, f);
  }
  if (out.empty()) throw std::runtime_error("calculix: no total force in .dat");
  return out;
}

// Every "displacements" block of a .dat text in order (each printed once per step).
void ReadSteps(const Problem& problem, const std::string& dat, const std::string& sta, int nv,
               int n_mid, const std::string& log, Result* r) {
  constexpr std::string_view kHeader = "displacements (vx,vy,vz)";
  const int steps = static_cast<int>(problem.steps.size());
  std::vector<size_t> starts;
  for (size_t at = dat.find(kHeader); at != std::string::npos; at = dat.find(kHeader, at + 1))
    starts.push_back(at);
  std::vector<std::pair<double, Vec3>> totals;
  if (problem.print_reactions) totals = ParseTotals(dat);
  // Converged increments per step from the .sta summary: "STEP INC ATT ITRS TOT TIME ...".
  std::vector<int> increments(steps, 0);
  {
    std::istringstream in(sta);
    std::string line;
    while (std::getline(in, line)) {
      std::istringstream ls(line);
      int step, inc;
      if (ls >> step >> inc && step >= 1 && step <= steps) ++increments[step - 1];
    }
  }
  for (int k = 0; k < steps; ++k) {
    if (k >= static_cast<int>(starts.size())) {
      throw std::runtime_error("calculix: step " + std::to_string(k + 1) + " of " +
                               std::to_string(steps) + " did not finish (not converged):\n" +
                               Tail(log));
    }
    const size_t end = k + 1 < static_cast<int>(starts.size()) ? starts[k + 1] : dat.size();
    double time = 0.0;
    const std::vector<Vec3> all =
        ParseDat(dat.substr(starts[k], end - starts[k]), nv + n_mid, &time, nullptr);
    if (std::abs(time - (k + 1)) > 1e-6) {
      throw std::runtime_error("calculix: step " + std::to_string(k + 1) + " ended at total time " +
                               std::to_string(time) + " (not converged):\n" + Tail(log));
    }
    StepResult step;
    step.displacements.assign(all.begin(), all.begin() + nv);
    step.mid_edge_displacements.assign(all.begin() + nv, all.end());
    step.increments = increments[k];
    if (problem.print_reactions) {
      if (k >= static_cast<int>(totals.size()) || std::abs(totals[k].first - (k + 1)) > 1e-6)
        throw std::runtime_error("calculix: no total force at the end of step " +
                                 std::to_string(k + 1));
      step.reaction = totals[k].second;
    }
    r->steps.push_back(std::move(step));
  }
  r->final_time = steps;
  r->increments = static_cast<int>(starts.size());
  r->displacements = r->steps.back().displacements;
  r->mid_edge_displacements = r->steps.back().mid_edge_displacements;
}

}  // namespace

Result RunCalculix(const Problem& problem, const std::filesystem::path& work_dir) {
  std::filesystem::create_directories(work_dir);
  for (const char* ext : {".dat", ".frd", ".sta", ".cvg", ".log"}) {
    std::filesystem::remove(work_dir / (std::string("job") + ext));
  }
  {
    std::ofstream deck(work_dir / "job.inp");
    deck << WriteDeck(problem);
    if (!deck)
      throw std::runtime_error("calculix: cannot write " + (work_dir / "job.inp").string());
  }
  const std::string command = "cd '" + work_dir.string() +
                              "' && OMP_NUM_THREADS=1 CCX_NPROC_EQUATION_SOLVER=1 ccx -i job "
                              "> job.log 2>&1";
  const int status = std::system(command.c_str());
  const std::string log = ReadAll(work_dir / "job.log");
  if (status == -1 || !WIFEXITED(status) || WEXITSTATUS(status) != 0 ||
      log.find("*ERROR") != std::string::npos) {
    throw std::runtime_error("calculix: ccx failed in " + work_dir.string() + ":\n" + Tail(log));
  }
  const int nv = static_cast<int>(problem.mesh.points.size());
  const int n_mid =
      problem.element == Element::kC3D10 ? static_cast<int>(MidEdges(problem.mesh).size()) : 0;
  Result r;
  r.work_dir = work_dir;
  const std::string dat = ReadAll(work_dir / "job.dat");
  if (!problem.steps.empty()) {
    ReadSteps(problem, dat, ReadAll(work_dir / "job.sta"), nv, n_mid, log, &r);
    return r;
  }
  const std::vector<Vec3> all = ParseDat(dat, nv + n_mid, &r.final_time, &r.increments);
  if (std::abs(r.final_time - 1.0) > 1e-9) {
    throw std::runtime_error("calculix: the step stopped at time " + std::to_string(r.final_time) +
                             " (not converged):\n" + Tail(log));
  }
  r.displacements.assign(all.begin(), all.begin() + nv);
  r.mid_edge_displacements.assign(all.begin() + nv, all.end());
  const std::vector<Vec3> frd = ParseFrd(ReadAll(work_dir / "job.frd"), nv + n_mid);
  r.frd_displacements.assign(frd.begin(), frd.begin() + nv);
  if (problem.print_reactions) {
    StepResult step;
    step.reaction = ParseTotals(dat).back().second;
    step.displacements = r.displacements;
    step.mid_edge_displacements = r.mid_edge_displacements;
    step.increments = r.increments;
    r.steps.push_back(step);
  }
  return r;
}

std::vector<int> PointsOnPlane(const TetMesh& mesh, int axis, double value, double tol) {
  std::vector<int> out;
  for (int v = 0; v < static_cast<int>(mesh.points.size()); ++v) {
    if (std::abs(mesh.points[v][axis] - value) <= tol) out.push_back(v);
  }
  return out;
}

std::vector<Triangle> BoundaryTrianglesOnPlane(const TetMesh& mesh, int axis, double value,
                                               double tol) {
  std::vector<Triangle> out;
  for (const Triangle& t : ExtractBoundary(mesh).triangles) {
    bool on = true;
    for (int v : t) on = on && std::abs(mesh.points[v][axis] - value) <= tol;
    if (on) out.push_back(t);
  }
  return out;
}

}  // namespace pliant::fem::calculix
