// `pliant render STATE --scene SCENE.xml`: draws a dumped state (one frame of a --dump-state
// file) through the scene's camera and visual models, without stepping.
#include <cstdio>

#include "commands.h"
#include "pliant/core/plugin.h"
#include "pliant/core/scene.h"
#include "pliant/core/snapshot.h"
#include "pliant/core/state_io.h"

namespace pliant::app {

using core::SourceLocation;

int Render(const RenderOptions& o) {
  const core::StateDump dump = core::ReadStateDump(o.state);
  PLIANT_CHECK_INPUT(!dump.frames.empty(), SourceLocation{o.state}, "the dump has no frames");
  const core::StateFrame* frame = &dump.frames.back();
  if (o.step >= 0) {
    frame = nullptr;
    for (const auto& f : dump.frames)
      if (f.step == o.step) frame = &f;
    PLIANT_CHECK_INPUT(frame != nullptr, SourceLocation{o.state}, "no frame for step ", o.step);
  }
  core::SnapshotOptions options;
  options.camera = o.camera;
  if (!o.size.empty()) ParseSize(o.size, &options);
  core::LoadPlugin("render", {"pliant render"});
  auto writer = core::CreateSnapshotWriter();
  PLIANT_CHECK_INPUT(writer != nullptr, SourceLocation{"pliant render"},
                     "the render plugin did not register a snapshot writer");

  auto scene = core::Scene::LoadFile(o.scene);
  scene->Init();
  for (const auto& [path, points] : frame->states) {
    auto* container = scene->Find<core::StateContainer>(path);
    PLIANT_CHECK_INPUT(container != nullptr, SourceLocation{o.state}, "state '", path,
                       "' (step ", frame->step, ") is not a state container of ", o.scene);
    const std::size_t expected = container->CurrentPositions().size();
    PLIANT_CHECK_INPUT(points.size() == expected, SourceLocation{o.state}, "state '", path,
                       "' has ", points.size(), " points, the scene's has ", expected);
    PLIANT_CHECK_INPUT(container->SetCurrentPositions(points), SourceLocation{o.state},
                       "state '", path, "' cannot take positions from a dump");
  }
  writer->Write(*scene, o.output, options);
  std::printf("%s: step %lld of %s drawn to %s\n", o.scene.c_str(),
              static_cast<long long>(frame->step), o.state.c_str(), o.output.c_str());
  scene->Cleanup();
  return kExitOk;
}

}  // namespace pliant::app
