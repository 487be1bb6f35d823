// The run log: CSV rows of a run's energies, counts and phase times
// (include/sculpt/run_log.h). Rows are written with fprintf and flushed one
// by one: a row every N steps costs far less than the steps between them,
// and a run that is stopped leaves a readable log.
#include <sculpt/run_log.h>

#include <sculpt/run_fields.h>
#include <sculpt/errors.h>
#include <sculpt/output_file.h>

#include "text_file.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace sculpt {

RunLog::RunLog(const std::string& path, long long every) : m_path(path), m_every(every < 1 ? 1 : every) {
  m_file = std::fopen(path.c_str(), "w");
  if (!m_file) throw IoError("cannot write the run log '" + path + "': " + write_failure_reason(errno));
  std::fprintf(m_file, "%s\n", kRunLogHeader);
  std::fflush(m_file);
}

RunLog::~RunLog() {
  if (m_file) std::fclose(m_file);
}

bool RunLog::due(const World& world) const { return world.step_count % m_every == 0; }

void RunLog::record(const World& world, const Stepper& stepper) {
  if (!m_file) return;
  const StepCounters& c = stepper.counters();
  const StepProfile& p = stepper.profile();
  if (m_rows == 0) {
    m_counters0 = c;
    m_profile_last = p;
    m_steps_last = c.steps;
  }
  RunLogRow r;
  r.time = world.time;
  r.step = world.step_count;
  r.kinetic = kinetic_energy(world);
  r.elastic = elastic_energy(world);
  r.connections = world.connections.size();
  r.created = c.created - m_counters0.created;
  r.broken = c.broken - m_counters0.broken;
  r.components = count_components(world);
  r.largest_strain = largest_strain(world);
  const double steps = static_cast<double>(c.steps - m_steps_last);
  if (steps > 0) {
    r.vicinity_ms = 1e3 * (p.vicinity - m_profile_last.vicinity) / steps;
    r.forces_ms = 1e3 * (p.forces - m_profile_last.forces) / steps;
    r.integrate_ms = 1e3 * (p.integrate - m_profile_last.integrate) / steps;
    r.step_ms = 1e3 * (p.total - m_profile_last.total) / steps;
  }
  m_profile_last = p;
  m_steps_last = c.steps;
  std::fprintf(m_file, "%.9g,%llu,%.9g,%.9g,%u,%llu,%llu,%u,%.6g,%.4g,%.4g,%.4g,%.4g\n", r.time, r.step,
               r.kinetic, r.elastic, r.connections, r.created, r.broken, r.components, r.largest_strain,
               r.vicinity_ms, r.forces_ms, r.integrate_ms, r.step_ms);
  if (std::fflush(m_file) != 0 || std::ferror(m_file)) {
    throw IoError("cannot write the run log '" + m_path + "': " + write_failure_reason(errno));
  }
  ++m_rows;
  m_last_step = world.step_count;
}

void RunLog::finish(const World& world, const Stepper& stepper) {
  if (!m_file) return;
  if (m_last_step != world.step_count) record(world, stepper);
  const int closed = std::fclose(m_file);
  m_file = nullptr;
  if (closed != 0) throw IoError("cannot write the run log '" + m_path + "': " + write_failure_reason(errno));
}

std::vector<RunLogRow> read_run_log(const std::string& path) {
  std::istringstream in(read_text_file(path, "run log"));
  std::string line;
  if (!std::getline(in, line) || line != kRunLogHeader) {
    throw InputError(path + ":1: not a sculpt run log (expected the header \"" + std::string(kRunLogHeader) +
                     "\"; write one with `sculpt run --log FILE`)");
  }
  std::vector<RunLogRow> rows;
  for (long long number = 2; std::getline(in, line); ++number) {
    if (line.empty()) continue;
    double v[13];
    int n = 0;
    std::istringstream fields(line);
    std::string field;
    bool ok = true;
    while (std::getline(fields, field, ',')) {
      char* end = nullptr;
      const double x = std::strtod(field.c_str(), &end);
      if (n >= 13 || field.empty() || *end != '\0' || !std::isfinite(x)) {
        ok = false;
        break;
      }
      v[n++] = x;
    }
    if (!ok || n != 13) {
      throw InputError(path + ":" + std::to_string(number) +
                       ": expected 13 finite numbers separated by commas, got \"" + line + "\"");
    }
    RunLogRow r;
    r.time = v[0];
    r.step = static_cast<unsigned long long>(v[1]);
    r.kinetic = v[2];
    r.elastic = v[3];
    r.connections = static_cast<Index>(v[4]);
    r.created = static_cast<unsigned long long>(v[5]);
    r.broken = static_cast<unsigned long long>(v[6]);
    r.components = static_cast<Index>(v[7]);
    r.largest_strain = v[8];
    r.vicinity_ms = v[9];
    r.forces_ms = v[10];
    r.integrate_ms = v[11];
    r.step_ms = v[12];
    rows.push_back(r);
  }
  return rows;
}

}  // namespace sculpt
