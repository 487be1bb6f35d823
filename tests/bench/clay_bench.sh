#!/usr/bin/env bash
# What clay's extras cost (docs/benchmarks.md, "Plastic flow, the floor and
# solid tools"): the 64-bar scene on the explicit step with plastic flow on
# its material, a floor under it, a fixed wall beside it (a solid box), all
# three, or none, interleaved ROUNDS times on one build. The bars collide, so
# bonds strain past the yield; the floor lies 2 cm under the lowest bar and
# the wall 10 cm beside it, so they are tested against every object without
# touching (the cost a user pays for having them). Prints each run's step
# time, then the median step time of each variant and its ratio to the plain
# scene.
#   tests/bench/clay_bench.sh [BUILD_DIR] [ROUNDS] [THREADS] [DURATION_S]
set -euo pipefail
build=${1:-build}
rounds=${2:-5}
threads=${3:-1}
duration=${4:-0.004}
sculpt="$build/sculpt"
scene=assets/scenes/bench-64-bars.toml
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

flow='s/^tolerance = 4.0$/tolerance = 4.0\nyield_strain = 0.01\nflow_rate = 10.0/'
floor_toml=$'\n[floor]\nheight = -0.1\n'
wall_toml=$'\n[[block]]\nname = "wall"\nmaterial = "clay"\ncounts = [1, 9, 9]\nspacing = 0.01\nradius = 0.0055\ncenter = [0.5, 0.0, 0.4]\nfixed = true\nconnect = false\ngroup = "wall"\n'
cp "$scene" "$out/plain.toml"
sed "$flow" "$scene" > "$out/flow.toml"
{ cat "$scene"; printf '%s' "$floor_toml"; } > "$out/floor.toml"
{ cat "$scene"; printf '%s' "$wall_toml"; } > "$out/solid.toml"
{ sed "$flow" "$scene"; printf '%s' "$floor_toml"; printf '%s' "$wall_toml"; } > "$out/all.toml"
grep -q '^flow_rate = 10.0$' "$out/flow.toml" || { echo "clay_bench: the flow keys were not added" >&2; exit 1; }

variants=(plain flow floor solid all)
for r in $(seq "$rounds"); do
  for v in "${variants[@]}"; do
    "$sculpt" run "$out/$v.toml" --duration "$duration" --threads "$threads" > "$out/$v-$r.log"
    ms=$(awk '/^phase ms\/step/ { print $NF }' "$out/$v-$r.log")
    printf "%-6s round %d  ms/step %s  %s\n" "$v" "$r" "$ms" "$(awk '/^phase ms\/step/ { $1 = $2 = ""; print }' "$out/$v-$r.log")"
    echo "$ms" >> "$out/$v.ms"
  done
done
echo
median() { sort -g "$1" | awk '{ a[NR] = $1 } END { print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2 }'; }
base=$(median "$out/plain.ms")
for v in "${variants[@]}"; do
  m=$(median "$out/$v.ms")
  printf "%-6s median ms/step %-9s x%.3f of plain\n" "$v" "$m" "$(echo "$m / $base" | bc -l)"
done
