#!/usr/bin/env bash
# The live-session benchmark (docs/benchmarks.md, "Live sessions"): the
# default scene in a 1280x720 window at ratio 1, then cubes of clay of
# growing size (plus the default scene's three manipulators) at ratio 1 and
# at the paper's ratio 1/10, each for WALL real seconds. Prints, per run, the
# ratio achieved, the frames drawn a second and the updates (new states)
# shown a second.
#   tests/bench/session_bench.sh [BUILD_DIR] [WALL]
# Needs a display: run it under Xvfb (xvfb-run -s "-screen 0 1280x800x24"
# tests/bench/session_bench.sh) or with SDL_VIDEODRIVER=offscreen.
#   tests/bench/session_bench.sh BUILD_DIR WALL CUBE_N   # one cube only (22: the issue's 10,729 objects)
# With SCULPT_PASS_TIMES=1 in the environment each run's log also has the
# median of every phase of the frames (docs/rendering.md, "Where a frame's
# time goes"); they are printed after its row.
set -euo pipefail
build=${1:-build}
wall=${2:-8}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
sculpt="$build/sculpt"

cube_scene() {  # cube_scene N: an N^3 clay cube beside three steel blocks, no gravity
  local n=$1 half
  half=$(awk -v n="$n" 'BEGIN { print (n - 1) * 0.005 }')
  cat <<TOML
[world]
dt = "auto"
dt_safety = 0.8
gravity = [0.0, 0.0, 0.0]
[[material]]
name = "clay"
stiffness = 5000.0
bond_damping = 0.3
drag = 0.001
friction = 0.3
tolerance = 4.0
[[material]]
name = "steel"
density = 8000.0
stiffness = 20000.0
bond_damping = 1.0
tolerance = 0.0
[[block]]
material = "clay"
counts = [$n, $n, $n]
center = [0.0, 0.0, 0.0]
TOML
  for m in 1 2 3; do
    cat <<TOML
[[block]]
material = "steel"
counts = [3, 3, 3]
center = [$(awk -v h="$half" -v m="$m" 'BEGIN { print -h + (m - 1) * h }'), 0.0, $(awk -v h="$half" 'BEGIN { print h + 0.03 }')]
fixed = true
group = "manipulator-$m"
TOML
  done
}

report() {  # report LABEL OBJECTS RATIO_ASKED LOG
  local ratio fps upd
  ratio=$(awk '/^ratio simulated\/real/ { print $3 }' "$4")
  fps=$(awk '/^frames drawn/ { gsub("\\(", "", $4); print $4 }' "$4")
  upd=$(awk '/^frames drawn/ { for (i = 1; i <= NF; ++i) if ($i == "shown:") print $(i + 1) }' "$4")
  printf "%-14s %8s %6s %9s %8s %9s\n" "$1" "$2" "$3" "$ratio" "$fps" "$upd"
}

phases() {  # phases LOG: the frame phases' line, when SCULPT_PASS_TIMES asked for it
  grep '^frame phases' "$1" | sed 's/^/    /' || true
}

printf "%-14s %8s %6s %9s %8s %9s\n" scene objects asked achieved frames/s updates/s
if [ -n "${3:-}" ]; then
  cube_scene "$3" > "$out/cube.toml"
  "$sculpt" run "$out/cube.toml" --window --ratio 1 --wall-limit "$wall" --duration 1000 --threads 1 > "$out/cube.log"
  report "cube $3^3" $(($3 * $3 * $3 + 81)) 1 "$out/cube.log"
  phases "$out/cube.log"
  exit 0
fi
"$sculpt" run --window --ratio 1 --wall-limit "$wall" --duration 1000 --threads 1 > "$out/default.log"
report default 587 1 "$out/default.log"
phases "$out/default.log"
for n in 4 5 6 8 12 16 20 22 24; do  # 22: 10,729 objects, issue 10's 10,000 at ratio 1 and 30 frames a second
  cube_scene "$n" > "$out/cube$n.toml"
  objects=$((n * n * n + 81))
  for r in 1 0.1; do
    "$sculpt" run "$out/cube$n.toml" --window --ratio "$r" --wall-limit "$wall" --duration 1000 \
      --threads 1 > "$out/cube$n-$r.log"
    report "cube $n^3" "$objects" "$r" "$out/cube$n-$r.log"
    phases "$out/cube$n-$r.log"
  done
done
