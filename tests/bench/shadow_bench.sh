#!/usr/bin/env bash
# The shadows' cost (docs/benchmarks.md, "Tool shadows"): `--shadows on`
# against `off`, interleaved in each of RUNS rounds so a shared machine's load
# falls on both alike. Per round: the draw time of a frame of the default
# scene (`sculpt render --repeat 20`, the "draw" of its frame line: the median
# of the repeats, the skin's build not included) for the skin and for
# spheres, with the edge filter and with 2x2 samples; then, when DISPLAY is
# set, the window's frames a second and median frame over WINDOW_S seconds
# (`sculpt --window-size SIZE --wall-limit WINDOW_S`, its default anti-aliasing).
# Prints each round, then the medians.
#   tests/bench/shadow_bench.sh [BUILD_DIR] [RUNS] [SIZE] [WINDOW_S]
#   e.g. DISPLAY=:79 tests/bench/shadow_bench.sh build 5 1280x720 8
set -euo pipefail
build=$(cd "${1:-build}" && pwd)
runs=${2:-5}
size=${3:-1280x720}
window_s=${4:-8}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
cd "$out"  # sessions write their logs into the current folder
draw_ms() { sed -n "s/.*draw \([0-9][0-9.]*\).*/\1/p"; }
median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
keys=()
for look in skin spheres; do for a in edge 2; do for s in on off; do keys+=("$look-$a-$s"); done; done; done
for ((r = 1; r <= runs; ++r)); do
  line="round $r:"
  for k in "${keys[@]}"; do
    IFS=- read -r look a s <<< "$k"
    ms=$("$build/sculpt" render --size "$size" --repeat 20 --draw "$look" --antialias "$a" --shadows "$s" --out "$out/f.png" | draw_ms)
    echo "$ms" >> "$out/$k"
    line+="  $k $ms"
  done
  if [[ -n "${DISPLAY:-}" ]]; then
    for s in on off; do
      w=$("$build/sculpt" --window-size "$size" --wall-limit "$window_s" --shadows "$s" 2>&1 | grep "frames drawn")
      fps=$(sed -n 's/.*(\([0-9.]*\) a second; median frame \([0-9.]*\) ms).*/\1/p' <<< "$w")
      frame=$(sed -n 's/.*(\([0-9.]*\) a second; median frame \([0-9.]*\) ms).*/\2/p' <<< "$w")
      echo "$fps" >> "$out/window-fps-$s"
      echo "$frame" >> "$out/window-frame-$s"
      line+="  window-$s ${fps} fps ${frame} ms"
    done
  fi
  echo "$line"
done
echo "medians of $runs rounds at $size (draw ms; --shadows on / off):"
for look in skin spheres; do for a in edge 2; do
  echo "  $look --antialias $a: $(median < "$out/$look-$a-on") / $(median < "$out/$look-$a-off")"
done; done
if [[ -n "${DISPLAY:-}" ]]; then
  echo "  window: $(median < "$out/window-fps-on") / $(median < "$out/window-fps-off") frames a second," \
       "median frame $(median < "$out/window-frame-on") / $(median < "$out/window-frame-off") ms"
fi
