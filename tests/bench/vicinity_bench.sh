#!/usr/bin/env bash
# The vicinity goal of issue 14 (docs/benchmarks.md, "Issue 14"): a tree
# rebuild plus the full pair search, one thread, against same-run peers
# (tests/bench/vicinity_peers.cpp: a uniform grid and, when Debian's
# libbullet-dev is installed, Bullet's btDbvtBroadphase), and `sculpt pairs`
# of this build against a baseline binary, interleaved, ROUNDS rounds.
#   tests/bench/vicinity_bench.sh BUILD_DIR BASELINE_SCULPT [ROUNDS]
set -euo pipefail
build=${1:?the build folder to measure}
baseline=${2:?a baseline sculpt binary}
rounds=${3:-5}
root=$(cd "$(dirname "$0")/../.." && pwd)
sculpt=$(cd "$build" && pwd)/sculpt
# The shared generator: ../shared beside the checkout (or beside a worktree's
# folder), or SCULPT_SHARED.
shared=${SCULPT_SHARED:-$root/../shared}
[ -d "$shared" ] || shared=$root/../../shared
gen=$shared/bench/gen_spheres.py
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
python3 "$gen" aggregates 64 --seed 1 -o "$out/agg_k64.txt"
python3 "$gen" aggregates 1024 --seed 1 -o "$out/agg_k1024.txt"
bullet=()
if [ -f /usr/include/bullet/btBulletCollisionCommon.h ]; then
  bullet=(-DSCULPT_PEERS_BULLET -I/usr/include/bullet)
fi
# The peers, with the tree's source of this checkout, at the build's flags.
g++ -std=c++20 -O3 -DNDEBUG -ffp-contract=off "${bullet[@]}" -I"$root/include" -isystem /usr/include/eigen3 \
  "$root/tests/bench/vicinity_peers.cpp" "$root/src/vicinity/sphere_tree.cpp" -o "$out/peers" \
  ${bullet:+-lBulletCollision -lLinearMath}
uptime
"$out/peers" "$out/agg_k64.txt" "$rounds" 11
"$out/peers" "$out/agg_k1024.txt" "$rounds" 3
uptime
cd "$out"
for set in agg_k64 agg_k1024; do
  repeat=31
  [ "$set" = agg_k1024 ] && repeat=7
  for r in $(seq "$rounds"); do
    for b in "base|$baseline" "this|$sculpt"; do
      printf '%s %s %s ' "$set" "${b%%|*}" "$r"
      "${b#*|}" pairs "$out/$set.txt" --vicinity half --repeat "$repeat" --threads 1 | \
        awk '/^median/ {m = $2} /^min/ {n = $2} END {printf "median %.3f ms  min %.3f ms\n", 1e3 * m, 1e3 * n}'
    done
  done
done
uptime
