#!/usr/bin/env bash
# Two builds' windows, interleaved (docs/benchmarks.md, "The 10,729-object
# cube in the window"): per round, each build runs the 22^3 clay cube at
# rest, the same cube with tools moving (a key script: tool 2 held Down from
# 0.2 s to 5 s, tool 1 from 5 s to 9 s), and the default scene, at ratio 1,
# one stepper thread, WALL real seconds each; then each build's headless
# frame of the cube (render --repeat 20, the edge filter: drawn anew, and
# with --reuse --orbit 2 where the build has it). Prints ratio, frames a
# second, the median frame and the load average of every run.
#   DISPLAY=:N tests/bench/window_compare.sh BUILD_DIR OTHER_BUILD_DIR [ROUNDS] [WALL]
set -u
a=$(cd "$1" && pwd)/sculpt
b=$(cd "$2" && pwd)/sculpt
rounds=${3:-3}
wall=${4:-8}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
sed -n '/^cube_scene()/,/^}/p' "$(dirname "$0")/session_bench.sh" > "$out/cube.sh"
# shellcheck disable=SC1091
source "$out/cube.sh"
cube_scene 22 > "$out/cube22.toml"
cat > "$out/move.keys" <<'KEYS'
0.2 2 down
0.2 2 up
0.2 down down
5.0 down up
5.0 1 down
5.0 1 up
5.0 down down
9.0 down up
KEYS
cd "$out" || exit 1
win() {  # win LABEL BIN ARGS...
  local label=$1 bin=$2 log
  shift 2
  log=$(timeout 120 "$bin" run "$@" --window --ratio 1 --wall-limit "$wall" --duration 1000 --threads 1 2>&1)
  printf "%-34s ratio %-9s frames/s %-5s median frame %-6s ms  load %s\n" "$label" \
    "$(echo "$log" | awk '/^ratio simulated\/real/ { print $3 }')" \
    "$(echo "$log" | awk '/^frames drawn/ { gsub("\\(", "", $4); print $4 }')" \
    "$(echo "$log" | sed -n 's/.*median frame \([0-9.]*\) ms.*/\1/p')" "$(cut -d' ' -f1 /proc/loadavg)"
}
headless() {  # headless LABEL BIN ARGS...
  local label=$1 bin=$2
  shift 2
  printf "%-34s %s  load %s\n" "$label" \
    "$("$bin" render "$out/cube22.toml" --size 1280x720 --repeat 20 --antialias edge --out "$out/h.png" "$@" 2>&1 |
       grep '^frame ms')" "$(cut -d' ' -f1 /proc/loadavg)"
}
for r in $(seq 1 "$rounds"); do
  echo "--- round $r $(date +%H:%M:%S)"
  for which in a b; do
    bin=$a; [ "$which" = b ] && bin=$b
    win "$which: cube 22^3 at rest" "$bin" "$out/cube22.toml"
  done
  for which in a b; do
    bin=$a; [ "$which" = b ] && bin=$b
    win "$which: cube 22^3, tools moving" "$bin" "$out/cube22.toml" --script "$out/move.keys"
  done
  for which in a b; do
    bin=$a; [ "$which" = b ] && bin=$b
    win "$which: default scene" "$bin"
  done
  for which in a b; do
    bin=$a; [ "$which" = b ] && bin=$b
    headless "$which: render, drawn anew" "$bin"
    if "$bin" render --help 2>&1 | grep -q -- --reuse; then
      headless "$which: render --reuse --orbit 2" "$bin" --reuse --orbit 2
      headless "$which: render --reuse" "$bin" --reuse
    fi
  done
done
