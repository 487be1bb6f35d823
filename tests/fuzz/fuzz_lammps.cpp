// libFuzzer target: the result files of a LAMMPS run (`sculpt import-lammps`)
// read back into a small exported world. The input is the folder's files
// separated by NUL bytes: final.sculpt, then bonds.sculpt, then in.sculpt (a
// file left out is absent). The world is a 3 x 2 x 2 block with a clamped
// face (12 objects, its lattice connections); the seeds are an export of it
// run in LAMMPS. What imports must be a world `run --load` takes (the values
// in range, the clock finite) and it steps. Any InputError is a correct
// refusal; a crash, a sanitizer report, a hang or another exception is a finding.
#include <sculpt/errors.h>
#include <sculpt/lammps_import.h>
#include <sculpt/scene_loader.h>
#include <sculpt/stepper.h>
#include <sculpt/world_check.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <algorithm>
#include <cstdlib>
#include <map>
#include <optional>
#include <string>
#include <string_view>

namespace {

constexpr const char* kScene = R"(
[world]
dt = 1e-4
duration = 0.001
gravity = [0, 0, -9.81]

[[material]]
name = "clay"
stiffness = 2000.0
tolerance = 0.05

[[block]]
material = "clay"
counts = [3, 2, 2]
spacing = 0.01
radius = 0.0055
fixed_faces = ["-x"]
)";

const sculpt::World& source_world() {
  static const sculpt::World world = sculpt::load_scene_text(kScene, "fuzz_lammps scene");
  return world;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  std::map<std::string, std::string> files;
  const char* const names[] = {"run/final.sculpt", "run/bonds.sculpt", "run/in.sculpt"};
  std::size_t from = 0;
  for (const char* name : names) {
    if (from > input.size()) break;
    const std::size_t end = std::min(input.find('\0', from), input.size());
    files[name] = std::string(input.substr(from, end - from));
    from = end + 1;
  }
  const sculpt::LammpsFileReader read = [&](const std::string& path, const char* what, std::size_t max_bytes,
                                             bool optional) -> std::optional<std::string> {
    const auto it = files.find(path);
    if (it == files.end()) {
      if (optional) return std::nullopt;
      throw sculpt::IoError(std::string("cannot open ") + what + " '" + path + "': No such file or directory");
    }
    if (it->second.size() > max_bytes) throw sculpt::InputError(path + ": too large");
    return it->second;
  };
  sculpt::World world = source_world();
  try {
    const sculpt::LammpsImport r = sculpt::import_lammps(world, "run", read);
    // What was imported is a world a state file holds and `run --load` steps.
    sculpt::check_world_values(world, "imported");
    if (!(std::isfinite(world.time) && world.time >= 0.0)) std::abort();
    if (r.bonds_kept + r.bonds_broken != source_world().connections.size()) std::abort();
    if (world.connections.size() != r.bonds_kept) std::abort();
    sculpt::Stepper stepper(1);
    stepper.step(world);
  } catch (const sculpt::InputError&) {
  }
  return 0;
}
