// Off-screen renderer on OSMesa (Mesa's software OpenGL: no display, no GPU needed).
//
// One Renderer owns one OSMesa OpenGL 3.3 core context, created in the constructor and reused
// for every render; framebuffers are reallocated only when the image size changes. A Renderer
// is not thread-safe; use one per thread.
//
// Colour: RGB 8-bit, fixed lighting in the camera frame (a key light from the upper left and a
// fill light from the right, both slightly behind the camera, plus ambient and a little
// specular; two-sided, so open surfaces look the same from both sides); 4x multisampling by
// default. Point clouds are unlit squares. Surfaces with a scalar field are coloured per pixel
// through their colour map; the legend of the first surface whose field has show_legend is
// painted at the right. No randomness: the same scene gives the same pixels on the same Mesa.
//
// Depth: each pixel's camera-frame z (metres) of the nearest surface whose interior covers the
// pixel centre, 0 where nothing was drawn. It is not read back from the depth buffer: the
// fragment shader writes the perspective-correct interpolated eye-space z into a float32
// target, so it is exact up to float rounding (about 1e-7 relative) and independent of near
// and far. No multisampling (a pixel is one sample at its centre, as a depth camera would
// report one value).
//
// Visibility: an ID render of one surface of the scene, with every other drawable of the scene
// as an occluder.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pliant/render/camera.h"
#include "pliant/render/image.h"
#include "pliant/render/scene.h"

namespace pliant::render {

/// OSMesa or OpenGL failed (no context, out of memory, unsupported format).
class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RendererOptions {
  int msaa_samples = 4;  ///< colour pass samples per pixel, 1 = off (clamped to what Mesa offers)
};

struct VisibilityOptions {
  /// A vertex counts as visible when, at the pixel nearest its projection, nothing is nearer
  /// than its own depth minus this tolerance (metres)...
  double depth_tolerance = 1e-3;
  /// ...or when one of its incident triangles covers a pixel within this many pixels of it.
  int neighbourhood_px = 1;
};

/// Which parts of one surface the camera sees.
struct Visibility {
  /// #F: the triangle covers at least one pixel centre and is the nearest surface there.
  std::vector<bool> triangles;
  /// #F: how many pixels show the triangle.
  std::vector<int> triangle_pixels;
  /// #V: see VisibilityOptions. A vertex outside the image or outside [near, far] is not.
  std::vector<bool> vertices;
  /// width * height, row-major: index of the triangle seen at each pixel, -1 for none.
  std::vector<std::int32_t> triangle_at_pixel;
  /// The depth image of the same render (all drawables), metres.
  DepthImage depth;
};

class Renderer {
 public:
  /// Creates the OSMesa context; throws RenderError with OSMesa's/OpenGL's reason if it fails.
  explicit Renderer(RendererOptions options = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// RGB image of camera.width() x camera.height(). Throws core::InputError for invalid
  /// drawables (sizes that do not match, bad radii, ...), naming the drawable.
  Image8 RenderColor(const Scene& scene, const Camera& camera);

  /// Depth image (see above).
  DepthImage RenderDepth(const Scene& scene, const Camera& camera);

  /// Visibility of scene.surfaces[surface_index] (throws core::InputError if out of range).
  Visibility RenderVisibility(const Scene& scene, const Camera& camera, std::size_t surface_index,
                              const VisibilityOptions& options = {});
  /// The same into `out`, reusing its buffers and the renderer's read-back scratch (no
  /// allocation once the sizes are reached): for renders in a loop.
  void RenderVisibility(const Scene& scene, const Camera& camera, std::size_t surface_index,
                        const VisibilityOptions& options, Visibility* out);

  /// GL_RENDERER and GL_VERSION of the context, e.g. "llvmpipe (LLVM 15.0.6, 256 bits), 4.5
  /// (Core Profile) Mesa 22.3.6"; worth logging beside reference images.
  std::string gl_description() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pliant::render
