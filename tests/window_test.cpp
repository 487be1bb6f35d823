// The window path: a live session in an SDL window (under Xvfb when there is
// no display and Xvfb is installed, else SDL's offscreen driver), keys
// injected into it with SDL_PushEvent move the selected manipulator, P saves
// a frame that is not blank, and the recorded keys replayed headless give
// the same final state. Exits 77 (skipped) when no window can be opened.
#include "check.h"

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
    sleep_s(0.5);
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
  CHECK(moved.x() > 0.002);
  CHECK(std::abs(moved.y()) < 1e-12 && std::abs(moved.z()) < 1e-12);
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
  stop_xvfb();
  return check_exit_code();
}
