// Off-screen rendering with OSMesa: a DrawScene seen by a Camera, drawn into
// an RGBA image in memory (row 0 at the top), ready for write_png.
//
// Only src/render/ sees GL and OSMesa; this header does not include them.
// A Renderer owns one core-profile OpenGL 3.3+ context (llvmpipe here) and
// must be used from one thread at a time.
#pragma once

#include <sculpt/camera.h>
#include <sculpt/draw_scene.h>
#include <sculpt/errors.h>
#include <sculpt/image.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace sculpt {

/// Largest width or height of an image, pixels.
inline constexpr int kMaxImageSize = 8192;

/// Parses "WxH" (1..kMaxImageSize each). Returns an empty string and sets
/// width and height, or returns what is wrong.
std::string parse_image_size(const std::string& text, int& width, int& height);

/// How long one pass of a frame took (Renderer::set_pass_timing).
struct RenderPassTime {
  const char* pass;   ///< "prepare", "blob shadows", "tool map", "scene", "edge filter", ...
  double ms;          ///< wall milliseconds, the pass's GL work finished
};

/// The passes' times over many frames, by pass name in the order first seen
/// (`render --pass-times`, the window's SCULPT_PASS_TIMES).
class PassTimeTable {
 public:
  /// Adds one frame's passes.
  void add(const std::vector<RenderPassTime>& frame);
  /// Prints each pass as "NAME MEDIAN_MS (FRAMES)", `first` before the first
  /// and `between` before each other (no newline).
  void print(std::FILE* out, const char* first, const char* between) const;

 private:
  std::vector<std::string> m_names;
  std::vector<std::vector<double>> m_ms;
};

/// An OSMesa context and the GL programs that draw a DrawScene.
///
/// What does not change from one frame to the next is not done again
/// (docs/rendering.md, "What is kept between frames"): meshes with the same
/// DrawMesh::version keep their vertex buffer, the blob shadows and the
/// tools' shadow map are kept while what casts them stays put, and a scene
/// drawn again with the same camera reuses its picture (only the overlay is
/// drawn anew). The image is the same, pixel for pixel, as a fresh
/// Renderer's (render_test).
class Renderer {
 public:
  /// Makes the context for width x height images (1..kMaxImageSize). Throws
  /// NoContextError when no OSMesa core-profile 3.3+ context can be made, and
  /// RenderError when a shader does not build.
  Renderer(int width, int height);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Changes the image size (1..kMaxImageSize each); throws RenderError.
  void resize(int width, int height);
  /// Image width, pixels.
  int width() const;
  /// Image height, pixels.
  int height() const;
  /// Draws `scene` through `camera` and returns the image (valid until the next call).
  const Image& render(const DrawScene& scene, const Camera& camera);
  /// With `on`, each frame finishes the GL work after every pass and times
  /// it (pass_times); slower, for measuring only.
  void set_pass_timing(bool on);
  /// The passes of the last frame and their times (empty unless timing is on).
  const std::vector<RenderPassTime>& pass_times() const;
  /// "GL_RENDERER, GL_VERSION" of the context, e.g. "llvmpipe (LLVM 15...), 4.5 (Core Profile) Mesa 22.3.6".
  std::string description() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

}  // namespace sculpt
