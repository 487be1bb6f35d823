// The files a session writes of its own (session_outputs.cpp): the --frames
// film, P's shots, E's exports, K's saves, the key record, and at the end
// --state-out and the run's --export/--save. Internal to the session library.
//
// Each is written from the world it is handed (the live world on the
// simulation thread, or the snapshot the window drew), never from shared
// state, so the caller decides which thread writes. A failed shot, export or
// save is said on stderr and the session goes on; a failed frame or end
// output throws InputError and the session ends with status 1.
#pragma once

#include "session.h"

#include <sculpt/draw_scene.h>
#include <sculpt/frame_recorder.h>
#include <sculpt/image.h>
#include <sculpt/key_script.h>
#include <sculpt/surface_binding.h>
#include <sculpt/world.h>

#include <cstdint>
#include <memory>
#include <vector>

namespace sculpt {

class SessionOutputs {
 public:
  /// Borrows `options`, which must outlive the outputs.
  explicit SessionOutputs(const SessionOptions& options) : m_options(options) {}

  /// --frames: makes the recorder (throws InputError, RenderError); frames
  /// then come every --every steps from `world`'s step count now, by
  /// default about 30 a simulated second of steps of `time_step` s. Nothing
  /// without --frames.
  void start_frames(const World& world, double time_step);
  /// True when --frames wants a frame of `world` at its step count.
  bool frame_due(const World& world) const;
  /// Renders `world` as the next frame; throws InputError when an earlier frame could not be written.
  void record_frame(const World& world, const OverlayInfo& info);

  /// P: writes `image` as the next PREFIX-NNN.png of --shots; `time` is the simulated time shown, s.
  void save_shot(const Image& image, double time);
  /// True for the keys that write a file of the world: E and K going down.
  static bool writes_file(const KeyEvent& event);
  /// E or K (writes_file): the surface of `world` as the next export, or its
  /// whole state, stepped at `time_step` s, as the next save.
  void write_file(const KeyEvent& event, const World& world, double time_step);

  /// --record: the key events `log` and `world`'s end time as a key script;
  /// false when it could not be written (said on stderr).
  bool write_key_record(const std::vector<KeyEvent>& log, const World& world) const;
  /// At the end: the last frames on disk, --state-out, and the run's own end
  /// outputs (SessionOptions::at_end) of the final `world`; throws InputError.
  void finish(const World& world, double time_step);

 private:
  void export_now(const World& world);
  void save_now(const World& world, double time_step);

  const SessionOptions& m_options;
  std::unique_ptr<FrameRecorder> m_recorder;  // --frames, or null
  long long m_frame_every = 1;                // steps between frames
  std::uint64_t m_first_step = 0;             // the step count of frame 0
  SurfaceDeformer m_frame_deformer;           // the surfaces of imported meshes, in frames
  int m_shots = 0, m_exports = 0, m_saves = 0;  // the next file numbers
};

}  // namespace sculpt
