// Frames of a run: render on the caller's thread, write on a writer thread.
#include <sculpt/frame_recorder.h>
#include <sculpt/png_file.h>
#include <sculpt/errors.h>

#include <cstdio>
#include <filesystem>
#include <system_error>

namespace sculpt {
namespace {

// Creates `dir` (and its parents) unless it exists; throws InputError.
void ensure_directory(const std::string& dir) {
  namespace fs = std::filesystem;
  if (dir.empty()) throw InputError("the frames directory is an empty path");
  std::error_code ec;
  const fs::file_status st = fs::status(dir, ec);
  if (fs::exists(st)) {
    if (!fs::is_directory(st)) {
      throw InputError("cannot write frames to '" + dir + "': it exists and is not a directory");
    }
    return;
  }
  if (!fs::create_directories(dir, ec) && ec) {
    throw IoError("cannot create the frames directory '" + dir + "': " + ec.message());
  }
}

// The directory is made before the renderer, so a bad path fails first.
int width_after_directory(const FrameRecorderOptions& options) {
  ensure_directory(options.directory);
  return options.width;
}

}  // namespace

FrameRecorder::FrameRecorder(const FrameRecorderOptions& options)
    : m_options(options), m_renderer(width_after_directory(options), options.height) {}

std::string FrameRecorder::frame_path(long long n) const {
  char name[32];
  std::snprintf(name, sizeof name, "frame_%06lld.png", n);
  return (std::filesystem::path(m_options.directory) / name).string();
}

void FrameRecorder::record(const World& world, OverlayInfo info) {
  info.frame = m_frames;
  const bool first = m_frames == 0;
  m_builder.build(world, m_options.scene, &info, m_scene, /*keep_ground=*/!first);
  if (first) {
    m_camera = fit_camera(m_scene.bounds, static_cast<double>(m_options.width) / m_options.height);
  }
  const Image& image = m_renderer.render(m_scene, m_camera);
  if (const std::string error = m_writer.wait(); !error.empty()) throw IoError(error);
  m_pending = image;  // copy: the renderer's buffer is reused by the next frame
  const std::string path = frame_path(m_frames++);
  m_writer.post([this, path] { write_png(path, m_pending, m_options.compression); });
}

void FrameRecorder::finish() {
  if (const std::string error = m_writer.wait(); !error.empty()) throw IoError(error);
}

}  // namespace sculpt
