// The SCHUNK 5-Finger Hand (S5FH / SVH): driver channel order, channel ranges, fingertips, and
// loading the URDFs shipped in hand/data/s5fh/ (GPL-3.0-or-later, see LICENSE there).
//
// Channels (SVHController.h `enum SVHChannel`), each in [0, range_rad] rad, 0 = open hand:
//   0 Thumb_Flexion 0.97, 1 Thumb_Opposition 0.99, 2 Index_Finger_Distal 1.33,
//   3 Index_Finger_Proximal 0.8, 4 Middle_Finger_Distal 1.33, 5 Middle_Finger_Proximal 0.8,
//   6 Ring_Finger 0.98, 7 Pinky 0.98, 8 Finger_Spread 0.58.
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "pliant/hand/hand_model.h"

namespace pliant::hand::s5fh {

enum class Side { kRight, kLeft };

inline constexpr int kNumChannels = 9;
inline constexpr int kNumJoints = 20;
inline constexpr std::array<std::string_view, kNumChannels> kChannelNames = {
    "Thumb_Flexion",        "Thumb_Opposition",
    "Index_Finger_Distal",  "Index_Finger_Proximal",
    "Middle_Finger_Distal", "Middle_Finger_Proximal",
    "Ring_Finger",          "Pinky",
    "Finger_Spread"};
/// Driver range per channel (SVHFingerManager default home settings, range_rad), rad.
inline constexpr std::array<double, kNumChannels> kChannelRange = {0.97, 0.99, 1.33, 0.8, 1.33,
                                                                   0.8,  0.98, 0.98, 0.58};

/// Fingertip names in model order and the distal link of each (without the side prefix).
inline constexpr std::array<std::string_view, 5> kFingerNames = {"thumb", "index", "middle", "ring",
                                                                 "pinky"};
inline constexpr std::array<std::string_view, 5> kDistalLinks = {"c", "t", "s", "r", "q"};

/// "Right_Hand_" or "Left_Hand_".
std::string Prefix(Side side);
/// Options that order the motors as the driver channels and name the five fingertips
/// (default mesh-tip points).
HandModelOptions ModelOptions(Side side);
/// hand/data/s5fh/s5fh.urdf or s5fh_left.urdf under `data_dir` (the folder holding the URDFs).
std::string UrdfPath(const std::string& data_dir, Side side);
/// The S5FH model with ModelOptions(side).
HandModel Load(const std::string& data_dir, Side side = Side::kRight);

}  // namespace pliant::hand::s5fh
