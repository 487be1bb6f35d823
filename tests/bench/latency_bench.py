#!/usr/bin/env python3
"""Key-to-motion latency of the window (docs/benchmarks.md, "Key-to-motion latency").

Under an X display (Xvfb), opens `sculpt` (the default scene, its window at
1280x720), finds the selected tool by its outline colour, then PRESSES times:
sends a real key press of Right (or Left, alternately, so the tool stays put)
through XTest, and polls the window's pixels around the tool (XGetImage of
that patch, every millisecond) until the picture there changes: the first
frame on screen that shows the tool moved. Holds the key 0.3 s, releases it,
rests 0.7 s. First, with no key pressed, the same pixels must stay put for a
second (else it stops: a change would not mean motion). Prints each latency
and the median. ctypes only (libX11, libXtst); one poll of the patch takes a
few milliseconds, which bounds the resolution.

    DISPLAY=:9 tests/bench/latency_bench.py [BUILD_DIR] [PRESSES]

With SCULPT_TRACE=FILE in the environment, sculpt writes the times of each
key's way to the screen there (docs/sessions.md, "Latency"), and this script
then prints, for each press, where the time went: the X server to the
window thread, to the simulation's step boundary, the wait for the step
and the step, the hand-over to the render thread, the draw, the present,
and the present to the pixels seen here.
"""
import ctypes
import ctypes.util
import os
import statistics
import subprocess
import sys
import time

build = sys.argv[1] if len(sys.argv) > 1 else "build"
presses = int(sys.argv[2]) if len(sys.argv) > 2 else 10
W, H = 1280, 720

x11 = ctypes.CDLL("libX11.so.6")
xtst = ctypes.CDLL("libXtst.so.6")
x11.XOpenDisplay.restype = ctypes.c_void_p
x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
x11.XDefaultRootWindow.restype = ctypes.c_ulong
x11.XDefaultRootWindow.argtypes = [ctypes.c_void_p]
x11.XGetImage.restype = ctypes.c_void_p
x11.XGetImage.argtypes = [ctypes.c_void_p, ctypes.c_ulong, ctypes.c_int, ctypes.c_int, ctypes.c_uint,
                          ctypes.c_uint, ctypes.c_ulong, ctypes.c_int]
x11.XKeysymToKeycode.restype = ctypes.c_ubyte
x11.XKeysymToKeycode.argtypes = [ctypes.c_void_p, ctypes.c_ulong]
x11.XFlush.argtypes = [ctypes.c_void_p]
x11.XSync.argtypes = [ctypes.c_void_p, ctypes.c_int]
xtst.XTestFakeKeyEvent.argtypes = [ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_ulong]


class XImage(ctypes.Structure):  # the fields up to the data pointer and the row stride
    _fields_ = [("width", ctypes.c_int), ("height", ctypes.c_int), ("xoffset", ctypes.c_int),
                ("format", ctypes.c_int), ("data", ctypes.POINTER(ctypes.c_ubyte)),
                ("byte_order", ctypes.c_int), ("bitmap_unit", ctypes.c_int),
                ("bitmap_bit_order", ctypes.c_int), ("bitmap_pad", ctypes.c_int),
                ("depth", ctypes.c_int), ("bytes_per_line", ctypes.c_int),
                ("bits_per_pixel", ctypes.c_int)]


libc = ctypes.CDLL(ctypes.util.find_library("c"))
display = x11.XOpenDisplay(None)
if not display:
    sys.exit("no X display: run under Xvfb, e.g. DISPLAY=:9")
root = x11.XDefaultRootWindow(display)
ZPIXMAP, ALL_PLANES = 2, 0xFFFFFFFF


def grab(x, y, w, h):
    """The screen's pixels in the rectangle as a list of (r, g, b), rows from the top."""
    p = x11.XGetImage(display, root, x, y, w, h, ALL_PLANES, ZPIXMAP)
    img = ctypes.cast(p, ctypes.POINTER(XImage)).contents
    stride, bpp = img.bytes_per_line, img.bits_per_pixel // 8
    raw = ctypes.string_at(img.data, stride * h)
    libc.free(img.data)
    libc.free(ctypes.c_void_p(p))
    return [(raw[r * stride + c * bpp + 2], raw[r * stride + c * bpp + 1], raw[r * stride + c * bpp])
            for r in range(h) for c in range(w)]


def window_origin():
    out = subprocess.run(["xdotool", "search", "--sync", "--name", "^sculpt$", "getwindowgeometry"],
                         capture_output=True, text=True, check=True).stdout
    pos = out.split("Position:")[1].split()[0]
    x, y = pos.split(",")
    return int(x), int(y)


