#include "pliant/render/colormap.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace pliant::render {
namespace {

// matplotlib viridis at t = k / 8, k = 0..8.
constexpr std::array<std::array<float, 3>, 9> kViridisSamples = {{
    {0.267004f, 0.004874f, 0.329415f},
    {0.282623f, 0.140926f, 0.457517f},
    {0.229739f, 0.322361f, 0.545706f},
    {0.172719f, 0.448791f, 0.557885f},
    {0.127568f, 0.566949f, 0.550556f},
    {0.157851f, 0.683765f, 0.501686f},
    {0.369214f, 0.788888f, 0.382914f},
    {0.678489f, 0.863742f, 0.189503f},
    {0.993248f, 0.906157f, 0.143936f},
}};

float Clamp01(double x) { return float(std::clamp(x, 0.0, 1.0)); }

}  // namespace

ColorMap ParseColorMap(std::string_view name, const core::SourceLocation& where) {
  if (name == "viridis") return ColorMap::kViridis;
  if (name == "jet") return ColorMap::kJet;
  if (name == "gray") return ColorMap::kGray;
  throw core::InputError(
      where, core::StrCat("unknown colour map '", name, "' (choices: viridis, jet, gray)"));
}

std::string_view ColorMapName(ColorMap map) {
  switch (map) {
    case ColorMap::kViridis:
      return "viridis";
    case ColorMap::kJet:
      return "jet";
    case ColorMap::kGray:
      return "gray";
  }
  return "?";
}

Color EvaluateColorMap(ColorMap map, double t) {
  if (!(t >= 0.0)) t = 0.0;  // also catches NaN
  t = std::min(t, 1.0);
  switch (map) {
    case ColorMap::kViridis: {
      const double x = t * (kViridisSamples.size() - 1);
      const int k = std::min(int(x), int(kViridisSamples.size()) - 2);
      const float a = float(x - k);
      const auto& p = kViridisSamples[k];
      const auto& q = kViridisSamples[k + 1];
      return {p[0] + a * (q[0] - p[0]), p[1] + a * (q[1] - p[1]), p[2] + a * (q[2] - p[2])};
    }
    case ColorMap::kJet:
      return {Clamp01(1.5 - std::abs(4 * t - 3)), Clamp01(1.5 - std::abs(4 * t - 2)),
              Clamp01(1.5 - std::abs(4 * t - 1))};
    case ColorMap::kGray:
      return Color::Constant(float(t));
  }
  return Color::Zero();
}

ScalarRange ScalarRange::Fixed(double min, double max) {
  PLIANT_CHECK_INPUT(std::isfinite(min) && std::isfinite(max) && min < max, core::SourceLocation{},
                     "ScalarRange: min = ", min, ", max = ", max, " must be finite with min < max");
  return ScalarRange{false, min, max};
}

}  // namespace pliant::render
