// Colour maps for scalar fields on surfaces, and the range they are stretched over.
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>

#include "pliant/core/error.h"

namespace pliant::render {

/// RGB in [0, 1], written to the image as is (no gamma conversion).
using Color = Eigen::Vector3f;

enum class ColorMap {
  kViridis,  ///< matplotlib's viridis, piecewise linear through 9 samples (t = 0, 1/8, ..., 1)
  kJet,      ///< MATLAB jet: r, g, b = clamp(1.5 - |4t - 3|), clamp(1.5 - |4t - 2|), ...
  kGray,     ///< black to white
};

/// Parses "viridis", "jet", "gray"; throws core::InputError at `where` listing the choices.
ColorMap ParseColorMap(std::string_view name, const core::SourceLocation& where = {});
std::string_view ColorMapName(ColorMap map);

/// Colour at t in [0, 1] (clamped; NaN maps to t = 0).
Color EvaluateColorMap(ColorMap map, double t);

/// The value range a colour map is stretched over: fixed [min, max], or automatic (the
/// minimum and maximum of the field at render time; a constant field maps to the middle).
struct ScalarRange {
  bool automatic = true;
  double min = 0.0;
  double max = 1.0;

  static ScalarRange Auto() { return {}; }
  /// Throws core::InputError unless min < max, both finite.
  static ScalarRange Fixed(double min, double max);
};

}  // namespace pliant::render
