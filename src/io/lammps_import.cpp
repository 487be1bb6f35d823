// The results of an exported LAMMPS run back into the world that was exported
// (include/sculpt/lammps_import.h; docs/analysis.md). final.sculpt and
// bonds.sculpt are LAMMPS text dumps: per snapshot, ITEM: lines (TIME,
// TIMESTEP, NUMBER OF ATOMS or ENTRIES, BOX BOUNDS, then ATOMS or ENTRIES
// with the column names) followed by their values. They are read line by
// line so that every complaint names its line; everything is parsed before
// the world is touched, so a bad file leaves it as it was.
#include <sculpt/lammps_import.h>

#include <sculpt/errors.h>
#include <sculpt/world_check.h>

#include "text_file.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace sculpt {
namespace {

// The text of a file as numbered lines.
class Lines {
 public:
  explicit Lines(std::string_view text) : m_text(text) {}
  /// The next line (without its end); false at the end of the text.
  bool next(std::string_view& line) {
    if (m_pos >= m_text.size()) return false;
    std::size_t end = m_text.find('\n', m_pos);
    if (end == std::string_view::npos) end = m_text.size();
    line = m_text.substr(m_pos, end - m_pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    m_pos = end + 1;
    ++m_line;
    return true;
  }
  /// True when the next non-blank line starts with `prefix` (blank lines are skipped).
  bool next_starts_with(std::string_view prefix) {
    return skip_blank() && m_text.substr(m_pos, prefix.size()) == prefix;
  }
  /// Skips blank lines; true when text is left.
  bool skip_blank() {
    while (m_pos < m_text.size()) {
      std::size_t end = m_text.find('\n', m_pos);
      if (end == std::string_view::npos) end = m_text.size();
      if (m_text.substr(m_pos, end - m_pos).find_first_not_of(" \t\r") != std::string_view::npos) return true;
      m_pos = end + 1;
      ++m_line;
    }
    return false;
  }
  /// The part of the text returned so far, 0 to 1.
  double fraction() const { return m_text.empty() ? 1.0 : static_cast<double>(std::min(m_pos, m_text.size())) / m_text.size(); }
  /// True when every line has been returned.
  bool at_end() const { return m_pos >= m_text.size(); }
  /// Number of the line last returned by next (1-based).
  std::size_t line() const { return m_line; }

 private:
  std::string_view m_text;
  std::size_t m_pos = 0;
  std::size_t m_line = 0;
};

[[noreturn]] void fail(const std::string& path, std::size_t line, const std::string& what) {
  throw InputError(path + ":" + std::to_string(line) + ": " + what);
}

std::vector<std::string_view> fields_of(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

std::string shown(std::string_view text) {
  std::string s(text.substr(0, 40));
  if (text.size() > 40) s += "...";
  return "'" + s + "'";
}

bool parse_integer(std::string_view text, long long& value) {
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  return ec == std::errc() && end == text.data() + text.size();
}

// A finite number, or the reason it is not one.
bool parse_finite(std::string_view text, double& value) {
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  return ec == std::errc() && end == text.data() + text.size() && std::isfinite(value);
}

double finite_field(const std::string& path, std::size_t line, std::string_view name, std::string_view text) {
  double value = 0.0;
  if (!parse_finite(text, value)) {
    fail(path, line, std::string(name) + " is " + shown(text) + "; expected a finite number");
  }
  return value;
}

long long integer_field(const std::string& path, std::size_t line, std::string_view name, std::string_view text) {
  long long value = 0;
  if (!parse_integer(text, value)) fail(path, line, std::string(name) + " is " + shown(text) + "; expected an integer");
  return value;
}

// The header of one dump snapshot: the ITEM: lines up to the rows.
struct Snapshot {
  bool has_time = false;
  double time = 0.0;          // s
  std::size_t time_line = 0;
  long long step = -1;        // LAMMPS's TIMESTEP
  std::size_t step_line = 0;
  long long count = -1;       // rows that follow
  std::size_t count_line = 0;
  std::vector<std::string> columns;
  std::size_t columns_line = 0;
};

// The single value on the line after an ITEM: line (in.line() is then its line).
std::string_view value_line(Lines& in, const std::string& path, std::string_view item) {
  std::string_view line;
  if (!in.next(line)) fail(path, in.line(), "the file ends after ITEM: " + std::string(item) + " (truncated?)");
  const std::vector<std::string_view> f = fields_of(line);
  if (f.size() != 1) fail(path, in.line(), "expected one value after ITEM: " + std::string(item) + ", found " + shown(line));
  return f[0];
}

// Reads the items of a snapshot up to ITEM: `rows` (ATOMS or ENTRIES) and its
// column names. The file is at a non-blank line when called.
Snapshot read_header(Lines& in, const std::string& path, std::string_view rows, std::string_view count_item) {
  Snapshot s;
  std::string_view line;
  while (in.next(line)) {
    if (line.find_first_not_of(" \t") == std::string_view::npos) continue;
    if (line.substr(0, 6) != "ITEM: ") {
      fail(path, in.line(), "expected an ITEM: line of a LAMMPS dump, found " + shown(line));
    }
    const std::string_view item = line.substr(6);
    if (item == "TIME") {
      s.has_time = true;
      const std::string_view v = value_line(in, path, item);
      s.time = finite_field(path, in.line(), "TIME", v);
      s.time_line = in.line();
      if (s.time < 0.0) fail(path, in.line(), "TIME is negative");
    } else if (item == "TIMESTEP") {
      const std::string_view v = value_line(in, path, item);
      s.step = integer_field(path, in.line(), "TIMESTEP", v);
      s.step_line = in.line();
      if (s.step < 0) fail(path, in.line(), "TIMESTEP is negative");
    } else if (item == count_item) {
      const std::string_view v = value_line(in, path, item);
      s.count = integer_field(path, in.line(), std::string(count_item), v);
      s.count_line = in.line();
      if (s.count < 0) fail(path, in.line(), std::string(count_item) + " is negative");
    } else if (item.substr(0, rows.size()) == rows && (item.size() == rows.size() || item[rows.size()] == ' ')) {
      s.columns_line = in.line();
      for (std::string_view c : fields_of(item.substr(rows.size()))) s.columns.emplace_back(c);
      if (s.step < 0) fail(path, in.line(), "no ITEM: TIMESTEP before ITEM: " + std::string(rows));
      if (s.count < 0) fail(path, in.line(), "no ITEM: " + std::string(count_item) + " before ITEM: " + std::string(rows));
      return s;
    } else {
      // BOX BOUNDS, UNITS and any other item: its values are not needed.
      while (!in.next_starts_with("ITEM:")) {
        if (!in.next(line)) break;
      }
    }
  }
  fail(path, in.line(), "the file ends before ITEM: " + std::string(rows) + " (truncated, or not a LAMMPS dump?)");
}

// The fields of row r of `s` (of `what`: "atoms" or "bonds"), checked for their count.
std::vector<std::string_view> read_row(Lines& in, const std::string& path, const Snapshot& s, long long r,
                                       const char* what) {
  std::string_view line;
  if (!in.next(line)) {
    fail(path, in.line(), "the file ends after " + std::to_string(r) + " of the " + std::to_string(s.count) + " " +
                                  what + " of step " + std::to_string(s.step) + " (truncated?)");
  }
  std::vector<std::string_view> f = fields_of(line);
  if (f.size() != s.columns.size()) {
    std::string names;
    for (const std::string& c : s.columns) names += (names.empty() ? "" : " ") + c;
    fail(path, in.line(), "expected " + std::to_string(s.columns.size()) + " values (" + names + "), found " +
                              std::to_string(f.size()) + (in.at_end() ? " (the file ends here: truncated?)" : ""));
  }
  return f;
}

int column_of(const Snapshot& s, const std::string& path, const char* name) {
  for (std::size_t k = 0; k < s.columns.size(); ++k) {
    if (s.columns[k] == name) return static_cast<int>(k);
  }
  fail(path, s.columns_line, std::string("no column '") + name + "' (the deck writes id mol type x y z vx vy vz)");
}

struct FinalState {
  Snapshot last;
  std::vector<Vec3> position, velocity;
};

// final.sculpt: every snapshot complete, the last one kept.
// Tells `progress` (may be empty) where reading is: `from` + `share` x the part of `in` read.
struct ReadProgress {
  const std::function<void(double)>& progress;
  double from, share;
  void operator()(const Lines& in) const {
    if (progress) progress(from + share * in.fraction());
  }
};

FinalState read_final(const std::string& path, const std::string& text, Index n, const ReadProgress& progress) {
  Lines in(text);
  FinalState out;
  bool any = false;
  while (in.skip_blank()) {
    const Snapshot s = read_header(in, path, "ATOMS", "NUMBER OF ATOMS");
    if (s.count != static_cast<long long>(n)) {
      fail(path, s.count_line, "NUMBER OF ATOMS is " + std::to_string(s.count) + ", but the source has " +
                                   std::to_string(n) + " objects (was this folder exported from it?)");
    }
    const int id = column_of(s, path, "id");
    const int cols[6] = {column_of(s, path, "x"),  column_of(s, path, "y"),  column_of(s, path, "z"),
                         column_of(s, path, "vx"), column_of(s, path, "vy"), column_of(s, path, "vz")};
    static const char* const kNames[6] = {"x", "y", "z", "vx", "vy", "vz"};
    std::vector<Vec3> position(n), velocity(n);
    std::vector<std::size_t> seen(n, 0);  // the line of each atom
    for (long long r = 0; r < s.count; ++r) {
      if ((r & 0xFFFF) == 0) progress(in);
      const std::vector<std::string_view> f = read_row(in, path, s, r, "atoms");
      const long long a = integer_field(path, in.line(), "id", f[id]);
      if (a < 1 || a > static_cast<long long>(n)) {
        fail(path, in.line(), "atom id " + std::to_string(a) + " is not one of the source's objects (ids 1 to " +
                                  std::to_string(n) + ")");
      }
      const Index i = static_cast<Index>(a - 1);
      if (seen[i]) fail(path, in.line(), "atom id " + std::to_string(a) + " again (first on line " +
                                             std::to_string(seen[i]) + ")");
      seen[i] = in.line();
      double v[6];
      for (int k = 0; k < 6; ++k) v[k] = finite_field(path, in.line(), kNames[k], f[cols[k]]);
      for (int k = 0; k < 3; ++k) {
        if (std::fabs(v[k]) > kMaxWorldCoordinate) {
          fail(path, in.line(), std::string(kNames[k]) + " is " + shown(f[cols[k]]) +
                                    "; expected a coordinate of magnitude at most 1e9 m (sculpt's bound)");
        }
      }
      position[i] = Vec3(v[0], v[1], v[2]);
      velocity[i] = Vec3(v[3], v[4], v[5]);
    }
    out.last = s;
    out.position = std::move(position);
    out.velocity = std::move(velocity);
    any = true;
  }
  if (!any) fail(path, 1, "no snapshot (an empty file: did the LAMMPS run finish?)");
  return out;
}

std::uint64_t pair_key(Index a, Index b) { return (static_cast<std::uint64_t>(a) << 32) | b; }

// bonds.sculpt: the last snapshot's bonds, as keep flags over the connections.
Snapshot read_bonds(const std::string& path, const std::string& text, const World& world,
                    std::vector<std::uint8_t>& keep, const ReadProgress& progress) {
  const ConnectionStore& c = world.connections;
  const Index n = world.objects.size();
  std::unordered_map<std::uint64_t, Index> connection_of;
  connection_of.reserve(c.size());
  for (Index k = 0; k < c.size(); ++k) connection_of.emplace(pair_key(c.a[k], c.b[k]), k);
  Lines in(text);
  Snapshot last;
  bool any = false;
  while (in.skip_blank()) {
    const Snapshot s = read_header(in, path, "ENTRIES", "NUMBER OF ENTRIES");
    if (s.columns.size() < 2) fail(path, s.columns_line, "expected the columns batom1 batom2 btype");
    if (s.count > static_cast<long long>(c.size()) * 2) {
      fail(path, s.count_line, std::to_string(s.count) + " bonds, but the source has " + std::to_string(c.size()) +
                                   " connections (was this folder exported from it?)");
    }
    keep.assign(c.size(), 0);
    for (long long r = 0; r < s.count; ++r) {
      if ((r & 0xFFFF) == 0) progress(in);
      const std::vector<std::string_view> f = read_row(in, path, s, r, "bonds");
      const long long a = integer_field(path, in.line(), "batom1", f[0]);
      const long long b = integer_field(path, in.line(), "batom2", f[1]);
      if (s.columns.size() >= 3 && integer_field(path, in.line(), "btype", f[2]) <= 0) continue;  // turned off
      for (const long long x : {a, b}) {
        if (x < 1 || x > static_cast<long long>(n)) {
          fail(path, in.line(), "atom id " + std::to_string(x) + " is not one of the source's objects (ids 1 to " +
                                    std::to_string(n) + ")");
        }
      }
      const Index i = static_cast<Index>(std::min(a, b) - 1), j = static_cast<Index>(std::max(a, b) - 1);
      const auto it = i == j ? connection_of.end() : connection_of.find(pair_key(i, j));
      if (it == connection_of.end()) {
        fail(path, in.line(), "a bond between atoms " + std::to_string(a) + " and " + std::to_string(b) +
                                  ", which no connection of the source joins (was this folder exported from it?)");
      }
      keep[it->second] = 1;  // listed twice (by each atom's processor) is the same bond
    }
    last = s;
    any = true;
  }
  if (!any) fail(path, 1, "no snapshot (an empty file: did the LAMMPS run finish?)");
  return last;
}

// The deck's `variable dt index S` (the step unless the run was given -var dt).
double deck_time_step(const std::string& path, const std::string& text) {
  Lines in(text);
  std::string_view line;
  while (in.next(line)) {
    const std::vector<std::string_view> f = fields_of(line);
    if (f.size() == 4 && f[0] == "variable" && f[1] == "dt" && f[2] == "index") {
      double dt = 0.0;
      if (!parse_finite(f[3], dt) || !(dt > 0.0)) fail(path, in.line(), "dt is " + shown(f[3]) + "; expected a number > 0");
      return dt;
    }
  }
  throw InputError(path + ": no 'variable dt index S' line (not a deck of sculpt export-lammps?)");
}

}  // namespace

LammpsImport import_lammps(World& world, const std::string& directory, const std::function<void(double)>& progress) {
  return import_lammps(world, directory,
                       [](const std::string& path, const char* what, std::size_t max_bytes,
                          bool optional) -> std::optional<std::string> {
                         std::error_code ec;
                         if (optional && !std::filesystem::exists(path, ec)) return std::nullopt;
                         return read_input_file(path, what, max_bytes);
                       },
                       progress);
}

LammpsImport import_lammps(World& world, const std::string& directory, const LammpsFileReader& read,
                           const std::function<void(double)>& progress) {
  namespace fs = std::filesystem;
  const Index n = world.objects.size();
  if (n == 0) throw InputError("nothing to import into: the source has no objects");
  const auto required = [&read](const std::string& path, const char* what, std::size_t max_bytes) {
    std::optional<std::string> text = read(path, what, max_bytes, false);
    if (!text) throw IoError("cannot open " + std::string(what) + " '" + path + "': No such file or directory");
    return std::move(*text);
  };
  LammpsImport out;
  out.final_path = (fs::path(directory) / "final.sculpt").string();
  // final.sculpt is about 40% of the reading (a line an atom; some ten bond lines an atom, a quarter as long).
  FinalState final_state = read_final(out.final_path, required(out.final_path, "LAMMPS final state", kMaxLammpsResultBytes),
                                      n, ReadProgress{progress, 0.0, 0.4});

  std::vector<std::uint8_t> keep(world.connections.size(), 1);
  const std::string bonds_path = (fs::path(directory) / "bonds.sculpt").string();
  // bonds.sculpt may be absent only when there are no connections.
  if (const std::optional<std::string> bonds_text =
          read(bonds_path, "LAMMPS bond list", kMaxLammpsResultBytes, world.connections.size() == 0)) {
    out.bonds_path = bonds_path;
    const Snapshot bonds = read_bonds(bonds_path, *bonds_text, world, keep, ReadProgress{progress, 0.4, 0.6});
    if (bonds.step != final_state.last.step) {
      throw InputError(bonds_path + ":" + std::to_string(bonds.step_line) + ": the bonds of step " +
                       std::to_string(bonds.step) + ", but " + out.final_path + ":" +
                       std::to_string(final_state.last.step_line) + " is of step " +
                       std::to_string(final_state.last.step) +
                       ": the two files are not of one run (did the run stop early?)");
    }
  }

  const Snapshot& s = final_state.last;
  out.atoms = n;
  out.lammps_steps = s.step;
  if (s.has_time) {
    out.lammps_time = s.time;
  } else {
    const std::string deck = (fs::path(directory) / "in.sculpt").string();
    out.lammps_time = static_cast<double>(s.step) * deck_time_step(deck, required(deck, "LAMMPS input deck", kMaxTextFileBytes));
  }
  for (Index k = 0; k < world.connections.size(); ++k) (keep[k] ? out.bonds_kept : out.bonds_broken) += 1;
  // The clock must stay one a state file can hold (finite, and a step count that does not wrap).
  if (!std::isfinite(world.time + out.lammps_time)) {
    fail(out.final_path, s.has_time ? s.time_line : s.step_line,
         s.has_time ? "TIME is too large: the clock would not be a finite number"
                    : "TIMESTEP times the deck's dt is too large: the clock would not be a finite number");
  }
  if (static_cast<std::uint64_t>(s.step) > UINT64_MAX - world.step_count) {
    fail(out.final_path, s.step_line, "TIMESTEP is too large: the step count would overflow");
  }

  World imported = world;
  imported.objects.position = std::move(final_state.position);
  imported.objects.velocity = std::move(final_state.velocity);
  imported.connections.compact(keep);
  imported.velocity_change.clear();  // the implicit solve's guess belongs to sculpt's last step
  imported.coarse.clear();           // and so does its coarse level
  imported.time += out.lammps_time;
  imported.step_count += static_cast<std::uint64_t>(s.step);
  check_world_values(imported, out.final_path);
  world = std::move(imported);
  return out;
}

}  // namespace sculpt
