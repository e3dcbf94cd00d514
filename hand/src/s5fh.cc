#include "pliant/hand/s5fh.h"

#include <filesystem>

namespace pliant::hand::s5fh {

std::string Prefix(Side side) { return side == Side::kRight ? "Right_Hand_" : "Left_Hand_"; }

HandModelOptions ModelOptions(Side side) {
  HandModelOptions options;
  const std::string prefix = Prefix(side);
  for (std::string_view name : kChannelNames)
    options.motor_order.push_back(prefix + std::string(name));
  for (size_t f = 0; f < kFingerNames.size(); ++f) {
    options.fingertips.push_back(FingertipSpec{.name = std::string(kFingerNames[f]),
                                               .link = prefix + std::string(kDistalLinks[f]),
                                               .p_LT = std::nullopt});
  }
  return options;
}

std::string UrdfPath(const std::string& data_dir, Side side) {
  return (std::filesystem::path(data_dir) / (side == Side::kRight ? "s5fh.urdf" : "s5fh_left.urdf"))
      .string();
}

HandModel Load(const std::string& data_dir, Side side) {
  return HandModel::FromUrdfFile(UrdfPath(data_dir, side), ModelOptions(side));
}

}  // namespace pliant::hand::s5fh
