#!/usr/bin/env bash
# The cost of the ParaView series: the 64-bar scene (27,200 objects, 251,392
# connections) stepped N steps without and with `--vtk DIR --vtk-every 30`
# (or EVERY),
# interleaved (plain, vtk, plain, vtk, ...) so that other load on a shared
# machine hits both alike. Prints each run's wall time (the run's own
# "wall time", scene loading excluded) and CPU time (user + system of the
# whole process), then the medians.
#   tests/bench/vtk_bench.sh [BUILD_DIR] [ROUNDS] [STEPS] [THREADS] [EVERY] [OTHER_BUILD_DIR]
# EVERY: --vtk-every, default 30. With OTHER_BUILD_DIR, every round runs the
# pair of that build too (plain, vtk, other plain, other vtk), for old
# against new; the medians of both are printed.
# The last line of each build is the median of the rounds' own ratios (a vtk
# run over the plain run just before it), steadier than the ratio of the
# medians when the machine's load changes from round to round.
# The runs happen in a temporary folder, never in the source tree.
set -euo pipefail
cd "$(dirname "$0")/../.."
build=$(cd "${1:-build}" && pwd); rounds=${2:-7}; steps=${3:-300}; threads=${4:-2}; every=${5:-30}
other=${6:+$(cd "$6" && pwd)}
scene=$PWD/assets/scenes/bench-64-bars.toml
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
cd "$out"
declare -A pw vw pc vc pr
one() {  # one run of build $1: prints "WALL CPU"
  local b=$1; shift
  /usr/bin/time -f "cpu %U %S" -o "$out/time" "$b/sculpt" run "$scene" --steps "$steps" --threads "$threads" "$@" \
    > "$out/stdout"
  w=$(sed -n 's/^wall time: \([0-9.e+-]*\) s$/\1/p' "$out/stdout")
  c=$(awk '/^cpu/ {print $2 + $3}' "$out/time")
  echo "$w $c"
}
builds=("$build"); [ -n "$other" ] && builds+=("$other")
for r in $(seq "$rounds"); do
  for b in "${builds[@]}"; do
    read -r a x < <(one "$b")
    rm -rf "$out/vtk"
    read -r c d < <(one "$b" --vtk "$out/vtk" --vtk-every "$every")
    frames=$(ls "$out/vtk" | grep -c '\.vtu$')
    echo "round $r, $b: plain wall $a s cpu $x s; vtk wall $c s cpu $d s ($frames frames, $(du -sm "$out/vtk" | cut -f1) MB)"
    pw[$b]+=" $a"; pc[$b]+=" $x"; vw[$b]+=" $c"; vc[$b]+=" $d"
    pr[$b]+=" $(awk -v a="$c" -v b="$a" 'BEGIN{print a/b}')"
  done
done
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
ratio() { awk -v a="$1" -v b="$2" 'BEGIN{printf "%.3f", a/b}'; }
for b in "${builds[@]}"; do
  # shellcheck disable=SC2086
  a=$(median ${pw[$b]}); v=$(median ${vw[$b]}); c=$(median ${pc[$b]}); d=$(median ${vc[$b]})
  echo "$b:"
  echo "  median wall: plain $a s, --vtk-every $every: $v s (ratio $(ratio "$v" "$a"))"
  echo "  median cpu:  plain $c s, --vtk-every $every: $d s (ratio $(ratio "$d" "$c"))"
  # shellcheck disable=SC2086
  echo "  median of the rounds' wall ratios (each vtk run over the plain run just before it): $(median ${pr[$b]})"
done
