// The checked TOML reader (checked_toml.h): type and range checks with
// messages that name the document, the position, the key path, what was
// expected and what was found; did-you-mean for unknown keys.
#include "checked_toml.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

namespace sculpt {
namespace {

const char* range_text(Range r) {
  switch (r) {
    case Range::kFinite: return "a finite number";
    case Range::kPositive: return "a number > 0";
    case Range::kNonNegative: return "a number >= 0";
    case Range::kFraction: return "a number in (0, 1]";
    case Range::kUnit: return "a number in [0, 1]";
  }
  return "a number";
}

bool in_range(double v, Range r) {
  switch (r) {
    case Range::kFinite: return true;
    case Range::kPositive: return v > 0.0;
    case Range::kNonNegative: return v >= 0.0;
    case Range::kFraction: return v > 0.0 && v <= 1.0;
    case Range::kUnit: return v >= 0.0 && v <= 1.0;
  }
  return false;
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
    if (c == '-') c = '_';
  }
  return out;
}

/// Edit distance (insertions, deletions, substitutions), case-insensitive and
/// treating '-' as '_'.
std::size_t edit_distance(std::string_view a_in, std::string_view b_in) {
  const std::string a = lower(a_in);
  const std::string b = lower(b_in);
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

/// The candidate closest to `word`, or empty when none is close enough to be
/// a plausible typo.
std::string_view closest(std::string_view word, std::span<const std::string_view> candidates) {
  std::string_view best;
  std::size_t best_distance = std::numeric_limits<std::size_t>::max();
  for (std::string_view c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (d < best_distance) {
      best_distance = d;
      best = c;
    }
  }
  if (best.empty()) return {};
  const std::size_t limit = std::max<std::size_t>(1, std::min<std::size_t>(3, best.size() / 3));
  if (best_distance <= limit && best_distance < best.size()) return best;
  return {};
}

std::string join(std::span<const std::string_view> words) {
  std::string out;
  for (std::size_t i = 0; i < words.size(); ++i) {
    if (i > 0) out += ", ";
    out += words[i];
  }
  return out;
}

bool before(const toml::source_position& a, const toml::source_position& b) {
  return a.line < b.line || (a.line == b.line && a.column < b.column);
}

}  // namespace

std::string format_number(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.10g", v);
  return buffer;
}

std::string quote(std::string_view s) {
  constexpr std::size_t kMax = 40;
  std::string out = "\"";
  for (std::size_t i = 0; i < s.size() && i < kMax; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    out += (c < 0x20 || c == 0x7f) ? '?' : static_cast<char>(c);
  }
  if (s.size() > kMax) out += "...";
  out += '"';
  return out;
}

std::string describe(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string: return "the string " + quote(n.as_string()->get());
    case toml::node_type::integer: return "the integer " + std::to_string(n.as_integer()->get());
    case toml::node_type::floating_point:
      return "the number " + format_number(n.as_floating_point()->get());
    case toml::node_type::boolean: return n.as_boolean()->get() ? "true" : "false";
    case toml::node_type::array: {
      const std::size_t size = n.as_array()->size();
      return "an array of " + std::to_string(size) + (size == 1 ? " element" : " elements");
    }
    case toml::node_type::table: return "a table";
    case toml::node_type::date: return "a date";
    case toml::node_type::time: return "a time";
    case toml::node_type::date_time: return "a date-time";
    case toml::node_type::none: break;
  }
  return "nothing";
}

std::string indexed(std::string_view name, std::size_t i) {
  return std::string(name) + "[" + std::to_string(i) + "]";
}

toml::table CheckedToml::parse(std::string_view text) const {
  try {
    return toml::parse(text, std::string_view(m_source));
  } catch (const toml::parse_error& e) {
    fail(e.source(), "", std::string(e.description()));
  }
}

void CheckedToml::fail(const toml::source_region& where, const std::string& path,
                       const std::string& what) const {
  std::string message = m_source;
  if (where.begin.line > 0) {
    message += ':' + std::to_string(where.begin.line) + ':' + std::to_string(where.begin.column);
  }
  message += ": ";
  if (!path.empty()) message += path + ": ";
  message += what;
  throw InputError(message);
}

void CheckedToml::fail(const toml::node& n, const std::string& path, const std::string& what) const {
  fail(n.source(), path, what);
}

void CheckedToml::fail_whole(const std::string& what) const {
  throw InputError(m_source + ": " + what);
}

