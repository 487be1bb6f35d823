// libFuzzer target: key scripts through the key-script parser.
#include <sculpt/key_script.h>
#include <sculpt/errors.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const sculpt::KeyScript script =
        sculpt::parse_key_script(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.keys");
    // What the parser promises: finite times >= 0 that never decrease, known keys.
    double previous = 0.0;
    for (const sculpt::KeyEvent& e : script.events) {
      if (!std::isfinite(e.time) || e.time < previous || e.key >= sculpt::Key::kCount) std::abort();
      previous = e.time;
    }
    if (script.end && (!std::isfinite(*script.end) || *script.end < previous)) std::abort();
  } catch (const sculpt::InputError&) {
  }
  return 0;
}
