// Key scripts: timed key events in a text file, played by `sculpt run SCENE
// --script KEYS.txt` and written by `--record KEYS.txt` (docs/sessions.md).
//
// One event a line: "TIME KEY down|up", TIME in simulated seconds (so a
// replay applies each event at the same step as the recording), KEY one of
// key_name's names; or "TIME end", the end of the session. '#' starts a
// comment; blank lines are ignored; times never decrease.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace sculpt {

/// The keys of a session (the key map is in README.md and docs/sessions.md).
enum class Key : std::uint8_t {
  k1, k2, k3,                       ///< select manipulator 1, 2, 3
  kLeft, kRight,                    ///< move the selected manipulator along -x, +x
  kUp, kDown,                       ///< along +y, -y
  kPageUp, kPageDown,               ///< along +z, -z
  kShift,                           ///< held: five times faster
  kR,                               ///< re-normalize: every rest length := current length
  kF,                               ///< fix or free the material inside the selected block
  kG,                               ///< gravity on or off
  kSpace,                           ///< pause (view control: wall clock only)
  kP,                               ///< save the current frame as PNG
  kH,                               ///< show or hide the key map
  kEscape,                          ///< quit
  kA, kD, kW, kS,                   ///< camera: orbit left, right, up, down
  kPlus, kMinus,                    ///< camera: zoom in, out
  kC,                               ///< camera: back to the fitted view
  kE,                               ///< export the deformed surface (or the objects as points)
  kK,                               ///< save the whole state (continue later with --load)
  kCount
};

/// A key going down or up at a simulated time.
struct KeyEvent {
  double time = 0.0;   ///< simulated seconds, >= 0
  Key key = Key::k1;
  bool down = true;    ///< false: released
  std::uint64_t step = 0;  ///< steps taken when it was applied (written as a comment; not read back)
};

/// A parsed script: events in time order, and the end of the session.
struct KeyScript {
  std::vector<KeyEvent> events;   ///< times non-decreasing
  std::optional<double> end;      ///< simulated time at which the session ends
  /// Time of the last event or of the end, s (0 when empty).
  double last_time() const;
};

/// The script name of `key` ("left", "pageup", "1", ...).
const char* key_name(Key key);
/// The key named `name` (as key_name gives it), or nothing.
std::optional<Key> key_from_name(std::string_view name);

/// Parses script `text`; `source` names it in errors. Throws InputError
/// "SOURCE:LINE: what is wrong".
KeyScript parse_key_script(std::string_view text, const std::string& source);
/// Reads the script at `path`. Throws InputError.
KeyScript read_key_script(const std::string& path);
/// One script line for `event` (time with 17 significant digits, exact on re-reading).
std::string key_script_line(const KeyEvent& event);
/// The "TIME end" line.
std::string key_script_end_line(double time);

}  // namespace sculpt
