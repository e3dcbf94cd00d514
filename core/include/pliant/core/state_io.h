// State dumps: the positions of every state container of a scene at chosen steps, written as
// JSON or CSV (by file extension), read back, and compared (`pliant compare-state`).
//
// JSON: {"format": "pliant-state-v1", "scene": "...", "frames": [
//          {"step": 100, "time": 1.0, "states": {"/object/state": [[x, y, z], ...]}}]}
// CSV:  a header line `step,time,component,index,x,y,z`, then one line per point.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace pliant::core {

class Scene;

struct StateFrame {
  std::int64_t step = 0;
  double time = 0.0;
  std::map<std::string, std::vector<Eigen::Vector3d>> states;  ///< component path -> #points
};

struct StateDump {
  std::string scene;
  std::vector<StateFrame> frames;
};

/// The current positions of every StateContainer component of the scene.
StateFrame CaptureState(Scene& scene);
/// Writes JSON (.json) or CSV (.csv); throws InputError for another extension or a write error.
void WriteStateDump(const StateDump& dump, const std::string& path);
/// Reads what WriteStateDump wrote; throws InputError with file:line on malformed content.
StateDump ReadStateDump(const std::string& path);

struct StateComparison {
  double max_abs = 0.0;  ///< largest |difference| of one coordinate
  double rms = 0.0;      ///< root mean square over every coordinate compared
  std::int64_t dofs = 0; ///< coordinates compared
  std::string worst;     ///< where the largest difference is: "step 100 /object/state[12].z"
  std::vector<std::string> mismatches;  ///< structural differences (missing frames, sizes)
};

/// Compares the frames with equal step numbers of both dumps.
StateComparison CompareStates(const StateDump& reference, const StateDump& current);

}  // namespace pliant::core
