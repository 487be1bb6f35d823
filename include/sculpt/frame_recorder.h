// Numbered PNG frames of a running simulation (`sculpt run --frames DIR`).
//
// The camera and the ground are fitted to the world once, at the first
// frame, and stay put, so a film does not jump about. A frame is rendered on
// the calling thread (the GL context's) and written to disk by a writer
// thread, so the PNG encoding of one frame overlaps the steps to the next.
#pragma once

#include <sculpt/camera.h>
#include <sculpt/draw_scene.h>
#include <sculpt/image.h>
#include <sculpt/renderer.h>
#include <sculpt/world.h>

#include <sculpt/writer_thread.h>

#include <memory>
#include <string>
#include <vector>

namespace sculpt {

/// What to record.
struct FrameRecorderOptions {
  std::string directory;        ///< created when missing (with its parents)
  int width = 1280;             ///< pixels, 1..kMaxImageSize
  int height = 720;             ///< pixels, 1..kMaxImageSize
  SceneOptions scene;           ///< what is drawn
  int compression = 1;          ///< zlib level of the PNG files, 0..9
};

/// Writes frame_000000.png, frame_000001.png, ... into a directory.
class FrameRecorder {
 public:
  /// Creates the directory (throws InputError naming it when it cannot be
  /// made or is not a directory) and the renderer (throws RenderError).
  explicit FrameRecorder(const FrameRecorderOptions& options);
  FrameRecorder(const FrameRecorder&) = delete;
  FrameRecorder& operator=(const FrameRecorder&) = delete;

  /// Renders `world` as the next frame and queues it for writing; throws
  /// InputError when an earlier frame could not be written.
  void record(const World& world, OverlayInfo info);
  /// Waits until every queued frame is on disk; throws InputError on a write failure.
  void finish();
  /// Meshes drawn in every following frame (the deformed surfaces; draw_surface.h).
  void set_meshes(std::vector<DrawMesh> meshes) { m_scene.meshes = std::move(meshes); }
  /// Frames recorded so far.
  long long frames() const { return m_frames; }
  /// Path of frame number n in the directory.
  std::string frame_path(long long n) const;
  /// The camera in use (fitted at the first frame).
  const Camera& camera() const { return m_camera; }

 private:
  FrameRecorderOptions m_options;
  Renderer m_renderer;
  SceneBuilder m_builder;
  DrawScene m_scene;
  Camera m_camera;
  long long m_frames = 0;
  Image m_pending;         // the frame being written; the writer's until m_writer.wait()
  WriterThread m_writer;   // last: it stops (finishing its job) before the buffers go
};

}  // namespace sculpt
