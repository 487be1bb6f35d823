// The window path: a live session in an SDL window (under Xvfb when there is
// no display and Xvfb is installed, else SDL's offscreen driver), keys
// injected into it with SDL_PushEvent move the selected manipulator, P saves
// a frame that is not blank, and the recorded keys replayed headless give
// the same final state. Then, with real X events (xdotool under the X
// display): holding Right for a second moves the selected tool right on
// screen at the set speed in real seconds, whatever ratio the machine
// achieves, and the replay of that session is exact; Ctrl+Z puts the tool
// back; a left press on the bar's free end dragged down the screen pulls the
// picked object toward the cursor. Exits 77 (skipped) when no window can be
// opened.
#include "check.h"

#include <sculpt/camera.h>
#include <sculpt/draw_scene.h>
#include <sculpt/key_script.h>
#include <sculpt/manipulator.h>
#include <sculpt/png_file.h>
#include <sculpt/scene_loader.h>

#include "session.h"
#include "session_core.h"
#include "window.h"

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

using namespace sculpt;

namespace {

pid_t g_xvfb = -1;

bool on_path(const char* name) {
  const char* path = std::getenv("PATH");
  if (!path) return false;
  std::string p = path;
  std::size_t start = 0;
  while (start <= p.size()) {
    const std::size_t end = p.find(':', start);
    const std::string dir = p.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (access((dir + "/" + name).c_str(), X_OK) == 0) return true;
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return false;
}

// A display for SDL: the one there is, an Xvfb of our own, or none (offscreen).
std::string choose_display() {
  if (std::getenv("DISPLAY") && *std::getenv("DISPLAY")) return std::string("x11 on ") + std::getenv("DISPLAY");
  if (on_path("Xvfb")) {
    for (int n = 87; n < 97; ++n) {
      const std::string sock = "/tmp/.X11-unix/X" + std::to_string(n);
      struct stat st;
      if (stat(sock.c_str(), &st) == 0) continue;  // taken
      const std::string display = ":" + std::to_string(n);
      g_xvfb = fork();
      if (g_xvfb == 0) {
        // -noreset: without it the server resets whenever its last client
        // leaves (between two sessions), refusing connections meanwhile.
        execlp("Xvfb", "Xvfb", display.c_str(), "-screen", "0", "1280x800x24", "-nolisten", "tcp", "-noreset",
               static_cast<char*>(nullptr));
        _exit(127);
      }
      for (int i = 0; i < 100 && stat(sock.c_str(), &st) != 0; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
      if (stat(sock.c_str(), &st) == 0) {
        setenv("DISPLAY", display.c_str(), 1);
        unsetenv("SDL_VIDEODRIVER");
        return "Xvfb " + display;
      }
      kill(g_xvfb, SIGTERM);
      waitpid(g_xvfb, nullptr, 0);
      g_xvfb = -1;
      break;
    }
  }
  setenv("SDL_VIDEODRIVER", "offscreen", 1);
  return "SDL offscreen driver";
}

void stop_xvfb() {
  if (g_xvfb > 0) {
    kill(g_xvfb, SIGTERM);
    waitpid(g_xvfb, nullptr, 0);
    g_xvfb = -1;
  }
}

void sleep_s(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

// Runs an xdotool command on the session's X window, whose id the session's
// Window gives (WIN in `args` stands for it); false when it failed. No search
// by name: under load a search for the window once found it before it was
// mapped (windowfocus --sync then waited for ever), and once found nothing
// for 40 s, because the window had opened on SDL's offscreen driver (Xvfb
// resets when its last client leaves, and X11 failed to start meanwhile;
// Window now insists on X11 when DISPLAY is set, and the test's own Xvfb runs
// with -noreset). Bounded in time all the same: a command is stopped after
// 20 s and one that timed out is tried once more.
bool xdotool(unsigned long window, std::string args) {
  const std::string id = std::to_string(window);
  for (std::size_t at = args.find("WIN"); at != std::string::npos; at = args.find("WIN", at + id.size())) {
    args.replace(at, 3, id);
  }
  const std::string cmd = "timeout -k 2 20 xdotool " + args + " >/dev/null 2>&1";
  for (int attempt = 0; attempt < 2; ++attempt) {
    const int status = std::system(cmd.c_str());
    if (status == 0) return true;
    if (!(WIFEXITED(status) && WEXITSTATUS(status) == 124)) return false;
    std::printf("xdotool timed out after 20 s (attempt %d): %s\n", attempt + 1, args.c_str());
  }
  return false;
}

// Runs a live session while another thread, once the window is open on X11
// and has drawn its first frames, runs each xdotool command 0.3 s apart,
// then Esc.
int play_in_window(const World& start, const SessionOptions& o, const std::vector<std::string>& commands, bool& ok,
                   World* final_world = nullptr) {
  std::thread typist([&] {
    for (int i = 0; i < 600 && !Window::is_open(); ++i) sleep_s(0.05);
    const unsigned long window = Window::open_x11_id();
    if (window == 0) {
      std::printf("the session's window is %s\n", Window::is_open() ? "not an X window (SDL chose another video driver)"
                                                                     : "not open after 30 s");
      ok = false;
      Window::inject_key(Key::kEscape, true);
      return;
    }
    sleep_s(1.0);
    for (const std::string& c : commands) {
      ok = xdotool(window, c) && ok;
      sleep_s(0.3);
    }
    if (!xdotool(window, "windowfocus --sync WIN key Escape")) {
      ok = false;
      Window::inject_key(Key::kEscape, true);  // the session ends (and the test fails) rather than hang
    }
  });
  const int status = run_session(start, o, final_world);
  typist.join();
  return status;
}

// Real X key events into a live window at ratio 1: holding Right for about a
// second moves tool 1 right on screen by kManipulatorSpeed per real second
// (within 10%), whatever ratio the machine achieves; the recorded session
// replays to the same state; a second session's Ctrl+Z brings the tool back.
void test_real_x_events(const World& start) {
  SessionOptions o;
  o.window = true;
  o.ratio = 1.0;
  o.width = 640;
  o.height = 360;
  o.record_path = "window_test_x.keys";
  o.quiet = true;
  // One xdotool process holds the key for exactly a second (its own sleep
  // between the two XTest events), whatever the load on the machine.
  const double held = 1.0;
  bool ok = true;
  World live;
  const int status =
      play_in_window(start, o, {"windowfocus --sync WIN key 1", "windowfocus --sync WIN keydown Right sleep 1 keyup Right"}, ok, &live);
  CHECK(status == 0);
  CHECK(ok);
  World probe = start;
  const Index first = find_manipulators(probe)[0].members()[0];
  const Vec3 moved = live.objects.position[first] - start.objects.position[first];
  const MoveFrame frame = MoveFrame::of_view(kDefaultAzimuth, kDefaultElevation);
  const double speed = moved.dot(frame.right) / held;
  std::printf("real X events: Right held %.3f s moved tool 1 %.4f m right, %.2g m otherwise: %.4f m per "
              "real s (asked %.4f) at ratio %.3f\n",
              held, moved.dot(frame.right), (moved - moved.dot(frame.right) * frame.right).norm(), speed,
              kManipulatorSpeed, live.time / std::max(1e-9, held + 2.0));
  CHECK_NEAR(speed, kManipulatorSpeed, 0.1 * kManipulatorSpeed);
  CHECK((moved - moved.dot(frame.right) * frame.right).norm() < 1e-6);
  // On screen: right, not up or down.
  Camera camera;
  camera.target = Vec3(0.1, 0.0, 0.1);
  camera.distance = 0.5;
  const auto a = camera.project(start.objects.position[first], 640, 360);
  const auto b = camera.project(live.objects.position[first], 640, 360);
  CHECK(a && b && b->x - a->x > 5.0 && std::abs(b->y - a->y) < 0.05 * (b->x - a->x));

  SessionOptions r;
  r.window = false;
  r.ratio = 0.0;
  r.threads = 2;
  r.quiet = true;
  r.script = read_key_script("window_test_x.keys");
  World replay;
  CHECK(run_session(start, r, &replay) == 0);
  CHECK(state_hash(replay) == state_hash(live));
  // The tool's pacing records few speed commands: at most one each 50 ms of
  // real time while the key is held and one each 250 ms otherwise, plus the
  // ones a big change forces (the move's start); not one every few
  // milliseconds (the session's loop wakes every 2 ms).
  int speed_lines = 0;
  for (const KeyEvent& e : r.script->events) speed_lines += e.key == Key::kSpeed ? 1 : 0;
  const double session_wall = live.time;  // at ratio 1, at most the wall time
  std::printf("the record holds %d speed commands over %.2f s\n", speed_lines, session_wall);
  CHECK(speed_lines <= 1.0 / 0.05 * held + session_wall / 0.25 + 10);

  // Ctrl+Z after a move: the tool is back where it was.
  o.record_path.clear();
  World undone;
  CHECK(play_in_window(start, o, {"windowfocus --sync WIN keydown Left sleep 0.4 keyup Left", "windowfocus --sync WIN key ctrl+z"}, ok,
                       &undone) == 0);
  CHECK(ok);
  std::printf("after Left and Ctrl+Z tool 1 is %.3g m from its start\n",
              (undone.objects.position[first] - start.objects.position[first]).norm());
  CHECK(undone.objects.position[first] == start.objects.position[first]);
}

// Real X mouse events: a left press on the bar's free end, dragged down the
// screen and held, pulls the picked object toward the cursor (a spring from
// the cursor). The session ends with the button still down, so the final
// state is the pulled one; its recorded grab and pulls replay headless to
// the same state.
void test_mouse_drag(const World& start) {
  const int w = 640, h = 360;
  // The window's first view: fit_camera of the scene's bounds (View::render).
  const Camera camera = fit_camera(world_bounds(start), static_cast<double>(w) / h);
  // The free end: the centre of the bar's +x face.
  const ObjectStore& obj = start.objects;
  Index end = kNoIndex;
  double best = -1e9;
  for (Index i = 0; i < obj.size(); ++i) {
    if (obj.inv_mass[i] <= 0.0 || obj.group[i] != kNoGroup) continue;
    const double score = obj.position[i].x() - 0.1 * (std::abs(obj.position[i].y()) + std::abs(obj.position[i].z() - 0.1));
    if (score > best) best = score, end = i;
  }
  const auto at = camera.project(obj.position[end], w, h);
  CHECK(at.has_value());
  if (!at) return;
  const int x0 = static_cast<int>(std::lround(at->x)), y0 = static_cast<int>(std::lround(at->y));
  const int drop = 50;  // pixels down the screen
  std::string drag = "windowfocus --sync WIN mousemove --window WIN " + std::to_string(x0) + " " + std::to_string(y0) +
                     " sleep 0.2 mousedown 1";
  for (int k = 1; k <= 10; ++k) {
    drag += " sleep 0.05 mousemove --window WIN " + std::to_string(x0) + " " + std::to_string(y0 + drop * k / 10);
  }
  drag += " sleep 1.5";  // held there; Esc follows with the button still down

  SessionOptions o;
  o.window = true;
  o.ratio = 1.0;
  o.width = w;
  o.height = h;
  o.record_path = "window_test_drag.keys";
  o.quiet = true;
  bool ok = true;
  World live;
  const int status = play_in_window(start, o, {drag}, ok, &live);
  std::system("xdotool mouseup 1 >/dev/null 2>&1");
  CHECK(status == 0);
  CHECK(ok);

  // The recorded grab: which object the press picked, and where the cursor pulled it.
  const KeyScript record = read_key_script("window_test_drag.keys");
  Index grabbed = kNoIndex;
  Vec3 target = Vec3::Zero(), p0 = Vec3::Zero();  // the cursor's last point; the object when grabbed
  int pulls = 0;
  for (const KeyEvent& e : record.events) {
    if (e.key == Key::kGrab) grabbed = static_cast<Index>(e.values[0]), p0 = Vec3(e.values[1], e.values[2], e.values[3]);
    if (e.key == Key::kPull) target = Vec3(e.values[0], e.values[1], e.values[2]), ++pulls;
  }
  std::printf("mouse drag: pressed at (%d, %d) on object %u, grabbed %d, %d pulls\n", x0, y0,
              static_cast<unsigned>(end), grabbed == kNoIndex ? -1 : static_cast<int>(grabbed), pulls);
  CHECK(grabbed != kNoIndex && pulls > 0);
  if (grabbed == kNoIndex || grabbed >= obj.size() || pulls == 0) return;
  // A bar object at the free end (within two spacings of the end face).
  CHECK(obj.inv_mass[grabbed] > 0.0 && obj.group[grabbed] == kNoGroup);
  CHECK(obj.position[grabbed].x() > obj.position[end].x() - 0.021);
  // (The bar has sagged under gravity since the start: p0 is where it was at the press.)
  const Vec3 p1 = live.objects.position[grabbed];
  const auto s0 = camera.project(p0, w, h), s1 = camera.project(p1, w, h), st = camera.project(target, w, h);
  std::printf("mouse drag: object %u from %.4f %.4f %.4f to %.4f %.4f %.4f m; cursor's point %.4f %.4f %.4f m; "
              "%.4f m from it at the start, %.4f m at the end; on screen %.1f px down (cursor %.1f px)\n",
              static_cast<unsigned>(grabbed), p0.x(), p0.y(), p0.z(), p1.x(), p1.y(), p1.z(), target.x(), target.y(),
              target.z(), (target - p0).norm(), (target - p1).norm(), s1 ? s1->y - s0->y : 0.0,
              st ? st->y - s0->y : 0.0);
  // The pull target is where the cursor went: down the screen by about the drag.
  CHECK(st && s0 && std::abs((st->y - s0->y) - drop) < 10.0 && std::abs(st->x - s0->x) < 10.0);
  // The object followed the cursor: against the same session without the
  // drag (the record without its grab and pulls, replayed headless: the bar
  // sags under gravity either way), it ended nearer the cursor's point and
  // lower on the screen.
  KeyScript undragged = record;
  std::erase_if(undragged.events, [](const KeyEvent& e) {
    return e.key == Key::kGrab || e.key == Key::kPull || e.key == Key::kRelease;
  });
  SessionOptions u;
  u.window = false;
  u.ratio = 0.0;
  u.quiet = true;
  u.script = undragged;
  World still;
  CHECK(run_session(start, u, &still) == 0);
  const Vec3 p2 = still.objects.position[grabbed];
  const auto s2 = camera.project(p2, w, h);
  std::printf("mouse drag: without the drag object %u ends at %.4f %.4f %.4f m, %.4f m from the cursor's point, "
              "%.1f px lower on screen than with it\n",
              static_cast<unsigned>(grabbed), p2.x(), p2.y(), p2.z(), (target - p2).norm(),
              s1 && s2 ? s1->y - s2->y : 0.0);
  CHECK((target - p1).norm() < (target - p2).norm() - 0.003);
  CHECK(s1 && s2 && s1->y - s2->y > 5.0);

  // The recorded session (grab, pulls, the end with the spring on) replays exactly.
  SessionOptions r;
  r.window = false;
  r.ratio = 0.0;
  r.quiet = true;
  r.script = record;
  World replay;
  CHECK(run_session(start, r, &replay) == 0);
  CHECK(state_hash(replay) == state_hash(live));
}

// The trace follows the first key (1, pressed) to the screen, in order: the
// window thread got it, the simulation applied it at a boundary and stepped
// with it, handed the state over, the render thread drew it, the window
// showed it.
void check_trace(const char* path) {
  std::FILE* f = std::fopen(path, "r");
  CHECK(f != nullptr);
  if (!f) return;
  const char* stages[] = {"key", "apply", "step", "stepped", "publish", "render", "drawn", "present", "shown"};
  std::size_t stage = 0;
  double t = 0.0, last = 0.0;
  char name[32];
  unsigned long long a = 0, b = 0;
  while (stage < std::size(stages) && std::fscanf(f, "%lf %31s %llu %llu", &t, name, &a, &b) == 4) {
    // key and apply name the key (1: the first); the others carry the keys applied so far (in b, for
    // the snapshot's stages) or the key stepped with (a).
    const std::string n = name;
    const unsigned long long keys = n == "key" || n == "apply" || n == "step" || n == "stepped" ? a : b;
    if (n == stages[stage] && keys >= 1 && t >= last) {
      last = t;
      ++stage;
    }
  }
  std::fclose(f);
  std::printf("trace: %zu of %zu stages of the first key found in order\n", stage, std::size(stages));
  CHECK(stage == std::size(stages));
}

}  // namespace

int main() {
  const std::string display = choose_display();
  std::printf("display: %s\n", display.c_str());
  std::remove("window_test_shot-000.png");

  const World start = load_default_scene();
  SessionOptions o;
  o.window = true;
  o.ratio = 1.0;
  o.threads = 1;
  o.width = 640;
  o.height = 360;
  o.record_path = "window_test.keys";
  o.shot_prefix = "window_test_shot";
  o.quiet = true;

  // The latency trace (SCULPT_TRACE, docs/sessions.md) of this session.
  std::remove("window_test_trace.txt");
  setenv("SCULPT_TRACE", "window_test_trace.txt", 1);
  bool injected = true;
  std::thread injector([&] {
    for (int i = 0; i < 200 && !Window::is_open(); ++i) sleep_s(0.05);
    sleep_s(1.5);  // past the first frames (shaders compile)
    const auto key = [&](Key k, bool down) { injected = Window::inject_key(k, down) && injected; };
    key(Key::k1, true);
    key(Key::k1, false);
    key(Key::kShift, true);
    key(Key::kRight, true);
    sleep_s(0.6);
    key(Key::kRight, false);
    key(Key::kShift, false);
    key(Key::kP, true);
    key(Key::kP, false);
    sleep_s(0.4);
    key(Key::kEscape, true);
    // Should the window have closed already (or never opened), nothing is waiting.
  });
  World live;
  const int status = run_session(start, o, &live);
  injector.join();
  if (status == 3) {
    stop_xvfb();
    std::printf("skipped: no window could be opened\n");
    return 77;
  }
  CHECK(status == 0);
  CHECK(injected);
  unsetenv("SCULPT_TRACE");
  check_trace("window_test_trace.txt");

  World probe = start;
  const std::vector<Manipulator> m0 = find_manipulators(probe);
  const Index first = m0[0].members()[0];
  const Vec3 moved = live.objects.position[first] - start.objects.position[first];
  std::printf("manipulator 1 moved %.4f %.4f %.4f m in %.3f simulated s\n", moved.x(), moved.y(), moved.z(),
              live.time);
  // Right moves along the view's right: in the default view (azimuth 60
  // degrees), -x and +y, horizontal.
  const Vec3 right = MoveFrame::of_view(kDefaultAzimuth, kDefaultElevation).right;
  CHECK(moved.dot(right) > 0.002);
  CHECK((moved - moved.dot(right) * right).norm() < 1e-9 * moved.norm() + 1e-12);
  // The others did not move.
  const Index other = m0[1].members()[0];
  CHECK((live.objects.position[other] - start.objects.position[other]).norm() == 0.0);

  // The saved frame is a picture, not a blank (a GL context captured by SDL gives black).
  try {
    const Image shot = read_png("window_test_shot-000.png");
    CHECK(shot.width == 640 && shot.height == 360);
    int distinct = 0;
    const Rgba8 corner = shot.at(0, shot.height - 1);
    for (int y = 0; y < shot.height; y += 7)
      for (int x = 0; x < shot.width; x += 7)
        if (shot.at(x, y) != corner) ++distinct;
    std::printf("shot: %d of %d samples differ from the corner\n", distinct, (640 / 7 + 1) * (360 / 7 + 1));
    CHECK(distinct > 500);
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    CHECK(false);
  }

  // Replaying the recorded keys headless gives the same final state.
  SessionOptions r;
  r.window = false;
  r.ratio = 0.0;
  r.threads = 2;
  r.quiet = true;
  r.script = read_key_script("window_test.keys");
  r.shot_prefix = "window_test_replay";
  for (auto it = r.script->events.begin(); it != r.script->events.end();) {
    it = it->key == Key::kP ? r.script->events.erase(it) : it + 1;
  }
  World replay;
  CHECK(run_session(start, r, &replay) == 0);
  CHECK(replay.step_count == live.step_count);
  CHECK(state_hash(replay) == state_hash(live));

  if (g_xvfb > 0 || display.rfind("x11", 0) == 0) {
    if (on_path("xdotool")) {
      test_real_x_events(start);
      test_mouse_drag(start);
    } else {
      std::printf("xdotool is not installed: the real-X-event checks did not run\n");
      CHECK(std::getenv("CI") == nullptr);  // CI installs it (.ci/run)
    }
  }
  stop_xvfb();
  return check_exit_code();
}