void CheckedToml::check_keys(const toml::table& table, const std::string& path,
                std::span<const std::string_view> known) const {
  const toml::key* unknown = nullptr;
  for (auto&& [key, value] : table) {
    (void)value;
    if (std::find(known.begin(), known.end(), key.str()) != known.end()) continue;
    if (unknown == nullptr || before(key.source().begin, unknown->source().begin)) unknown = &key;
  }
  if (unknown == nullptr) return;
  const std::string_view name = unknown->str();
  std::string what = "unknown key " + quote(name);
  const std::string_view suggestion = closest(name, known);
  const std::string section = m_section_of != nullptr ? m_section_of(name) : std::string();
  if (!suggestion.empty()) {
    what += "; did you mean " + quote(suggestion) + "?";
  } else if (!section.empty()) {
    if (path.empty()) {
      what += "; it is a key of " + section + ": write it after a " + section + " header";
    } else {
      what += "; it is a key of " + section + ", not of " + path +
              " (a key belongs to the table of the last header above it)";
    }
  } else {
    what += "; expected one of: " + join(known);
  }
  const std::string key_path = path.empty() ? std::string(name) : path + "." + std::string(name);
  const toml::node* value = table.get(name);
  fail(unknown->source().begin.line > 0 || value == nullptr ? unknown->source() : value->source(),
       key_path, what);
}

std::vector<const toml::table*> CheckedToml::table_array(const toml::table& root, std::string_view key) const {
  std::vector<const toml::table*> out;
  const toml::node* n = root.get(key);
  if (n == nullptr) return out;
  const std::string name(key);
  const toml::array* array = n->as_array();
  if (array == nullptr) {
    fail(*n, name, "expected an array of tables written as [[" + name + "]], got " + describe(*n));
  }
  for (std::size_t i = 0; i < array->size(); ++i) {
    const toml::node& element = *array->get(i);
    const toml::table* t = element.as_table();
    if (t == nullptr) {
      fail(element, indexed(name, i), "expected a table ([[" + name + "]]), got " + describe(element));
    }
    out.push_back(t);
  }
  return out;
}

const toml::node& CheckedToml::require(const toml::table& t, std::string_view key, const std::string& path,
                          const std::string& expected) const {
  const toml::node* n = t.get(key);
  if (n == nullptr) {
    fail(t, path + "." + std::string(key), "required key is missing; expected " + expected);
  }
  return *n;
}

double CheckedToml::number(const toml::node& n, const std::string& path, Range range,
              std::string_view unit, std::string_view alternative) const {
  std::string expected = range_text(range);
  if (!unit.empty()) expected += " (" + std::string(unit) + ")";
  if (!alternative.empty()) expected += " or " + std::string(alternative);
  double v = 0.0;
  if (const auto* i = n.as_integer()) {
    v = static_cast<double>(i->get());
  } else if (const auto* f = n.as_floating_point()) {
    v = f->get();
    if (!std::isfinite(v)) {
      fail(n, path, "expected " + expected + ", got " + describe(n) +
                        " (nan and inf are not allowed)");
    }
  } else {
    fail(n, path, "expected " + expected + ", got " + describe(n));
  }
  if (!in_range(v, range)) fail(n, path, "expected " + expected + ", got " + describe(n));
  return v;
}

Vec3 CheckedToml::vec3(const toml::node& n, const std::string& path, std::string_view unit,
          Range range, std::string_view labels) const {
  const std::string expected = "an array of 3 numbers " + std::string(labels);
  const toml::array* a = n.as_array();
  if (a == nullptr) fail(n, path, "expected " + expected + ", got " + describe(n));
  if (a->size() != 3) fail(n, path, "expected " + expected + ", got " + describe(n));
  Vec3 v;
  for (int i = 0; i < 3; ++i) v[i] = number(*a->get(i), indexed(path, i), range, unit);
  return v;
}

long long CheckedToml::integer(const toml::node& n, const std::string& path, long long min, long long max,
                  const std::string& expected) const {
  const auto* i = n.as_integer();
  if (i == nullptr) {
    std::string what = "expected " + expected + ", got " + describe(n);
    if (const auto* f = n.as_floating_point();
        f != nullptr && f->get() == std::floor(f->get()) && f->get() >= static_cast<double>(min) &&
        f->get() <= static_cast<double>(max)) {
      what += " (write it without a decimal point)";
    }
    fail(n, path, what);
  }
  const long long v = i->get();
  if (v < min || v > max) fail(n, path, "expected " + expected + ", got " + describe(n));
  return v;
}

bool CheckedToml::boolean(const toml::node& n, const std::string& path) const {
  const auto* b = n.as_boolean();
  if (b == nullptr) fail(n, path, "expected true or false, got " + describe(n));
  return b->get();
}

std::string CheckedToml::string(const toml::node& n, const std::string& path) const {
  const auto* s = n.as_string();
  if (s == nullptr) fail(n, path, "expected a non-empty string, got " + describe(n));
  if (s->get().empty()) fail(n, path, "expected a non-empty string, got the empty string");
  return s->get();
}

std::size_t CheckedToml::choice(const toml::node& n, const std::string& path,
                   std::span<const std::string_view> choices) const {
  std::string expected = "one of ";
  for (std::size_t i = 0; i < choices.size(); ++i) {
    if (i > 0) expected += ", ";
    expected += quote(choices[i]);
  }
  const auto* s = n.as_string();
  if (s != nullptr) {
    for (std::size_t i = 0; i < choices.size(); ++i) {
      if (s->get() == choices[i]) return i;
    }
  }
  fail(n, path, "expected " + expected + ", got " + describe(n));
}

}  // namespace sculpt
