// Wall time in a session (session_clock.cpp): the pacing of simulated time
// against the wall clock (FrameClock), of the window's frames (FramePacer),
// and rates over a recent stretch of wall time (RateMeter). None reads the clock itself: the caller passes the
// wall time in, so both are tested with made-up times.
#pragma once

#include <vector>

namespace sculpt {

/// Paces simulated time against wall time at a fixed ratio.
class FrameClock {
 public:
  /// ratio > 0: simulated seconds per wall second.
  explicit FrameClock(double ratio = 1.0) : m_ratio(ratio) {}
  /// Starts at wall time `wall` (s) with the simulation at `sim` (s).
  void start(double wall, double sim);
  /// Simulated time that should have been reached at wall time `wall`.
  double target(double wall) const;
  /// Pauses or resumes at wall time `wall`, the simulation being at `sim`.
  void set_paused(bool paused, double wall, double sim);
  /// True while paused.
  bool paused() const { return m_paused; }
  /// When the simulation at `sim` lags the target by more than `max_lag` wall
  /// seconds' worth, forgets the debt (re-anchors at `sim`) and returns true:
  /// a slow stretch then lowers the ratio achieved instead of making the
  /// simulation race afterwards.
  bool limit_lag(double wall, double sim, double max_lag);
  /// The ratio asked for.
  double ratio() const { return m_ratio; }

 private:
  double m_ratio;
  double m_wall0 = 0.0, m_sim0 = 0.0;
  bool m_paused = false;
};

/// When the render thread draws: a frame a period at most, the next due a
/// period after the last began; a frame that shows a key's effect (urgent)
/// may begin at once, ahead of its turn, and takes that turn, so the frame
/// after it waits for the turn after. At most one frame is early and the
/// cap holds on average: in any stretch of wall time T at most T / period
/// + 2 frames begin.
class FramePacer {
 public:
  /// period > 0: wall seconds between frames.
  explicit FramePacer(double period) : m_period(period) {}
  /// The first frame is due at wall time `wall` (s).
  void start(double wall) { m_due = wall; }
  /// When the next frame is due if nothing urgent comes (wall s).
  double due() const { return m_due; }
  /// True when a frame may begin at `wall`; `urgent`: the newest state carries a key's effect.
  bool ready(double wall, bool urgent) const { return wall >= m_due || (urgent && wall >= m_due - m_period); }
  /// A frame begins at `wall`.
  void begin(double wall) { m_due = (wall > m_due ? wall : m_due) + m_period; }

 private:
  double m_period;
  double m_due = 0.0;
};

/// A rate over a sliding window of wall time: events (or simulated seconds) per wall second.
class RateMeter {
 public:
  /// Adds `amount` at wall time `wall` (s, non-decreasing).
  void add(double wall, double amount);
  /// amount per wall second over about the last `window` seconds; NaN before two samples.
  double rate(double wall) const;
  /// Width of the window, s.
  double window = 1.0;

 private:
  struct Sample {
    double wall, total;
  };
  std::vector<Sample> m_samples;
  double m_total = 0.0;
};

}  // namespace sculpt
