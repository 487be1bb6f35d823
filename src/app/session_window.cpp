// A session in a window (live_session.h): the window thread, which polls
// input (keys, the mouse's picks and grabs, the camera) and presents, and the
// render thread, which draws the newest snapshot.
#include "live_session.h"
#include "window.h"

#include <sculpt/errors.h>
#include <sculpt/manipulator.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <thread>

namespace sculpt {

// The window thread only polls input and presents finished images, so a key
// reaches the simulation within a few milliseconds however long a frame
// takes to draw; a render thread of its own (with its own OSMesa context)
// draws the newest snapshot. The view (camera, colouring) and the snapshot
// it drew are shared under m_view_mutex: the render thread holds it while
// drawing, the window thread while the mouse picks or orbits.
void LiveSession::render_loop(View& view) {
  SessionFrame front_local;
  std::vector<KeyEvent> view_events;
  RateMeter updates;
  std::uint64_t shown_serial = 0;
  bool shot_pending = false;
  // At most --max-fps frames a second; a snapshot that carries a key's
  // effect (publish's urgent one) is drawn as soon as it comes, ahead of its
  // turn (FramePacer).
  FramePacer pacer(1.0 / std::max(1.0, m_options.max_frames_per_second));
  pacer.start(wall());
  while (!m_quit) {
    {
      std::unique_lock<std::mutex> lock(m_frame_mutex);
      const auto due = m_start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(pacer.due()));
      m_frame_wake.wait_until(lock, due, [&] { return m_quit || pacer.ready(wall(), m_urgent); });
    }
    if (m_quit) break;
    pacer.begin(wall());
    {
      std::lock_guard<std::mutex> view_lock(m_view_mutex);
      {
        std::lock_guard<std::mutex> lock(m_frame_mutex);
        if (m_fresh) {
          std::swap(m_front, m_middle);
          m_fresh = false;
          m_have_frame = true;
        }
        m_urgent = false;
        view_events.swap(m_view_out);
      }
      for (const KeyEvent& e : view_events) {
        if (e.key == Key::kP && e.down) {
          shot_pending = true;
        } else if (SessionOutputs::writes_file(e)) {
          if (m_have_frame) m_outputs.write_file(e, m_front.world, m_front.time_step);
        } else {
          view.handle_key(e.key, e.down);
        }
      }
      view_events.clear();
      if (m_have_frame) {
        if (m_front.serial != shown_serial) {
          updates.add(wall(), 1.0);
          shown_serial = m_front.serial;
          ++m_updates_shown;
        }
        try {
          const double f0 = wall();
          m_trace.event("render", m_front.serial, m_front.keys);
          const Image& image = view.render(m_front, updates.rate(wall()));
          m_trace.event("drawn", m_front.serial, m_front.keys);
          {
            std::lock_guard<std::mutex> lock(m_present_mutex);
            m_present = image;
            m_present_fresh = true;
            m_present_serial = m_front.serial;
            m_present_keys = m_front.keys;
          }
          m_present_wake.notify_one();
          note_camera(view);
          m_frame_times.push_back(wall() - f0);
          m_phases.add(view.last_phases());
          ++m_frames_drawn;
          if (shot_pending) m_outputs.save_shot(image, m_front.world.time);
          shot_pending = false;
        } catch (const RenderError& e) {
          fail(e.what());
        }
      }
    }
  }
}

void LiveSession::note_camera(const View& view) {
  std::lock_guard<std::mutex> lock(m_angles_mutex);
  m_azimuth = view.camera().azimuth;
  m_elevation = view.camera().elevation;
}

