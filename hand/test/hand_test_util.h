// Helpers shared by the hand tests.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "pliant/hand/hand_model.h"
#include "pliant/hand/s5fh.h"

namespace pliant::hand::test {

/// hand/data/s5fh, found from this file so it works from any build tree.
inline std::string DataDir() {
  return (std::filesystem::path(__FILE__).parent_path().parent_path() / "data" / "s5fh").string();
}

inline const HandModel& RightHand() {
  static const HandModel model = s5fh::Load(DataDir(), s5fh::Side::kRight);
  return model;
}

inline const HandModel& LeftHand() {
  static const HandModel model = s5fh::Load(DataDir(), s5fh::Side::kLeft);
  return model;
}

/// Uniform random motor positions within the model's limits, from a seeded generator.
template <typename Rng>
Eigen::VectorXd RandomMotors(const HandModel& model, Rng& rng, double margin = 0.0) {
  Eigen::VectorXd m(model.num_motors());
  for (int k = 0; k < model.num_motors(); ++k) {
    const double lo = model.motors()[k].lower, hi = model.motors()[k].upper;
    const double u = std::uniform_real_distribution<double>(0, 1)(rng);
    m(k) = lo + margin * (hi - lo) + u * (1 - 2 * margin) * (hi - lo);
  }
  return m;
}

/// Writes `text` to a temporary file named `name` and returns its path.
inline std::string WriteTempFile(const std::string& name, const std::string& text) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() / name;
  std::ofstream(path) << text;
  return path.string();
}

}  // namespace pliant::hand::test
