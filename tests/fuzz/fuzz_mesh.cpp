// libFuzzer target: the mesh front end. The input is written to a file whose
// extension the first byte picks (obj, stl, ply, off, gltf), then imported
// (assimp in its bounded child process), welded, placed and filled into a
// small world, as `sculpt run MESH` does. The child's own crashes are
// refusals by design (InputError); what is fuzzed is sculpt's side: the
// answer it reads back, the welding, the fill and the binding.
#include <sculpt/mesh_import.h>
#include <sculpt/errors.h>
#include <sculpt/world_check.h>

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const char* const kExtensions[] = {"obj", "stl", "ply", "off", "gltf"};
  const std::string path = "/tmp/sculpt-fuzz-mesh-" + std::to_string(::getpid()) + "." +
                           kExtensions[data[0] % (sizeof kExtensions / sizeof kExtensions[0])];
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return 0;
  std::fwrite(data + 1, 1, size - 1, f);
  std::fclose(f);
  try {
    sculpt::MeshMaterialOptions options;
    options.fill.target_objects = 200;
    options.placement.size = 0.1;
    sculpt::Surface surface;
    const sculpt::World world = sculpt::world_from_mesh(path, options, surface);
    sculpt::check_world_values(world, path);
  } catch (const sculpt::InputError&) {
  }
  std::remove(path.c_str());
  return 0;
}
