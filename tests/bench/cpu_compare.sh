#!/usr/bin/env bash
# Two builds of sculpt side by side on the implicit step's scenes, by the CPU
# time (user + system) of each run: less disturbed than wall time on a shared
# machine, and what an idle machine's wall time would be on one thread.
# Variants interleaved, ROUNDS rounds; prints every run, then the median CPU
# seconds of each variant and build (docs/benchmarks.md, "The implicit step").
#   tests/bench/cpu_compare.sh BUILD_DIR BASELINE_SCULPT [ROUNDS]
set -euo pipefail
build=${1:?the build folder to measure}
baseline=${2:?a baseline sculpt binary}
rounds=${3:-5}
root=$(cd "$(dirname "$0")/../.." && pwd)
sculpt=$(cd "$build" && pwd)/sculpt
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
variants=(
  "default|run --duration 10 --threads 1"
  "big-bar|run $root/assets/scenes/bench-big-bar.toml --duration 1 --threads 1"
  "cut-demo|run $root/assets/demos/cut.toml --script $root/assets/demos/cut.keys --headless --threads 1"
  "64-bars|run $root/assets/scenes/bench-64-bars.toml --integrator implicit --duration 0.2 --threads 1"
)
cd "$out"  # sessions write their outputs into the current folder
for r in $(seq "$rounds"); do
  for v in "${variants[@]}"; do
    name=${v%%|*}
    args=${v#*|}
    for b in "base|$baseline" "this|$sculpt"; do
      tag=${b%%|*}
      # shellcheck disable=SC2086
      /usr/bin/time -o "$out/time" -f "%U %S" "${b#*|}" $args > "$out/run.log" 2>&1
      cpu=$(awk '{ print $1 + $2 }' "$out/time")
      echo "round $r $name $tag: $cpu s"
      echo "$name $tag $cpu" >> "$out/all"
    done
  done
done
echo "median CPU seconds:"
for v in "${variants[@]}"; do
  name=${v%%|*}
  for tag in base this; do
    awk -v n="$name" -v t="$tag" '$1 == n && $2 == t { print $3 }' "$out/all" | sort -g |
      awk -v n="$name" -v t="$tag" '{ a[NR] = $1 } END { m = (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2; printf "  %-9s %-5s %.2f\n", n, t, m }'
  done
done
