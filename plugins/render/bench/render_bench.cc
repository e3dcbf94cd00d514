// Cost of the three render passes on the reference beam scene (1200 surface triangles plus
// table, link, markers, arrow and cloud), on llvmpipe with this machine's cores.
#include <benchmark/benchmark.h>

#include "../test/render_test_scenes.h"
#include "pliant/render/renderer.h"

namespace pliant::render {
namespace {

Camera BenchCamera(int width, int height) {
  return Camera::LookAt(Intrinsics::FromVerticalFov(width, height, 45.0 * M_PI / 180.0),
                        Eigen::Vector3d(0.36, -0.30, 0.20), Eigen::Vector3d(0.1, 0.0, 0.05));
}

void BM_RenderColor(benchmark::State& state) {
  Renderer renderer;
  const Scene scene = testing::MakeReferenceScene(0.02);
  const Camera camera = BenchCamera(int(state.range(0)), int(state.range(0)) * 3 / 4);
  for (auto _ : state) benchmark::DoNotOptimize(renderer.RenderColor(scene, camera));
}
BENCHMARK(BM_RenderColor)->Arg(320)->Arg(640)->Unit(benchmark::kMillisecond);

void BM_RenderDepth(benchmark::State& state) {
  Renderer renderer;
  const Scene scene = testing::MakeReferenceScene(0.02);
  const Camera camera = BenchCamera(int(state.range(0)), int(state.range(0)) * 3 / 4);
  for (auto _ : state) benchmark::DoNotOptimize(renderer.RenderDepth(scene, camera));
}
BENCHMARK(BM_RenderDepth)->Arg(640)->Unit(benchmark::kMillisecond);

void BM_RenderVisibility(benchmark::State& state) {
  Renderer renderer;
  const Scene scene = testing::MakeReferenceScene(0.02);
  const Camera camera = BenchCamera(640, 480);
  for (auto _ : state) benchmark::DoNotOptimize(renderer.RenderVisibility(scene, camera, 0));
}
BENCHMARK(BM_RenderVisibility)->Unit(benchmark::kMillisecond);

// Moving the surface (normals recomputed) as a simulation does between snapshots.
void BM_DeformSurface(benchmark::State& state) {
  Scene scene = testing::MakeReferenceScene(0.02);
  TriangleSurface& surface = scene.surfaces[0];
  Vertices v = surface.vertices();
  for (auto _ : state) {
    v(0, 2) += 1e-9;
    surface.SetVertices(v);
  }
}
BENCHMARK(BM_DeformSurface);

}  // namespace
}  // namespace pliant::render

BENCHMARK_MAIN();
