#!/usr/bin/env bash
# Runs every libFuzzer target of a fuzz build for a bounded time each:
#   tests/fuzz/run.sh BUILD_DIR [SECONDS] [JOBS]   (default 25 s a target, 1 at a time)
# BUILD_DIR was configured with -DSCULPT_FUZZ=ON (clang). JOBS targets run at
# once (libFuzzer runs one input at a time: one core each), each still for
# SECONDS. New inputs go to BUILD_DIR/fuzz-work/NAME, crashes to
# BUILD_DIR/fuzz-artifacts/; the seeds in tests/fuzz/corpus/NAME are read,
# never written. Exits non-zero when a target finds a crash, a leak, a
# timeout or a sanitizer report (after the targets running beside it end):
# add the input to tests/fuzz/regressions/NAME/ with the fix.
set -euo pipefail
build=${1:?usage: run.sh BUILD_DIR [SECONDS] [JOBS]}
seconds=${2:-25}
jobs=${3:-1}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$build/fuzz-artifacts"
names=(scene sphere_file key_script state mesh lammps)

# One target; its exit status in BUILD_DIR/fuzz-NAME.status.
fuzz_one() {
  local name=$1 status=0
  mkdir -p "$build/fuzz-work/$name"
  # -timeout: one input may take at most 10 s; -rss_limit_mb: 2 GiB of memory.
  "$build/tests/fuzz/fuzz_$name" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=16384 \
    -print_final_stats=1 -artifact_prefix="$build/fuzz-artifacts/$name-" \
    "$build/fuzz-work/$name" "$here/corpus/$name" > "$build/fuzz-$name.log" 2>&1 || status=$?
  echo "$status" > "$build/fuzz-$name.status"
}

for ((first = 0; first < ${#names[@]}; first += jobs)); do
  batch=("${names[@]:first:jobs}")
  pids=()
  for name in "${batch[@]}"; do
    echo "fuzz_$name: $seconds s"
    fuzz_one "$name" &
    pids+=($!)
  done
  wait "${pids[@]}"
  failed=0
  for name in "${batch[@]}"; do
    status=$(cat "$build/fuzz-$name.status")
    echo "fuzz_$name:"
    grep -E "stat::number_of_executed_units|stat::new_units_added" "$build/fuzz-$name.log" || true
    if [ "$status" -ne 0 ]; then
      tail -n 60 "$build/fuzz-$name.log"
      echo "fuzz_$name failed (exit $status); the input is in $build/fuzz-artifacts/"
      failed=1
    fi
  done
  if [ "$failed" -ne 0 ]; then exit 1; fi
done
