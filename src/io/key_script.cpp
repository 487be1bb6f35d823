// Key scripts (include/sculpt/key_script.h): parsing with file:line errors.
#include <sculpt/key_script.h>
#include <sculpt/errors.h>

#include "text_file.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

namespace sculpt {
namespace {

constexpr std::array<const char*, static_cast<std::size_t>(Key::kCount)> kKeyNames{
    "1", "2", "3", "left", "right", "up", "down", "pageup", "pagedown", "shift", "r", "f", "g",
    "space", "p", "h", "escape", "a", "d", "w", "s", "plus", "minus", "c", "e", "k", "m", "v", "t",
    "undo", "redo", "reset", "view", "speed", "grab", "pull", "release"};

std::string all_key_names() {
  std::string s;
  for (const char* n : kKeyNames) {
    if (!s.empty()) s += ", ";
    s += n;
  }
  return s;
}

}  // namespace

bool is_command(Key key) { return key >= Key::kUndo && key < Key::kCount; }

int key_value_count(Key key) {
  switch (key) {
    case Key::kView: return 2;
    case Key::kSpeed: return 1;
    case Key::kGrab: return 4;
    case Key::kPull: return 3;
    default: return 0;
  }
}

double KeyScript::last_time() const {
  double t = events.empty() ? 0.0 : events.back().time;
  if (end && *end > t) t = *end;
  return t;
}

const char* key_name(Key key) {
  const auto i = static_cast<std::size_t>(key);
  return i < kKeyNames.size() ? kKeyNames[i] : "?";
}

std::optional<Key> key_from_name(std::string_view name) {
  for (std::size_t i = 0; i < kKeyNames.size(); ++i) {
    if (name == kKeyNames[i]) return static_cast<Key>(i);
  }
  return std::nullopt;
}

KeyScript parse_key_script(std::string_view text, const std::string& source) {
  KeyScript script;
  std::istringstream in{std::string(text)};
  std::string line;
  int number = 0;
  double previous = 0.0;
  while (std::getline(in, line)) {
    ++number;
    const auto fail = [&](const std::string& what) {
      throw InputError(source + ":" + std::to_string(number) + ": " + what);
    };
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    std::istringstream fields(line);
    std::string time_text, key_text, state_text, extra;
    if (!(fields >> time_text)) continue;  // blank or comment
    if (script.end) fail("an event after the 'end' line");
    char* stop = nullptr;
    const double time = std::strtod(time_text.c_str(), &stop);
    if (stop == time_text.c_str() || *stop != '\0' || !std::isfinite(time) || time < 0.0) {
      fail("expected a time in simulated seconds (a finite number >= 0), got '" + time_text + "'");
    }
    if (time < previous) {
      fail("time " + time_text + " is earlier than the line before (times must not decrease)");
    }
    previous = time;
    if (!(fields >> key_text)) fail("expected 'TIME KEY down|up' or 'TIME end', got only a time");
    if (key_text == "end") {
      if (fields >> extra) fail("unexpected '" + extra + "' after 'end'");
      script.end = time;
      continue;
    }
    const std::optional<Key> key = key_from_name(key_text);
    if (!key) fail("unknown key '" + key_text + "' (keys: " + all_key_names() + ")");
    if (is_command(*key)) {
      KeyEvent e{time, *key, true};
      const int n = key_value_count(*key);
      for (int i = 0; i < n; ++i) {
        std::string number;
        if (!(fields >> number)) {
          fail("'" + key_text + "' takes " + std::to_string(n) + " number(s), got " + std::to_string(i));
        }
        const double v = std::strtod(number.c_str(), &stop);
        if (stop == number.c_str() || *stop != '\0' || !std::isfinite(v)) {
          fail("expected a finite number after '" + key_text + "', got '" + number + "'");
        }
        e.values[static_cast<std::size_t>(i)] = v;
      }
      if (*key == Key::kGrab && (e.values[0] < 0.0 || e.values[0] != std::floor(e.values[0]))) {
        fail("'grab' takes an object index (a whole number >= 0) first");
      }
      if (*key == Key::kSpeed && e.values[0] < 0.0) fail("'speed' must be >= 0 m/s");
      if (fields >> extra) fail("unexpected '" + extra + "' at the end of the line");
      script.events.push_back(e);
      continue;
    }
    if (!(fields >> state_text)) fail("expected 'down' or 'up' after the key '" + key_text + "'");
    if (state_text != "down" && state_text != "up") {
      fail("expected 'down' or 'up', got '" + state_text + "'");
    }
    if (fields >> extra) fail("unexpected '" + extra + "' at the end of the line");
    script.events.push_back(KeyEvent{time, *key, state_text == "down"});
  }
  return script;
}

KeyScript read_key_script(const std::string& path) {
  return parse_key_script(read_text_file(path, "key script"), path);
}

std::string key_script_line(const KeyEvent& event) {
  char buf[256];
  if (!is_command(event.key)) {
    std::snprintf(buf, sizeof buf, "%.17g %s %s", event.time, key_name(event.key),
                  event.down ? "down" : "up");
    return buf;
  }
  int used = std::snprintf(buf, sizeof buf, "%.17g %s", event.time, key_name(event.key));
  for (int i = 0; i < key_value_count(event.key); ++i) {
    used += std::snprintf(buf + used, sizeof buf - static_cast<std::size_t>(used), " %.17g",
                          event.values[static_cast<std::size_t>(i)]);
  }
  return buf;
}

std::string key_script_end_line(double time) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.17g end", time);
  return buf;
}

}  // namespace sculpt
