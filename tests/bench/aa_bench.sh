#!/usr/bin/env bash
# The anti-aliasing benchmark (docs/benchmarks.md, "Anti-aliasing"): the draw
# time of a 1280x720 frame of the default scene (`sculpt render --repeat`,
# the "draw" of its frame line: the median of the repeats, the skin's build
# not included) with --antialias 1 (off), 2 (the default: 2x2 samples a
# pixel) and 3, for the skin and for spheres; the variants interleaved in each
# of RUNS rounds so a shared machine's load falls on all alike. Prints each
# round, then the median of the rounds.
#   tests/bench/aa_bench.sh [BUILD_DIR] [RUNS] [SIZE]
set -euo pipefail
build=${1:-build}
runs=${2:-5}
size=${3:-1280x720}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
draw_ms() { sed -n "s/.*draw \([0-9][0-9.]*\).*/\1/p"; }
median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
variants=("skin 1" "skin 2" "skin 3" "spheres 1" "spheres 2" "spheres 3")
for v in "${variants[@]}"; do : > "$out/${v// /_}"; done
for ((r = 1; r <= runs; ++r)); do
  line="round $r:"
  for v in "${variants[@]}"; do
    set -- $v
    ms=$("$build/sculpt" render --size "$size" --repeat 20 --draw "$1" --antialias "$2" --out "$out/f.png" | draw_ms)
    echo "$ms" >> "$out/${v// /_}"
    line+="  $1 x$2 $ms"
  done
  echo "$line ms"
done
echo "median draw ms of $runs rounds at $size (--antialias 1 / 2 / 3):"
for look in skin spheres; do
  echo "  $look: $(median < "$out/${look}_1") / $(median < "$out/${look}_2") / $(median < "$out/${look}_3")"
done
