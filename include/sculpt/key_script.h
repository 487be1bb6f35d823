// Key scripts: timed key events in a text file, played by `sculpt run SCENE
// --script KEYS.txt` and written by `--record KEYS.txt` (docs/sessions.md).
//
// One event a line: "TIME KEY down|up", TIME in simulated seconds (so a
// replay applies each event at the same step as the recording), KEY one of
// key_name's names; "TIME COMMAND [NUMBERS]" for the commands (undo, redo,
// reset, view, speed, grab, pull, release); or "TIME end", the end of the session. '#' starts a
// comment; blank lines are ignored; times never decrease.
#pragma once

#include <array>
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
  kM,                               ///< cycle the colouring: material, strain, load (view)
  kV,                               ///< view: the material as skin, spheres or both, in turn
  kT,                               ///< write a VTK frame of the world at this step (ParaView; docs/analysis.md)
  // Commands: no down/up; some carry numbers (KeyEvent::values).
  kUndo,                            ///< back to the state before the last action (Ctrl+Z)
  kRedo,                            ///< forward again (Ctrl+Y, Ctrl+Shift+Z)
  kReset,                           ///< back to the scene's start (Home); undoable
  kView,                            ///< values: azimuth, elevation (rad) of the view the arrows move in
  kSpeed,                           ///< value: move speed, m per simulated second (before Shift)
  kGrab,                            ///< values: object, x, y, z (m): a mouse spring from the object to the point
  kPull,                            ///< values: x, y, z (m): the grabbed spring's point moves there
  kRelease,                         ///< the mouse spring lets go
  kCount
};

/// A key going down or up at a simulated time, or a command with its numbers.
struct KeyEvent {
  double time = 0.0;   ///< simulated seconds, >= 0
  Key key = Key::k1;
  bool down = true;    ///< false: released (always true for commands)
  std::uint64_t step = 0;  ///< steps taken when it was applied (written as a comment; not read back)
  std::array<double, 4> values{};  ///< the numbers of a command (key_value_count of them)
};

/// True for the commands (undo .. release): written "TIME NAME [NUMBERS]", no down/up.
bool is_command(Key key);
/// How many numbers command `key` carries (0 for keys).
int key_value_count(Key key);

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
