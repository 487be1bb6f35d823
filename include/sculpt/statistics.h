// Small statistics of timings: the one median the command line, `sculpt
// bench` and sessions report.
#pragma once

#include <algorithm>
#include <vector>

namespace sculpt {

/// The median of `values` (the mean of the middle two for an even count);
/// 0 for none. Takes a copy: the caller's order is kept.
inline double median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

}  // namespace sculpt
