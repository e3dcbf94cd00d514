// Images produced by the renderer. Row-major, row 0 is the top of the picture (image v = 0),
// column 0 the left (u = 0), matching the pixel convention of camera.h.
#pragma once

#include <cstdint>
#include <vector>

#include "pliant/core/error.h"

namespace pliant::render {

/// 8-bit image with 1 (grey), 3 (RGB) or 4 (RGBA) interleaved channels.
/// `pixels` has width * height * channels bytes; pixel (i, j) channel c is at
/// pixels[(j * width + i) * channels + c].
struct Image8 {
  int width = 0;
  int height = 0;
  int channels = 3;
  std::vector<std::uint8_t> pixels;

  Image8() = default;
  /// Allocates and fills every byte with `fill`. Throws core::InputError for a size < 1 or
  /// channels not in {1, 3, 4}.
  Image8(int width, int height, int channels, std::uint8_t fill = 0);

  std::uint8_t* at(int i, int j) { return &pixels[(std::size_t(j) * width + i) * channels]; }
  const std::uint8_t* at(int i, int j) const {
    return &pixels[(std::size_t(j) * width + i) * channels];
  }
};

/// Depth image: `metres[j * width + i]` is the camera-frame z (metres along the optical axis,
/// not the distance along the ray) of the surface seen at pixel (i, j), or 0 where no surface
/// was drawn.
struct DepthImage {
  int width = 0;
  int height = 0;
  std::vector<float> metres;

  DepthImage() = default;
  DepthImage(int width, int height, float fill = 0.0f);

  float& at(int i, int j) { return metres[std::size_t(j) * width + i]; }
  float at(int i, int j) const { return metres[std::size_t(j) * width + i]; }
};

}  // namespace pliant::render