def trace_report(path, pressed):
    """Where each press's time went, from sculpt's trace (SCULPT_TRACE): the
    first event of each kind after the press that carries its key."""
    events = []  # (time, name, a, b)
    with open(path) as f:
        for line in f:
            t, name, a, b = line.split()
            events.append((float(t), name, int(a), int(b)))
    stages = [("X to window", "key"), ("to boundary", "apply"), ("wait clock", "step"), ("step", "stepped"),
              ("to publish", "publish"), ("wait render", "render"), ("draw", "drawn"), ("to present", "present"),
              ("present", "shown")]
    rows = []
    for t_send, t_press, t_seen in pressed:  # the window may have the key before XSync returns here
        key = next((e for e in events if e[1] == "key" and e[0] >= t_send and e[3] == 1), None)
        if key is None or t_seen is None:
            continue
        k = key[2]
        row, prev = [], t_press
        for _, name in stages:
            if name == "key":
                e = key
            elif name in ("apply",):
                e = next((e for e in events if e[1] == name and e[2] == k), None)
            elif name in ("step", "stepped"):
                e = next((e for e in events if e[1] == name and e[2] >= k and e[0] >= prev), None)
            else:
                e = next((e for e in events if e[1] == name and e[3] >= k and e[0] >= prev), None)
            if e is None:
                break
            row.append(e[0] - prev)
            prev = e[0]
        if len(row) != len(stages):
            continue
        shown = [e for e in events if e[1] == "shown" and e[3] >= k and e[0] <= t_seen]
        row.append(t_seen - prev)
        row.append(len(shown))  # frames with the key's effect shown before the change was seen
        rows.append(row)
    if not rows:
        print("trace: no press found in", path)
        return
    names = [n for n, _ in stages] + ["to seen"]
    print("trace, ms a stage (" + str(len(rows)) + " presses; 'frames': frames with the key shown until seen):")
    print("  " + "  ".join(f"{n:>11}" for n in names) + "  frames")
    for r in rows:
        print("  " + "  ".join(f"{1e3 * v:11.1f}" for v in r[:-1]) + f"  {r[-1]:6d}")
    med = [statistics.median(r[i] for r in rows) for i in range(len(names))]
    print("  " + "  ".join(f"{1e3 * v:11.1f}" for v in med) + "  (medians)")


pressed = []  # (times the press was sent and synced, time its motion was seen or None), monotonic clock
app = subprocess.Popen([os.path.join(build, "sculpt"), "--window-size", f"{W}x{H}", "--quiet"])
try:
    time.sleep(1.0)
    ox, oy = window_origin()
    subprocess.run(["xdotool", "search", "--name", "^sculpt$", "windowfocus", "--sync"], check=True)
    time.sleep(3.0)  # shaders compiled, the first skin built
    # The selected tool: the bounding box of its outline's colour (sRGB 250 215 60).
    full = grab(ox, oy, W, H)
    pts = [(i % W, i // W) for i, (r, g, b) in enumerate(full)
           if abs(r - 250) + abs(g - 215) + abs(b - 60) < 30 and i // W > 150]
    if not pts:
        sys.exit("no selected tool found in the window")
    x0, x1 = min(p[0] for p in pts), max(p[0] for p in pts)
    y0, y1 = min(p[1] for p in pts), max(p[1] for p in pts)
    px, py, pw, ph = ox + x0, oy + y0, x1 - x0 + 1, min(y1 - y0 + 1, 120)
    print(f"tool outline at {x0}..{x1} x {y0}..{y1} in the window; watching {pw}x{ph} pixels")
    def changed(base, now):
        return sum(1 for a, b in zip(base, now) if abs(a[0] - b[0]) + abs(a[1] - b[1]) + abs(a[2] - b[2]) > 60)

    # Control: with no key pressed the watched pixels must stay put (else a
    # change would not mean motion).
    base = grab(px, py, pw, ph)
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < 1.0:
        if changed(base, grab(px, py, pw, ph)) >= 10:
            sys.exit("the watched pixels change with no key pressed: no measurement")
        time.sleep(0.001)
    keys = [x11.XKeysymToKeycode(display, 0xFF53), x11.XKeysymToKeycode(display, 0xFF51)]  # Right, Left
    latencies = []
    for n in range(presses):
        base = grab(px, py, pw, ph)
        code = keys[n % 2]
        t_send = time.perf_counter()
        xtst.XTestFakeKeyEvent(display, code, 1, 0)
        x11.XSync(display, 0)
        t0 = time.perf_counter()
        seen = None
        while time.perf_counter() - t0 < 2.0:
            if changed(base, grab(px, py, pw, ph)) >= 10:
                seen = time.perf_counter() - t0
                break
            time.sleep(0.001)
        time.sleep(max(0.0, 0.3 - (time.perf_counter() - t0)))
        xtst.XTestFakeKeyEvent(display, code, 0, 0)
        x11.XSync(display, 0)
        print(f"press {n + 1}: {'Right' if n % 2 == 0 else 'Left'}: "
              + (f"{1e3 * seen:.0f} ms" if seen is not None else "no motion seen in 2 s"))
        pressed.append((t_send, t0, None if seen is None else t0 + seen))
        if seen is not None:
            latencies.append(seen)
        time.sleep(0.7)
    if latencies:
        print(f"median key-to-motion latency of {len(latencies)} presses: {1e3 * statistics.median(latencies):.0f} ms "
              f"(min {1e3 * min(latencies):.0f}, max {1e3 * max(latencies):.0f})")
finally:
    subprocess.run(["xdotool", "search", "--name", "^sculpt$", "key", "Escape"], capture_output=True)
    try:
        app.wait(timeout=5)
    except subprocess.TimeoutExpired:
        app.terminate()
if os.environ.get("SCULPT_TRACE"):  # written out when sculpt ends
    trace_report(os.environ["SCULPT_TRACE"], pressed)
