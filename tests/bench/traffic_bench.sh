#!/usr/bin/env bash
# The memory-traffic goal of issue 14 (docs/benchmarks.md, "Issue 14"): the
# explicit connection loop's traffic in GB/s beside the machine's triad
# bandwidth, measured in the same run. Each round runs, in turn, the triad
# (tests/bench/triad.cpp) on 1 and 2 threads and the 64-bar scene's explicit
# step on 1 and 2 threads; the script prints every run and then the medians.
#
# Traffic of the force phase, per connection and step, from the layout
# (src/core/stepper.cpp, force_phase): its two object indices (8 bytes), its
# rest length, stiffness, tolerance, damping and friction (40), the keep
# flag written (1), its force written (24) and read back by the gather at
# each of its two ends (48), and its two adjacency entries (8): 129 bytes.
# The objects' positions and velocities are read at random but mostly from
# cache (a connection's ends are near in index), and are left out, so the
# figure is a lower bound. With 2 threads the phase also integrates the
# objects (the fused gather): about 150 bytes an object more, counted too.
#   tests/bench/traffic_bench.sh [BUILD_DIR] [ROUNDS]
set -euo pipefail
build=${1:-build}
rounds=${2:-5}
root=$(cd "$(dirname "$0")/../.." && pwd)
sculpt=$(cd "$build" && pwd)/sculpt
scene=$root/assets/scenes/bench-64-bars.toml
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
g++ -std=c++20 -O3 -pthread "$root/tests/bench/triad.cpp" -o "$out/triad"
cd "$out"
uptime
for r in $(seq "$rounds"); do
  for t in 1 2; do
    "$out/triad" "$t" 64 15 | awk -v t="$t" '{ for (i = 1; i <= NF; ++i) if ($i == "median") print "triad", t, $(i + 1) }' >> results.txt
    "$sculpt" run "$scene" --steps 300 --threads "$t" --integrator symplectic > run.txt 2> err.txt || { cat err.txt; exit 1; }
    awk -v t="$t" '
      /^objects:/ { objects = $2 }
      /^connections:/ && !c { c = $2 }
      /^phase ms\/step:/ { for (i = 1; i <= NF; ++i) if ($i == "forces") forces = $(i + 1) }
      END {
        bytes = 129 * c + (t > 1 ? 150 * objects : 0)
        printf "loop %d %.4f %.2f\n", t, forces, bytes / (forces * 1e-3) / 1e9
      }' run.txt >> results.txt
  done
  tail -n 4 results.txt | sed "s/^/round $r: /"
done
uptime
echo "medians over $rounds rounds:"
for t in 1 2; do
  triad=$(awk -v t="$t" '$1 == "triad" && $2 == t { print $3 }' results.txt | sort -g | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }')
  loop=$(awk -v t="$t" '$1 == "loop" && $2 == t { print $4 }' results.txt | sort -g | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }')
  ms=$(awk -v t="$t" '$1 == "loop" && $2 == t { print $3 }' results.txt | sort -g | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }')
  awk -v t="$t" -v tr="$triad" -v lp="$loop" -v ms="$ms" \
    'BEGIN { printf "%d thread(s): triad %.1f GB/s, force phase %.3f ms a step, %.1f GB/s (%.0f%% of the triad)\n", t, tr, ms, lp, 100 * lp / tr }'
done
