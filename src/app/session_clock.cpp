// Pacing a live session (session_clock.h): the simulated time the wall clock asks
// for (FrameClock) and rates over a recent window (RateMeter).
#include "session_clock.h"

#include <cstddef>

#include <algorithm>
#include <limits>

namespace sculpt {

void FrameClock::start(double wall, double sim) {
  m_wall0 = wall;
  m_sim0 = sim;
}

double FrameClock::target(double wall) const {
  return m_paused ? m_sim0 : m_sim0 + m_ratio * (wall - m_wall0);
}

void FrameClock::set_paused(bool paused, double wall, double sim) {
  m_paused = paused;
  start(wall, sim);
}

bool FrameClock::limit_lag(double wall, double sim, double max_lag) {
  if (m_paused || target(wall) - sim <= m_ratio * max_lag) return false;
  start(wall, sim);
  return true;
}

void RateMeter::add(double wall, double amount) {
  m_total += amount;
  m_samples.push_back({wall, m_total});
  // Keep one sample older than the window, to span all of it.
  std::size_t drop = 0;
  while (drop + 1 < m_samples.size() && m_samples[drop + 1].wall < wall - window) ++drop;
  if (drop > 0) m_samples.erase(m_samples.begin(), m_samples.begin() + static_cast<std::ptrdiff_t>(drop));
}

double RateMeter::rate(double wall) const {
  if (m_samples.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  const Sample& a = m_samples.front();
  const double span = std::max(wall, m_samples.back().wall) - a.wall;
  return span > 0.0 ? (m_samples.back().total - a.total) / span : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace sculpt
