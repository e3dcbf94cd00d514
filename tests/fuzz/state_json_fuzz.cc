// Fuzzes the state-dump reader (`pliant render`, `pliant compare-state`): any bytes may be
// refused with core::InputError; nothing may crash, hang or leak, and comparing a dump it
// returns with itself finds no difference.
#include <cstdlib>

#include "fuzz_util.h"
#include "pliant/core/error.h"
#include "pliant/core/state_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::filesystem::path file = pliant::fuzz::ScratchDir("state") / "state.json";
  pliant::fuzz::WriteBytes(file, pliant::fuzz::AsText(data, size));
  try {
    const pliant::core::StateDump dump = pliant::core::ReadStateDump(file.string());
    const pliant::core::StateComparison c = pliant::core::CompareStates(dump, dump);
    if (!c.mismatches.empty()) std::abort();
  } catch (const pliant::core::InputError&) {
    // refused with a message: fine
  }
  return 0;
}
