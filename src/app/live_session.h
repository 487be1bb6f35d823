// The session that run_session (session.h) runs, internal to the session
// library: the simulation thread, which applies keys and commands between
// steps, and the run's start and end (session.cpp); the window and render
// threads (session_window.cpp). What it writes is SessionOutputs'
// (session_outputs.h).
#pragma once

#include "session.h"
#include "session_clock.h"
#include "session_core.h"
#include "session_outputs.h"
#include "session_trace.h"
#include "session_view.h"

#include <sculpt/image.h>
#include <sculpt/key_script.h>
#include <sculpt/worker_pool.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace sculpt {

class Window;

/// One run of a session: the core, the clock, the key script and log, the
/// snapshots handed to the view, and the session's outputs. The core's
/// stepper runs on SessionOptions::pool, or on a pool of the session's own.
class LiveSession {
 public:
  using Clock = std::chrono::steady_clock;

  LiveSession(World world, const SessionOptions& options)
      : m_options(options),
        m_own_pool(options.pool ? nullptr : std::make_unique<WorkerPool>(std::max(1, options.threads))),
        m_core(std::move(world), options.pool ? *options.pool : *m_own_pool, options.schedule),
        m_clock(options.ratio > 0 ? options.ratio : 1.0),
        m_outputs(m_options) {
    m_start = Clock::now();
    m_recent_ratio.window = 0.3;
    if (m_options.script) m_script = *m_options.script;
    m_end = session_end_time(m_options, m_core.world());
  }

  int run();
  const World& world() const { return m_core.world(); }

 private:
  double wall() const { return std::chrono::duration<double>(Clock::now() - m_start).count(); }
  // Applies the script's due events and the window's; true when a key from the window was among them.
  bool boundary();
  void deliver(KeyEvent e);
  bool step_once();
  void sim_loop();
  // Hands the world over to the render thread; `urgent`: it carries a key's effect (drawn at once).
  void publish(bool urgent = false);
  void pace_tools(double now);
  void fill(SessionFrame& f);
  void window_loop(Window& window);
  void render_loop(View& view);
  // A view drawn as the options ask; `async`: the skin on a thread of its own (the window).
  void set_up(View& view, bool async) const;
  // The session stops at the next boundary with status 1 and "error: `what`".
  void fail(const std::string& what);
  // --frames: a frame of the world now, rendered on the simulation thread.
  void record_frame();
  // --log, --vtk and T (SessionOptions::observer), always on the simulation thread.
  bool observe_start();
  void vtk_frame_now();
  // The end: the observer's last rows, the key record, the summary, the end outputs.
  int finish(int status);
  void print_summary() const;

  SessionOptions m_options;
  std::unique_ptr<WorkerPool> m_own_pool;  // when no pool was handed in
  SessionCore m_core;
  FrameClock m_clock;
  SessionOutputs m_outputs;
  KeyScript m_script;
  std::size_t m_next_event = 0;
  std::optional<double> m_end;
  Clock::time_point m_start;
  std::vector<KeyEvent> m_log;
  std::atomic<bool> m_quit{false};
  bool m_paused = false;
  int m_status = 0;
  std::string m_error;

  // Live events from the window to the simulation thread; `keyboard`: a key
  // pressed or released (not the mouse, the camera angles or the pacing).
  struct LiveInput {
    KeyEvent event;
    bool keyboard = false;
  };
  std::mutex m_in_mutex;
  std::vector<LiveInput> m_in;
  std::vector<LiveInput> m_in_taken;
  std::atomic<bool> m_has_in{false};
  bool m_in_keyboard = false;  // m_in holds a key (under m_in_mutex): wakes the simulation thread
  std::condition_variable m_in_wake;
  // The latency trace (SCULPT_TRACE): keyboard events sent by the window
  // thread, applied by the simulation thread, and stepped with.
  SessionTrace m_trace;
  std::uint64_t m_keys_sent = 0, m_keys_applied = 0, m_keys_stepped = 0;
  // View events from the simulation thread (stamped) to the window thread.
  std::vector<KeyEvent> m_view_out;
  // Snapshots: the simulation fills m_back, swaps it with m_middle under the
  // mutex; the window swaps m_middle with m_front. No copy under the lock.
  std::mutex m_frame_mutex;
  SessionFrame m_back, m_middle;
  bool m_fresh = false;
  bool m_urgent = false;  // m_middle carries a key's effect: the render thread draws it at once
  std::condition_variable m_frame_wake;
  RateMeter m_sim_rate, m_step_rate;
  std::uint64_t m_serial = 0;
  // Headless view (P in a headless session renders on the simulation thread).
  std::unique_ptr<View> m_headless_view;
  // Window statistics, written by the window thread, read after it ends.
  long long m_frames_drawn = 0;
  long long m_updates_shown = 0;
  double m_frame_seconds = 0.0;
  double m_window_start = 0.0, m_window_end = 0.0;
  std::vector<double> m_frame_times;
  // SCULPT_PASS_TIMES set: each phase and pass of the frames (View::last_phases), ms.
  bool m_pass_times = false;
  PassTimeTable m_phases;  // the frames' phases (SCULPT_PASS_TIMES)
  // The render thread's snapshot and view, and the image it hands the window.
  std::mutex m_view_mutex;
  SessionFrame m_front;
  bool m_have_frame = false;
  std::mutex m_present_mutex;
  Image m_present;
  bool m_present_fresh = false;
  std::condition_variable m_present_wake;
  // The camera's angles as last drawn or moved, so the window thread reads
  // them without waiting for a frame to be drawn (m_view_mutex).
  std::mutex m_angles_mutex;
  double m_azimuth = 0.0, m_elevation = 0.0;
  void note_camera(const View& view);
  std::uint64_t m_present_serial = 0, m_present_keys = 0;  // the snapshot m_present shows
  // Tool speed in real seconds (pace_tools): the distance asked for and moved
  // since the move began, and the ratio achieved lately.
  bool m_moving = false;
  double m_move_wall = 0.0, m_move_sim = 0.0;
  double m_asked = 0.0, m_moved = 0.0;
  Vec3 m_move_from = Vec3::Zero();
  RateMeter m_recent_ratio;
  // When pace_tools last sent a speed command, in wall seconds.
  static constexpr double kSpeedPeriodMoving = 0.05, kSpeedPeriodResting = 0.25;
  double m_speed_sent_wall = -1e9;
};

}  // namespace sculpt
