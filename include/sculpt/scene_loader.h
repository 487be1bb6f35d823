// Scene files: TOML descriptions of a world (docs/scene-format.md).
//
// Loading is the edge where bad input is caught: every error names the file,
// the line and column, the key, and what was expected. The core may then
// assume valid data.
#pragma once

#include <sculpt/errors.h>
#include <sculpt/world.h>

#include <string>
#include <string_view>
#include <vector>

namespace sculpt {

struct Surface;
class WorkerPool;

/// Reads the scene file at `path`. Throws InputError.
World load_scene_file(const std::string& path);

/// Reads the scene file at `path`; the bound surfaces of its [[import]]
/// meshes are appended to `surfaces`. The imports are filled over `pool`
/// (borrowed; null: on the calling thread), with the same result whatever
/// its size. Throws InputError.
World load_scene_file(const std::string& path, std::vector<Surface>& surfaces, WorkerPool* pool = nullptr);

/// Reads a scene from `text`; `source` names it in messages. Throws InputError.
World load_scene_text(std::string_view text, const std::string& source);

/// The embedded default scene (also assets/scenes/default.toml): a bar fixed
/// at one end to a wall.
std::string_view default_scene_text();

/// Loads the embedded default scene.
World load_default_scene();

}  // namespace sculpt
