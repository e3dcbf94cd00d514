// Colour legend: a vertical colour bar with the range's min, middle and max values (printf
// "%.3g") and an optional title above it, painted over a rendered image (CPU, deterministic).
// Text uses a built-in 5x7 pixel font: letters, digits, space and ( ) | / % : = , _ ^ . - +;
// other characters are left blank.
#pragma once

#include <string>

#include "pliant/render/colormap.h"
#include "pliant/render/image.h"

namespace pliant::render {

struct LegendOptions {
  double bar_height_fraction = 0.6;   ///< bar height / image height
  double bar_width_fraction = 0.035;  ///< bar width / image width (at least 6 pixels)
  int margin_px = 8;                  ///< gap to the image's right edge
};

/// Paints the legend of `map` over [min, max] at the right side of `image` (3 or 4 channels).
/// Labels are black or white, whichever contrasts with the pixel under the top label.
void DrawLegend(Image8& image, ColorMap map, double min, double max,
                const LegendOptions& options = {}, const std::string& title = "");

}  // namespace pliant::render
