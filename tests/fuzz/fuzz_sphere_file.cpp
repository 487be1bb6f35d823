// libFuzzer target: sphere lists ("x y z r" lines) through the sphere-file parser.
#include <sculpt/errors.h>
#include <sculpt/sphere_file.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const sculpt::SphereSet set =
        sculpt::parse_sphere_text(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.txt");
    // What the parser promises: finite centres, finite radii >= 0, one radius per centre.
    if (set.centers.size() != set.radii.size()) std::abort();
    for (std::size_t i = 0; i < set.radii.size(); ++i) {
      if (!set.centers[i].allFinite() || !std::isfinite(set.radii[i]) || set.radii[i] < 0.0) std::abort();
    }
  } catch (const sculpt::InputError&) {
  }
  return 0;
}
