// The SDL2 window of a live session: shows RGBA frames and turns keyboard and
// mouse input into session events. window.cpp is the only file that sees SDL.
//
// SDL and OSMesa share Mesa's per-thread current GL context: an SDL GL
// context would capture the renderer's calls (black frames, no error). The
// window therefore uses SDL's software renderer with framebuffer
// acceleration off, so SDL makes no GL context, and streams each frame into
// an RGBA32 texture (docs/sessions.md).
#pragma once

#include <sculpt/image.h>
#include <sculpt/key_script.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace sculpt {

/// No window could be opened (no display, no video driver); what() says why.
class WindowError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An input event of the window.
struct WindowEvent {
  enum class Type { kKey, kMouseDown, kMouseUp, kMouseMove, kWheel, kQuit, kResize };
  Type type = Type::kQuit;
  Key key = Key::k1;   ///< kKey: which key or command (Ctrl+Z is Key::kUndo)
  bool down = true;    ///< kKey: pressed (true) or released
  double x = 0.0;      ///< mouse events: pointer position, window pixels from the left
  double y = 0.0;      ///< from the top
  int button = 0;      ///< kMouseDown/Up: 1 left, 2 middle, 3 right; kMouseMove: buttons held (bit 0 left, bit 2 right)
  double dx = 0.0;     ///< kMouseMove: pixels right; kWheel: clicks (> 0 away from the user)
  double dy = 0.0;     ///< kMouseMove: pixels down
  int width = 0;       ///< the window's size, pixels (kResize: the new one; mouse events: the current one)
  int height = 0;
};

/// A window with a streaming texture the size of the frames.
class Window {
 public:
  /// Opens a width x height window; throws WindowError.
  Window(int width, int height, const std::string& title);
  ~Window();
  Window(const Window&) = delete;
  Window& operator=(const Window&) = delete;

  /// Appends the pending input events to `out` (key repeats are dropped).
  void poll(std::vector<WindowEvent>& out);
  /// Shows `image` (any size: it is scaled to the window).
  void present(const Image& image);
  /// The SDL video driver in use ("x11", "offscreen", ...).
  std::string driver() const;
  /// Queues a key event as if typed into the window (SDL_PushEvent; any
  /// thread, once a window is open). Returns false when SDL refused it.
  static bool inject_key(Key key, bool down);
  /// True while a Window is open (for injectors waiting for it).
  static bool is_open();
  /// The window's X11 id (XID), or 0 when the video driver is not X11.
  unsigned long x11_id() const;
  /// The open window's X11 id, or 0 (none open, or not on X11): for a test
  /// that sends X events to it without searching for it.
  static unsigned long open_x11_id();

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

}  // namespace sculpt
