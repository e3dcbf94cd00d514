// Fuzzes the hand model's URDF reader (the project's pre-pass, then urdfdom, then the model's
// own checks): any text may be refused with core::InputError; nothing may crash, hang or leak.
// Mesh paths resolve inside an empty scratch folder, so a URDF naming meshes is refused.
#include "fuzz_util.h"
#include "pliant/core/error.h"
#include "pliant/hand/hand_model.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string dir = pliant::fuzz::ScratchDir("urdf").string();
  pliant::hand::HandModelOptions options;
  options.mesh_directory = dir;
  try {
    const auto model = pliant::hand::HandModel::FromUrdfString(
        std::string(pliant::fuzz::AsText(data, size)), "fuzz.urdf", options);
    (void)model.num_joints();
  } catch (const pliant::core::InputError&) {
    // refused with a message: fine
  }
  return 0;
}
