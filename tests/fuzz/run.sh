#!/usr/bin/env bash
# Runs every libFuzzer target of a fuzz build for a bounded time each:
#   tests/fuzz/run.sh BUILD_DIR [SECONDS]   (default 25 s a target)
# BUILD_DIR was configured with -DSCULPT_FUZZ=ON (clang). New inputs go to
# BUILD_DIR/fuzz-work/NAME, crashes to BUILD_DIR/fuzz-artifacts/; the seeds in
# tests/fuzz/corpus/NAME are read, never written. Exits non-zero on the first
# target that finds a crash, a leak, a timeout or a sanitizer report: add the
# input to tests/fuzz/regressions/NAME/ with the fix.
set -euo pipefail
build=${1:?usage: run.sh BUILD_DIR [SECONDS]}
seconds=${2:-25}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$build/fuzz-artifacts"
for name in scene sphere_file key_script state mesh lammps; do
  mkdir -p "$build/fuzz-work/$name"
  echo "fuzz_$name: $seconds s"
  # -timeout: one input may take at most 10 s; -rss_limit_mb: 2 GiB of memory.
  status=0
  "$build/tests/fuzz/fuzz_$name" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=16384 \
    -print_final_stats=1 -artifact_prefix="$build/fuzz-artifacts/$name-" \
    "$build/fuzz-work/$name" "$here/corpus/$name" > "$build/fuzz-$name.log" 2>&1 || status=$?
  grep -E "stat::number_of_executed_units|stat::new_units_added" "$build/fuzz-$name.log" || true
  if [ "$status" -ne 0 ]; then
    tail -n 60 "$build/fuzz-$name.log"
    echo "fuzz_$name failed (exit $status); the input is in $build/fuzz-artifacts/"
    exit 1
  fi
done
