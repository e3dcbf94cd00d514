#include "pliant/render/image.h"

namespace pliant::render {

Image8::Image8(int width, int height, int channels, std::uint8_t fill)
    : width(width), height(height), channels(channels) {
  PLIANT_CHECK_INPUT(width >= 1 && height >= 1, core::SourceLocation{}, "Image8: size ", width, "x",
                     height, " must be at least 1x1");
  PLIANT_CHECK_INPUT(channels == 1 || channels == 3 || channels == 4, core::SourceLocation{},
                     "Image8: channels = ", channels, " must be 1, 3 or 4");
  pixels.assign(std::size_t(width) * height * channels, fill);
}

DepthImage::DepthImage(int width, int height, float fill) : width(width), height(height) {
  PLIANT_CHECK_INPUT(width >= 1 && height >= 1, core::SourceLocation{}, "DepthImage: size ", width,
                     "x", height, " must be at least 1x1");
  metres.assign(std::size_t(width) * height, fill);
}

}  // namespace pliant::render
