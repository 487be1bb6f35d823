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
    : m_options(options),
      m_renderer(width_after_directory(options), options.height) {
  m_writer = std::thread([this] { writer_loop(); });
}

FrameRecorder::~FrameRecorder() {
  {
    std::unique_lock<std::mutex> lock(m_mutex);
    m_stop = true;
  }
  m_cv.notify_all();
  if (m_writer.joinable()) m_writer.join();
}

std::string FrameRecorder::frame_path(long long n) const {
  char name[32];
  std::snprintf(name, sizeof name, "frame_%06lld.png", n);
  return (std::filesystem::path(m_options.directory) / name).string();
}

void FrameRecorder::writer_loop() {
  std::unique_lock<std::mutex> lock(m_mutex);
  for (;;) {
    m_cv.wait(lock, [this] { return m_has_pending || m_stop; });
    if (!m_has_pending) return;
    const std::string path = m_pending_path;
    lock.unlock();
    std::string error;
    try {
      write_png(path, m_pending, m_options.compression);
    } catch (const std::exception& e) {
      error = e.what();
    }
    lock.lock();
    if (!error.empty() && m_error.empty()) m_error = error;
    m_has_pending = false;
    m_cv.notify_all();
  }
}

void FrameRecorder::record(const World& world, OverlayInfo info) {
  info.frame = m_frames;
  const bool first = m_frames == 0;
  m_builder.build(world, m_options.scene, &info, m_scene, /*keep_ground=*/!first);
  if (first) {
    m_camera = fit_camera(m_scene.bounds, static_cast<double>(m_options.width) / m_options.height);
  }
  const Image& image = m_renderer.render(m_scene, m_camera);
  std::unique_lock<std::mutex> lock(m_mutex);
  m_cv.wait(lock, [this] { return !m_has_pending; });
  if (!m_error.empty()) throw InputError(m_error);
  m_pending = image;  // copy: the renderer's buffer is reused by the next frame
  m_pending_path = frame_path(m_frames);
  m_has_pending = true;
  ++m_frames;
  lock.unlock();
  m_cv.notify_all();
}

void FrameRecorder::finish() {
  std::unique_lock<std::mutex> lock(m_mutex);
  m_cv.wait(lock, [this] { return !m_has_pending; });
  if (!m_error.empty()) throw InputError(m_error);
}

}  // namespace sculpt
