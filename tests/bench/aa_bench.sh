#!/usr/bin/env bash
# The anti-aliasing benchmark (docs/benchmarks.md, "Anti-aliasing"): the draw
# time of a 1280x720 frame of the default scene (`sculpt render --repeat`,
# the "draw" of its frame line: the median of the repeats, the skin's build
# not included) with each --antialias of LEVELS (default "1 edge 2": off, the
# edge filter, 2x2 samples a pixel), for the skin and for spheres; the
# variants interleaved in each of RUNS rounds so a shared machine's load
# falls on all alike. Prints each round, then the median of the rounds.
#   tests/bench/aa_bench.sh [BUILD_DIR] [RUNS] [SIZE] [LEVELS]
#   e.g. tests/bench/aa_bench.sh build 5 1280x720 "1 edge 2 3"
set -euo pipefail
build=${1:-build}
runs=${2:-5}
size=${3:-1280x720}
read -r -a levels <<< "${4:-1 edge 2}"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
draw_ms() { sed -n "s/.*draw \([0-9][0-9.]*\).*/\1/p"; }
median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
looks=(skin spheres)
for look in "${looks[@]}"; do for a in "${levels[@]}"; do : > "$out/${look}_$a"; done; done
for ((r = 1; r <= runs; ++r)); do
  line="round $r:"
  for look in "${looks[@]}"; do
    for a in "${levels[@]}"; do
      ms=$("$build/sculpt" render --size "$size" --repeat 20 --draw "$look" --antialias "$a" --out "$out/f.png" | draw_ms)
      echo "$ms" >> "$out/${look}_$a"
      line+="  $look $a $ms"
    done
  done
  echo "$line ms"
done
echo "median draw ms of $runs rounds at $size (--antialias ${levels[*]}):"
for look in "${looks[@]}"; do
  row=""
  for a in "${levels[@]}"; do row+="${row:+ / }$(median < "$out/${look}_$a")"; done
  echo "  $look: $row"
done
