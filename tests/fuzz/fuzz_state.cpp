// libFuzzer target: state files through the state parser. A first byte 'S'
// (as in SCULPTST) passes the input as a whole file, header and checksum
// included; otherwise the input is the payload, and the header and the
// payload's checksum (FNV-1a, docs/state-format.md) are made here, so the
// mutations get past the checksum and reach the sections behind it. The
// parser is the one every build runs: no check is switched off for fuzzing.
#include <sculpt/errors.h>
#include <sculpt/hash.h>
#include <sculpt/state_file.h>
#include <sculpt/stepper.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string file;
  if (size > 0 && data[0] == 'S') {
    file.assign(reinterpret_cast<const char*>(data), size);
  } else {
    const std::uint32_t version = sculpt::kStateFormatVersion, flags = 0;
    const std::uint64_t payload = size, checksum = sculpt::fnv1a(data, size);
    file.append("SCULPTST", 8);
    file.append(reinterpret_cast<const char*>(&version), 4);
    file.append(reinterpret_cast<const char*>(&flags), 4);
    file.append(reinterpret_cast<const char*>(&payload), 8);
    file.append(reinterpret_cast<const char*>(data), size);
    file.append(reinterpret_cast<const char*>(&checksum), 8);
  }
  try {
    sculpt::SimulationState state = sculpt::parse_state(file, "fuzz.state");
    // What loaded is valid: it steps (a small one).
    if (state.world.objects.size() <= 500 && state.world.connections.size() <= 5000) {
      if (state.world.settings.dt == 0.0 && state.time_step > 0.0) state.world.settings.dt = state.time_step;
      sculpt::Stepper stepper(1);
      stepper.step(state.world);
    }
  } catch (const sculpt::InputError&) {
  }
  return 0;
}
