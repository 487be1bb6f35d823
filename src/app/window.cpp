// The SDL2 window (src/app/window.h). The only file that sees SDL.
#include "window.h"

#include <SDL.h>
#include <SDL_syswm.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>

namespace sculpt {
namespace {

std::atomic<bool> g_open{false};
std::atomic<unsigned long> g_x11_window{0};

// SDL starts the first video driver that works, so when the X server does not
// answer at that moment it silently opens an offscreen "window" that nobody
// sees. Xvfb does so for a moment each time its last client leaves (it resets
// unless started with -noreset): window_test, opening one window after
// another under load, got an offscreen one about once in five runs. So when
// DISPLAY names a server and no driver is asked for (SDL_VIDEODRIVER), X11 is
// tried for up to 2 s before SDL's own order.
bool start_video() {
  const char* display = std::getenv("DISPLAY");
  const char* asked = std::getenv("SDL_VIDEODRIVER");
  if (display && *display && !(asked && *asked)) {
    SDL_SetHint(SDL_HINT_VIDEODRIVER, "x11");
    std::string why;
    for (int attempt = 0; attempt < 40; ++attempt) {
      if (SDL_Init(SDL_INIT_VIDEO | SDL_INIT_EVENTS) == 0) {
        SDL_ResetHint(SDL_HINT_VIDEODRIVER);
        return true;
      }
      why = SDL_GetError();
      SDL_Delay(50);
    }
    SDL_ResetHint(SDL_HINT_VIDEODRIVER);
    std::fprintf(stderr, "warning: cannot open the X display %s (%s); trying SDL's other video drivers\n", display,
                 why.c_str());
  }
  return SDL_Init(SDL_INIT_VIDEO | SDL_INIT_EVENTS) == 0;
}

// SDL keycodes of the session keys; Shift is either Shift key.
struct KeyCode {
  SDL_Keycode code;
  Key key;
};
constexpr KeyCode kKeyCodes[] = {
    {SDLK_1, Key::k1},         {SDLK_2, Key::k2},          {SDLK_3, Key::k3},
    {SDLK_KP_1, Key::k1},      {SDLK_KP_2, Key::k2},       {SDLK_KP_3, Key::k3},
    {SDLK_LEFT, Key::kLeft},   {SDLK_RIGHT, Key::kRight},  {SDLK_UP, Key::kUp},
    {SDLK_DOWN, Key::kDown},   {SDLK_PAGEUP, Key::kPageUp}, {SDLK_PAGEDOWN, Key::kPageDown},
    {SDLK_LSHIFT, Key::kShift}, {SDLK_RSHIFT, Key::kShift}, {SDLK_r, Key::kR},
    {SDLK_f, Key::kF},         {SDLK_g, Key::kG},          {SDLK_SPACE, Key::kSpace},
    {SDLK_p, Key::kP},         {SDLK_e, Key::kE},          {SDLK_k, Key::kK},          {SDLK_v, Key::kV},          {SDLK_t, Key::kT},
             {SDLK_h, Key::kH},          {SDLK_ESCAPE, Key::kEscape},
    {SDLK_a, Key::kA},         {SDLK_d, Key::kD},          {SDLK_w, Key::kW},
    {SDLK_s, Key::kS},         {SDLK_EQUALS, Key::kPlus},  {SDLK_PLUS, Key::kPlus},
    {SDLK_KP_PLUS, Key::kPlus}, {SDLK_MINUS, Key::kMinus}, {SDLK_KP_MINUS, Key::kMinus},
    {SDLK_c, Key::kC},         {SDLK_m, Key::kM},          {SDLK_HOME, Key::kReset},
};

bool key_of(SDL_Keycode code, Key& key) {
  for (const KeyCode& k : kKeyCodes) {
    if (k.code == code) {
      key = k.key;
      return true;
    }
  }
  return false;
}

SDL_Keycode code_of(Key key) {
  for (const KeyCode& k : kKeyCodes) {
    if (k.key == key) return k.code;
  }
  return SDLK_UNKNOWN;
}

}  // namespace

struct Window::Impl {
  SDL_Window* window = nullptr;
  SDL_Renderer* renderer = nullptr;
  SDL_Texture* texture = nullptr;
  int texture_w = 0, texture_h = 0;
  unsigned long x11_window = 0;
};

Window::Window(int width, int height, const std::string& title) : m_impl(std::make_unique<Impl>()) {
  // No GL context from SDL: it would take OSMesa's place on this thread.
  SDL_SetHint(SDL_HINT_FRAMEBUFFER_ACCELERATION, "0");
  SDL_SetHint(SDL_HINT_RENDER_DRIVER, "software");
  if (!start_video()) throw WindowError(std::string("cannot start SDL video: ") + SDL_GetError());
  m_impl->window = SDL_CreateWindow(title.c_str(), SDL_WINDOWPOS_CENTERED, SDL_WINDOWPOS_CENTERED,
                                    width, height, SDL_WINDOW_SHOWN | SDL_WINDOW_RESIZABLE);
  if (!m_impl->window) {
    const std::string why = SDL_GetError();
    SDL_Quit();
    throw WindowError("cannot open a window: " + why);
  }
  m_impl->renderer = SDL_CreateRenderer(m_impl->window, -1, SDL_RENDERER_SOFTWARE);
  if (!m_impl->renderer) {
    const std::string why = SDL_GetError();
    SDL_DestroyWindow(m_impl->window);
    SDL_Quit();
    throw WindowError("cannot make an SDL software renderer: " + why);
  }
  SDL_SysWMinfo info;
  SDL_VERSION(&info.version);
  if (SDL_GetWindowWMInfo(m_impl->window, &info) == SDL_TRUE && info.subsystem == SDL_SYSWM_X11) {
    m_impl->x11_window = info.info.x11.window;  // mapped: SDL waits for it when it shows the window
  }
  g_x11_window = m_impl->x11_window;
  g_open = true;
}

Window::~Window() {
  g_open = false;
  g_x11_window = 0;
  if (m_impl->texture) SDL_DestroyTexture(m_impl->texture);
  if (m_impl->renderer) SDL_DestroyRenderer(m_impl->renderer);
  if (m_impl->window) SDL_DestroyWindow(m_impl->window);
  SDL_Quit();
}

void Window::poll(std::vector<WindowEvent>& out) {
  SDL_Event e;
  while (SDL_PollEvent(&e)) {
    WindowEvent w;
    switch (e.type) {
      case SDL_QUIT:
        w.type = WindowEvent::Type::kQuit;
        out.push_back(w);
        break;
      case SDL_KEYDOWN:
      case SDL_KEYUP:
        if (e.key.repeat) break;
        if (e.key.keysym.mod & KMOD_CTRL) {
          // Ctrl+Z undo, Ctrl+Y and Ctrl+Shift+Z redo: commands, on the press only.
          const SDL_Keycode k = e.key.keysym.sym;
          if (k != SDLK_z && k != SDLK_y) break;
          if (e.type != SDL_KEYDOWN) break;
          w.type = WindowEvent::Type::kKey;
          w.key = (k == SDLK_y || (e.key.keysym.mod & KMOD_SHIFT)) ? Key::kRedo : Key::kUndo;
          out.push_back(w);
          break;
        }
        if (!key_of(e.key.keysym.sym, w.key)) break;
        if (is_command(w.key) && e.type != SDL_KEYDOWN) break;
        w.type = WindowEvent::Type::kKey;
        w.down = e.type == SDL_KEYDOWN;
        out.push_back(w);
        break;
      case SDL_MOUSEBUTTONDOWN:
      case SDL_MOUSEBUTTONUP:
        w.type = e.type == SDL_MOUSEBUTTONDOWN ? WindowEvent::Type::kMouseDown : WindowEvent::Type::kMouseUp;
        w.button = e.button.button == SDL_BUTTON_LEFT ? 1 : e.button.button == SDL_BUTTON_MIDDLE ? 2 : 3;
        w.x = e.button.x;
        w.y = e.button.y;
        SDL_GetWindowSize(m_impl->window, &w.width, &w.height);
        out.push_back(w);
        break;
      case SDL_MOUSEMOTION:
        if (!(e.motion.state & (SDL_BUTTON_LMASK | SDL_BUTTON_RMASK | SDL_BUTTON_MMASK))) break;
        w.type = WindowEvent::Type::kMouseMove;
        w.button = ((e.motion.state & SDL_BUTTON_LMASK) ? 1 : 0) | ((e.motion.state & SDL_BUTTON_RMASK) ? 4 : 0) |
                   ((e.motion.state & SDL_BUTTON_MMASK) ? 2 : 0);
        w.x = e.motion.x;
        w.y = e.motion.y;
        w.dx = e.motion.xrel;
        w.dy = e.motion.yrel;
        SDL_GetWindowSize(m_impl->window, &w.width, &w.height);
        out.push_back(w);
        break;
      case SDL_MOUSEWHEEL:
        w.type = WindowEvent::Type::kWheel;
        w.dx = e.wheel.direction == SDL_MOUSEWHEEL_FLIPPED ? -e.wheel.y : e.wheel.y;
        out.push_back(w);
        break;
      case SDL_WINDOWEVENT:
        if (e.window.event == SDL_WINDOWEVENT_SIZE_CHANGED) {
          w.type = WindowEvent::Type::kResize;
          w.width = e.window.data1;
          w.height = e.window.data2;
          out.push_back(w);
        }
        break;
      default:
        break;
    }
  }
}

void Window::present(const Image& image) {
  Impl& m = *m_impl;
  if (!m.texture || m.texture_w != image.width || m.texture_h != image.height) {
    if (m.texture) SDL_DestroyTexture(m.texture);
    // RGBA32 is R, G, B, A in memory on either endianness: GL_RGBA bytes.
    m.texture = SDL_CreateTexture(m.renderer, SDL_PIXELFORMAT_RGBA32, SDL_TEXTUREACCESS_STREAMING,
                                  image.width, image.height);
    m.texture_w = image.width;
    m.texture_h = image.height;
    if (!m.texture) return;
  }
  SDL_UpdateTexture(m.texture, nullptr, image.rgba.data(), image.width * 4);
  SDL_RenderClear(m.renderer);
  SDL_RenderCopy(m.renderer, m.texture, nullptr, nullptr);
  SDL_RenderPresent(m.renderer);
}

std::string Window::driver() const {
  const char* d = SDL_GetCurrentVideoDriver();
  return d ? d : "?";
}

bool Window::inject_key(Key key, bool down) {
  if (!g_open) return false;
  SDL_Event e{};
  e.type = down ? SDL_KEYDOWN : SDL_KEYUP;
  e.key.state = down ? SDL_PRESSED : SDL_RELEASED;
  e.key.keysym.sym = code_of(key);
  e.key.keysym.scancode = SDL_GetScancodeFromKey(e.key.keysym.sym);
  return SDL_PushEvent(&e) == 1;
}

bool Window::is_open() { return g_open; }

unsigned long Window::x11_id() const { return m_impl->x11_window; }

unsigned long Window::open_x11_id() { return g_x11_window; }

}  // namespace sculpt
