// libFuzzer target: scene text (TOML) through the scene loader, then the
// whole-world check and one step of what loaded, as `sculpt run` would.
// Any InputError is a correct refusal; a crash, a sanitizer report, a hang
// or another exception is a finding.
#include <sculpt/errors.h>
#include <sculpt/scene_loader.h>
#include <sculpt/stepper.h>
#include <sculpt/world_check.h>

#include <cstddef>
#include <cstdint>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    sculpt::World world = sculpt::load_scene_text(text, "fuzz.toml");
    sculpt::check_world_values(world, "fuzz.toml");
    if (world.objects.size() <= 500 && world.connections.size() <= 5000) {
      sculpt::Stepper stepper(1);
      stepper.step(world);
    }
  } catch (const sculpt::InputError&) {
  }
  return 0;
}
