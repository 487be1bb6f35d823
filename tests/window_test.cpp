// The window path: a live session in an SDL window (under Xvfb when there is
// no display and Xvfb is installed, else SDL's offscreen driver), keys
// injected into it with SDL_PushEvent move the selected manipulator, P saves
// a frame that is not blank, and the recorded keys replayed headless give
// the same final state. Then, with real X events (xdotool under the X
// display): holding Right for a second moves the selected tool right on
// screen at the set speed in real seconds, whatever ratio the machine
// achieves, and the replay of that session is exact; Ctrl+Z puts the tool
// back. Exits 77 (skipped) when no window can be opened.
#include "check.h"

#include <sculpt/camera.h>
#include <sculpt/key_script.h>
#include <sculpt/manipulator.h>
#include <sculpt/png_file.h>
#include <sculpt/scene_loader.h>

#include "session.h"
#include "window.h"

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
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
        execlp("Xvfb", "Xvfb", display.c_str(), "-screen", "0", "1280x800x24", "-nolisten", "tcp",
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

// Runs an xdotool command on the session's window; false when it failed.
bool xdotool(const std::string& args) {
  const std::string cmd = "xdotool search --sync --name '^sculpt$' " + args + " >/dev/null 2>&1";
  return std::system(cmd.c_str()) == 0;
}

// Runs a live session while another thread, once the window is open and has
// drawn its first frames, runs each xdotool command 0.3 s apart, then Esc.
int play_in_window(const World& start, const SessionOptions& o, const std::vector<std::string>& commands, bool& ok,
                   World* final_world = nullptr) {
  std::thread typist([&] {
    for (int i = 0; i < 200 && !Window::is_open(); ++i) sleep_s(0.05);
    sleep_s(1.0);
    for (const std::string& c : commands) {
      ok = xdotool(c) && ok;
      sleep_s(0.3);
    }
    ok = xdotool("key Escape") && ok;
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
      play_in_window(start, o, {"windowfocus --sync key 1", "keydown Right sleep 1 keyup Right"}, ok, &live);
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

  // Ctrl+Z after a move: the tool is back where it was.
  o.record_path.clear();
  World undone;
  CHECK(play_in_window(start, o, {"windowfocus --sync keydown Left sleep 0.4 keyup Left", "key ctrl+z"}, ok,
                       &undone) == 0);
  CHECK(ok);
  std::printf("after Left and Ctrl+Z tool 1 is %.3g m from its start\n",
              (undone.objects.position[first] - start.objects.position[first]).norm());
  CHECK(undone.objects.position[first] == start.objects.position[first]);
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
    } else {
      std::printf("xdotool is not installed: the real-X-event checks did not run\n");
      CHECK(std::getenv("CI") == nullptr);  // CI installs it (.ci/run)
    }
  }
  stop_xvfb();
  return check_exit_code();
}
