#!/usr/bin/env bash
# The skin benchmark (docs/benchmarks.md, "The skin"): the time to rebuild the
# skin of the default scene (425 material objects) and of the 64-bar scene
# (27,200), as `sculpt render` prints it ("surface" in its frame line: the
# median of --repeat builds), RUNS times each, the two scenes interleaved so a
# shared machine's load falls on both alike. Prints each run's median, then
# the median of the runs.
#   tests/bench/skin_bench.sh [BUILD_DIR] [RUNS]
set -euo pipefail
build=${1:-build}
runs=${2:-5}
here=$(cd "$(dirname "$0")/../.." && pwd)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
surface_ms() { sed -n 's/.*surface \([0-9.]*\).*/\1/p'; }
median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
: > "$out/default"; : > "$out/bars"
for ((r = 1; r <= runs; ++r)); do
  d=$("$build/sculpt" render --size 320x180 --repeat 15 --out "$out/d.png" | surface_ms)
  b=$("$build/sculpt" render "$here/assets/scenes/bench-64-bars.toml" --size 320x180 --repeat 3 --out "$out/b.png" | surface_ms)
  echo "run $r: default $d ms, 64 bars $b ms"
  echo "$d" >> "$out/default"; echo "$b" >> "$out/bars"
done
echo "median of $runs runs: default $(median < "$out/default") ms, 64 bars $(median < "$out/bars") ms"
