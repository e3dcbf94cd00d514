#include "calculix.h"

#include <sys/wait.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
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

std::string Num(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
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
  if (!boundary.str().empty()) out << "*BOUNDARY\n" << boundary.str();
  if (p.nlgeom) {
    out << "*STEP, NLGEOM, INC=1000\n*STATIC\n"
        << Num(p.initial_increment) << ", 1.0, 1e-6, " << Num(p.max_increment) << "\n";
  } else {
    out << "*STEP\n*STATIC\n";
  }
  // Nodal loads: point forces plus the consistent loads of the tractions, summed per node.
  std::map<int, Vec3> loads;  // node number -> force
  for (const auto& [v, f] : p.point_forces) {
    auto [it, inserted] = loads.try_emplace(v + 1, Vec3::Zero());
    it->second += f;
  }
  for (const Traction& tr : p.tractions) {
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
  if (!loads.empty()) {
    out << "*CLOAD\n";
    for (const auto& [node, f] : loads) {
      for (int d = 0; d < 3; ++d) {
        if (f[d] != 0.0) out << node << ", " << d + 1 << ", " << Num(f[d]) << "\n";
      }
    }
  }
  out << "*NODE PRINT, NSET=NALL\nU\n*NODE FILE\nU\n*END STEP\n";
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
  const std::vector<Vec3> all =
      ParseDat(ReadAll(work_dir / "job.dat"), nv + n_mid, &r.final_time, &r.increments);
  if (std::abs(r.final_time - 1.0) > 1e-9) {
    throw std::runtime_error("calculix: the step stopped at time " + std::to_string(r.final_time) +
                             " (not converged):\n" + Tail(log));
  }
  r.displacements.assign(all.begin(), all.begin() + nv);
  r.mid_edge_displacements.assign(all.begin() + nv, all.end());
  const std::vector<Vec3> frd = ParseFrd(ReadAll(work_dir / "job.frd"), nv + n_mid);
  r.frd_displacements.assign(frd.begin(), frd.begin() + nv);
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
