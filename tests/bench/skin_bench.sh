#!/usr/bin/env bash
# The skin benchmark (docs/benchmarks.md, "The skin"): the time to rebuild the
# skin of the default scene (425 material objects) and of the 64-bar scene
# (27,200), as `sculpt render` prints it ("surface" in its frame line: the
# median of --repeat builds), RUNS times each, the two scenes interleaved so a
# shared machine's load falls on both alike. With a second build folder BASE,
# its binary runs beside BUILD's in every round (BUILD, then BASE), so the two
# builds are compared under the same load. Prints each run's medians, then the
# median of the runs.
#   tests/bench/skin_bench.sh [BUILD] [RUNS] [BASE]
set -euo pipefail
build=${1:-build}
runs=${2:-5}
base=${3:-}
here=$(cd "$(dirname "$0")/../.." && pwd)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
surface_ms() { sed -n 's/^frame ms.* surface \([0-9.]*\).*/\1/p'; }
median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
one_run() {  # BINARY TAG
  local d b
  d=$("$1" render --size 320x180 --repeat 15 --out "$out/d.png" | surface_ms)
  b=$("$1" render "$here/assets/scenes/bench-64-bars.toml" --size 320x180 --repeat 3 --out "$out/b.png" | surface_ms)
  echo "run $r ($2): default $d ms, 64 bars $b ms"
  echo "$d" >> "$out/default.$2"; echo "$b" >> "$out/bars.$2"
}
tags=(build)
if [[ -n "$base" ]]; then tags+=(base); fi
for t in "${tags[@]}"; do : > "$out/default.$t"; : > "$out/bars.$t"; done
for ((r = 1; r <= runs; ++r)); do
  one_run "$build/sculpt" build
  if [[ -n "$base" ]]; then one_run "$base/sculpt" base; fi
done
for t in "${tags[@]}"; do
  echo "median of $runs runs ($t): default $(median < "$out/default.$t") ms, 64 bars $(median < "$out/bars.$t") ms"
done
