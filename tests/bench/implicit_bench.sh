#!/usr/bin/env bash
# The real-time integrator's benchmark (docs/benchmarks.md, "The implicit
# step"): headless runs of the default scene and of the 64-bar scene on the
# implicit integrator, 1 and 2 threads, beside the explicit step on the same
# scene, interleaved ROUNDS times. Prints one line per run: the ratio of
# simulated to real time, the CG iterations per substep, substeps per step and
# the phase times per step; then the median ratio of each variant. With a
# BASELINE binary (another build of sculpt), its implicit runs are
# interleaved with the build's, variant by variant, for a side-by-side.
#   tests/bench/implicit_bench.sh [BUILD_DIR] [ROUNDS] [BASELINE]
set -euo pipefail
build=${1:-build}
rounds=${2:-3}
baseline=${3:-}
sculpt="$build/sculpt"
bars=assets/scenes/bench-64-bars.toml
big=assets/scenes/bench-big-bar.toml
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

implicit=(
  "default-implicit-1t|run --duration 10 --threads 1"
  "default-implicit-2t|run --duration 10 --threads 2"
  "bigbar-implicit-2t|run $big --duration 1 --threads 2"
  "bigbar-implicit-1t|run $big --duration 1 --threads 1"
  "bars64-implicit-2t|run $bars --integrator implicit --duration 0.5 --threads 2"
  "bars64-implicit-1t|run $bars --integrator implicit --duration 0.5 --threads 1"
)
variants=()
for v in "${implicit[@]}"; do
  variants+=("$sculpt|$v")
  if [[ -n "$baseline" ]]; then variants+=("$baseline|base-$v"); fi
done
variants+=(
  "$sculpt|default-symplectic-1t|run --integrator symplectic --duration 0.5 --threads 1"
  "$sculpt|bars64-symplectic-2t|run $bars --duration 0.003 --threads 2"
)

for r in $(seq "$rounds"); do
  for v in "${variants[@]}"; do
    binary=${v%%|*}
    rest=${v#*|}
    name=${rest%%|*}
    args=${rest#*|}
    # shellcheck disable=SC2086
    "$binary" $args > "$out/$name-$r.log"
    ratio=$(awk '/^ratio simulated\/real/ { print $3 }' "$out/$name-$r.log")
    cg=$(awk '/^substeps:/ { print $8 }' "$out/$name-$r.log")
    builds=$(awk '/^substeps:/ { for (i = 1; i < NF; ++i) if ($i == "builds:") print $(i + 1) }' "$out/$name-$r.log")
    sub=$(awk '/^substeps:/ { gsub("\\(", "", $3); print $3 }' "$out/$name-$r.log")
    phases=$(awk '/^phase ms\/step/ { $1 = $2 = ""; print }' "$out/$name-$r.log")
    printf "%-26s round %d  ratio %-9s CG/substep %-5s substeps/step %-5s coarse builds %-4s ms/step:%s\n" \
      "$name" "$r" "$ratio" "${cg:--}" "${sub:--}" "${builds:--}" "$phases"
    echo "$ratio" >> "$out/$name.ratios"
  done
done
echo
for v in "${variants[@]}"; do
  rest=${v#*|}
  name=${rest%%|*}
  printf "%-26s median ratio %s\n" "$name" "$(sort -g "$out/$name.ratios" | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }')"
done