void LiveSession::window_loop(Window& window) {
  View view(m_options.width, m_options.height);
  set_up(view, true);
  const char* pass_times = std::getenv("SCULPT_PASS_TIMES");
  m_pass_times = pass_times && *pass_times && std::string(pass_times) != "0";
  view.set_pass_timing(m_pass_times);
  note_camera(view);
  std::vector<WindowEvent> events;
  Image shown;  // the image on screen (m_present's other buffer)
  const auto send = [this](const KeyEvent& e, bool keyboard = false) {
    std::lock_guard<std::mutex> lock(m_in_mutex);
    m_in.push_back(LiveInput{e, keyboard});
    m_has_in = true;
    if (keyboard) {
      m_in_keyboard = true;
      m_in_wake.notify_one();
      m_trace.event("key", ++m_keys_sent, e.down);
    }
  };
  // The mouse: a left press on an object picks it; dragged more than a few
  // pixels it becomes a grab (a spring to the cursor, or the tool follows);
  // released without a drag on a tool, it selects the tool. A left press on
  // nothing, or a right drag, orbits the camera. Live sessions only: a
  // script plays its own grabs.
  enum class Drag { kNone, kCamera, kPending, kGrab } drag = Drag::kNone;
  Index picked = kNoIndex;
  Vec3 hit = Vec3::Zero(), picked_center = Vec3::Zero();
  double press_x = 0.0, press_y = 0.0;
  const auto mouse = [&](const WindowEvent& e) {
    std::lock_guard<std::mutex> view_lock(m_view_mutex);
    const SessionFrame& front = m_front;
    const double sx = e.width > 0 ? static_cast<double>(view.width()) / e.width : 1.0;
    const double sy = e.height > 0 ? static_cast<double>(view.height()) / e.height : 1.0;
    const double x = e.x * sx, y = e.y * sy;
    if (e.type == WindowEvent::Type::kMouseDown) {
      drag = Drag::kCamera;
      if (e.button == 1 && m_have_frame && !m_options.script) {
        picked = view.pick(front.world, x, y, hit);
        const bool movable = picked != kNoIndex && (front.world.objects.inv_mass[picked] > 0.0 ||
                                                    front.world.objects.group[picked] != kNoGroup);
        if (movable) {
          drag = Drag::kPending;
          picked_center = front.world.objects.position[picked];
          press_x = x;
          press_y = y;
        }
      }
    } else if (e.type == WindowEvent::Type::kMouseUp) {
      if (drag == Drag::kGrab) send(KeyEvent{0.0, Key::kRelease, true});
      if (drag == Drag::kPending) {
        // A click on a tool selects it.
        const Index group = front.world.objects.group[picked];
        const std::vector<Index> tool_of_group = manipulator_of_group(front.world);
        const Index m = group < tool_of_group.size() ? tool_of_group[group] : kNoIndex;
        if (m < 3) {  // keys 1, 2, 3 (kNoIndex: no tool)
          const Key k = static_cast<Key>(static_cast<int>(Key::k1) + static_cast<int>(m));
          send(KeyEvent{0.0, k, true});
          send(KeyEvent{0.0, k, false});
        }
      }
      drag = Drag::kNone;
    } else if (drag == Drag::kCamera || (e.button & 4)) {
      view.drag(e.dx, e.dy);
      note_camera(view);
    } else if (drag == Drag::kPending && std::hypot(x - press_x, y - press_y) > 3.0) {
      KeyEvent g{0.0, Key::kGrab, true};
      g.values = {static_cast<double>(picked), picked_center.x(), picked_center.y(), picked_center.z()};
      send(g);
      drag = Drag::kGrab;
    }
    if (drag == Drag::kGrab && e.type == WindowEvent::Type::kMouseMove) {
      const Vec3 target = picked_center + (view.point_on_view_plane(x, y, hit) - hit);
      KeyEvent p{0.0, Key::kPull, true};
      p.values = {target.x(), target.y(), target.z(), 0.0};
      send(p);
    }
  };
  // The arrows move in the view: the camera's angles go to the simulation as
  // `view` commands (recorded) whenever they change. Not while a script plays.
  double sent_azimuth = std::numeric_limits<double>::quiet_NaN(), sent_elevation = sent_azimuth;
  m_window_start = wall();
  std::thread render([&] { render_loop(view); });
  while (!m_quit) {
    events.clear();
    window.poll(events);
    for (const WindowEvent& e : events) {
      switch (e.type) {
        case WindowEvent::Type::kQuit:
          m_quit = true;
          break;
        case WindowEvent::Type::kKey:
          send(KeyEvent{0.0, e.key, e.down}, true);
          break;
        case WindowEvent::Type::kMouseDown:
        case WindowEvent::Type::kMouseUp:
        case WindowEvent::Type::kMouseMove:
          mouse(e);
          break;
        case WindowEvent::Type::kWheel: {
          std::lock_guard<std::mutex> view_lock(m_view_mutex);
          view.wheel(e.dx);
          note_camera(view);
          break;
        }
        case WindowEvent::Type::kResize:
          break;
      }
    }
    if (!m_options.script) {
      // Not under m_view_mutex, which the render thread holds while it draws:
      // this thread would wait a frame's draw (more under load) before it
      // polled the next key or showed the frame just drawn.
      double azimuth, elevation;
      {
        std::lock_guard<std::mutex> lock(m_angles_mutex);
        azimuth = m_azimuth;
        elevation = m_elevation;
      }
      if (azimuth != sent_azimuth || elevation != sent_elevation) {
        sent_azimuth = azimuth;
        sent_elevation = elevation;
        KeyEvent v{0.0, Key::kView, true};
        v.values = {azimuth, elevation, 0.0, 0.0};
        send(v);
      }
    }
    {
      // Input is polled every 2 ms; a frame drawn meanwhile is shown at once.
      // The image is taken (swapped) under the lock and shown after it, so
      // the render thread never waits for SDL's upload to hand over the next.
      std::unique_lock<std::mutex> lock(m_present_mutex);
      m_present_wake.wait_for(lock, std::chrono::milliseconds(2), [&] { return m_present_fresh || m_quit; });
      if (m_present_fresh) {
        std::swap(shown, m_present);
        const std::uint64_t serial = m_present_serial, keys = m_present_keys;
        m_present_fresh = false;
        lock.unlock();
        m_trace.event("present", serial, keys);
        window.present(shown);
        m_trace.event("shown", serial, keys);
      }
    }
  }
  m_frame_wake.notify_all();
  render.join();
  m_window_end = wall();
}

}  // namespace sculpt
