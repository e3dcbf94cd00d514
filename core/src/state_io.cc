#include "pliant/core/state_io.h"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pliant/core/atomic_file.h"
#include "pliant/core/error.h"
#include "pliant/core/scene.h"

namespace pliant::core {

StateFrame CaptureState(Scene& scene) {
  StateFrame frame;
  frame.step = scene.step_count();
  frame.time = scene.time();
  scene.root()->ForEachComponent([&](Component& c) {
    if (auto* s = dynamic_cast<StateContainer*>(&c)) {
      auto p = s->CurrentPositions();
      frame.states[c.path()].assign(p.begin(), p.end());
    }
  });
  return frame;
}

namespace {
bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}
}  // namespace

void WriteStateDump(const StateDump& dump, const std::string& path) {
  const bool json = EndsWith(path, ".json");
  PLIANT_CHECK_INPUT(json || EndsWith(path, ".csv"), SourceLocation{path}, 
                     "state dump must end in .json or .csv");
  AtomicOutputFile file(path, /*binary=*/false);
  std::ostream& out = file.stream();
  out << std::setprecision(17);
  if (json) {
    nlohmann::json j;
    j["format"] = "pliant-state-v1";
    j["scene"] = dump.scene;
    j["frames"] = nlohmann::json::array();
    for (const StateFrame& f : dump.frames) {
      nlohmann::json jf;
      jf["step"] = f.step;
      jf["time"] = f.time;
      jf["states"] = nlohmann::json::object();
      for (const auto& [name, points] : f.states) {
        nlohmann::json list = nlohmann::json::array();
        for (const auto& p : points) list.push_back({p.x(), p.y(), p.z()});
        jf["states"][name] = std::move(list);
      }
      j["frames"].push_back(std::move(jf));
    }
    out << j.dump(1) << "\n";
  } else {
    out << "step,time,component,index,x,y,z\n";
    for (const StateFrame& f : dump.frames)
      for (const auto& [name, points] : f.states)
        for (std::size_t i = 0; i < points.size(); ++i)
          out << f.step << ',' << f.time << ',' << name << ',' << i << ',' << points[i].x() << ','
              << points[i].y() << ',' << points[i].z() << '\n';
  }
  file.Commit();
}

namespace {

StateDump ReadJson(const std::string& path, std::istream& in) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError({path}, StrCat("invalid JSON: ", e.what()));
  } catch (const nlohmann::json::out_of_range& e) {
    // A number literal beyond double's range (e.g. 1e999) is refused by the parser itself.
    throw InputError({path}, StrCat("a number is out of range: ", e.what()));
  }
  StateDump dump;
  try {
    PLIANT_CHECK_INPUT(j.value("format", "") == "pliant-state-v1", SourceLocation{path},
                       "not a Pliant state dump (format must be \"pliant-state-v1\")");
    dump.scene = j.value("scene", "");
    for (const auto& jf : j.at("frames")) {
      StateFrame f;
      f.step = jf.at("step").get<std::int64_t>();
      f.time = jf.at("time").get<double>();
      for (const auto& [name, list] : jf.at("states").items()) {
        auto& points = f.states[name];
        for (const auto& p : list) {
          PLIANT_CHECK_INPUT(p.is_array() && p.size() == 3, SourceLocation{path}, "frame step ",
                             f.step, ", state '", name, "': a point must be [x, y, z]");
          points.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
        }
      }
      dump.frames.push_back(std::move(f));
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError({path}, StrCat("malformed state dump: ", e.what()));
  }
  return dump;
}

StateDump ReadCsv(const std::string& path, std::istream& in) {
  StateDump dump;
  std::string line;
  int line_number = 1;
  PLIANT_CHECK_INPUT(std::getline(in, line) && line == "step,time,component,index,x,y,z",
                     (SourceLocation{path, 1}),
                     "expected the header 'step,time,component,index,x,y,z'");
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    const SourceLocation here{path, line_number};
    PLIANT_CHECK_INPUT(cells.size() == 7, here, "expected 7 comma-separated values, got ",
                       cells.size());
    double step = 0, time = 0, index = 0;
    Eigen::Vector3d p;
    for (auto [i, out] : {std::pair{0, &step}, {1, &time}, {3, &index}, {4, &p.x()},
                          {5, &p.y()}, {6, &p.z()}}) {
      const std::string e = ParseDouble(cells[i], out);
      PLIANT_CHECK_INPUT(e.empty(), here, "column ", i + 1, ": ", e);
    }
    if (dump.frames.empty() || dump.frames.back().step != static_cast<std::int64_t>(step)) {
      dump.frames.push_back({static_cast<std::int64_t>(step), time, {}});
    }
    auto& points = dump.frames.back().states[cells[2]];
    PLIANT_CHECK_INPUT(static_cast<std::size_t>(index) == points.size(), here,
                       "point index ", index, " out of order (expected ", points.size(), ")");
    points.push_back(p);
  }
  return dump;
}

}  // namespace

StateDump ReadStateDump(const std::string& path) {
  std::ifstream in(path);
  PLIANT_CHECK_INPUT(in.good(), SourceLocation{path}, "cannot open the state dump");
  if (EndsWith(path, ".json")) return ReadJson(path, in);
  if (EndsWith(path, ".csv")) return ReadCsv(path, in);
  throw InputError({path}, "state dump must end in .json or .csv");
}

StateComparison CompareStates(const StateDump& reference, const StateDump& current) {
  StateComparison c;
  double sum_squares = 0.0;
  static const char* kAxis[] = {"x", "y", "z"};
  for (const StateFrame& ref : reference.frames) {
    const StateFrame* cur = nullptr;
    for (const StateFrame& f : current.frames)
      if (f.step == ref.step) cur = &f;
    if (cur == nullptr) {
      c.mismatches.push_back(StrCat("step ", ref.step, " is missing from the current dump"));
      continue;
    }
    for (const auto& [name, points] : ref.states) {
      auto it = cur->states.find(name);
      if (it == cur->states.end()) {
        c.mismatches.push_back(StrCat("step ", ref.step, ": state '", name, "' is missing"));
        continue;
      }
      if (it->second.size() != points.size()) {
        c.mismatches.push_back(StrCat("step ", ref.step, ": state '", name, "' has ",
                                      it->second.size(), " points, the reference ",
                                      points.size()));
        continue;
      }
      for (std::size_t i = 0; i < points.size(); ++i)
        for (int k = 0; k < 3; ++k) {
          const double d = std::abs(it->second[i][k] - points[i][k]);
          sum_squares += d * d;
          ++c.dofs;
          if (d > c.max_abs || c.worst.empty()) {
            if (d > c.max_abs) c.max_abs = d;
            c.worst = StrCat("step ", ref.step, " ", name, "[", i, "].", kAxis[k]);
          }
        }
    }
    for (const auto& [name, points] : cur->states)
      if (!ref.states.count(name))
        c.mismatches.push_back(StrCat("step ", ref.step, ": state '", name,
                                      "' is not in the reference"));
  }
  if (reference.frames.empty()) c.mismatches.push_back("the reference has no frames");
  c.rms = c.dofs > 0 ? std::sqrt(sum_squares / static_cast<double>(c.dofs)) : 0.0;
  return c;
}

}  // namespace pliant::core
