#!/usr/bin/env bash
# The sanitizer and fuzzing stage (scripts/test.sh runs it after the normal suite; README,
# "Fuzzing and sanitizers"). One clang tree, build-asan/, with AddressSanitizer and
# UndefinedBehaviorSanitizer (no recovery: a finding fails) and libFuzzer's coverage on every
# library: the whole CTest suite runs in it, then each fuzz target for ROWFEED_FUZZ_SECONDS
# (default 60) on a copy of its seeds. A fuzzer's finding fails the stage; the input is kept in
# build-asan/fuzz-findings/TARGET/ and printed in the log (hex) to be added to
# tests/fuzz/regressions/TARGET/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh --sanitize
seconds="${ROWFEED_FUZZ_SECONDS:-60}"
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
  -DROWFEED_SANITIZE=ON -DROWFEED_FUZZ=ON "$@" >/dev/null
cmake --build build-asan -j"$(nproc)"

export ASAN_OPTIONS="abort_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# Not run under the sanitizers, each for the reason given (everything else is):
skip=(
  # Judged against the wall clock: the firmware's 1 ms scans may overrun in at most 1 % of
  # them, against a plant-server that steps on its own wall clock. It already fails now and
  # then on a loaded 2-core machine without sanitizers; under ASan it would measure the
  # sanitizer's cost, not the code. Its lockstep twin (plant_link:lockstep) does run.
  'hal_modbus:plant_link:realtime'
)
# Run alone, after the rest: they judge the plant-server's latency and pace against the wall
# clock (a slow client must not delay another by a scan period). Beside a CPU-bound sanitized
# test on 2 cores, one read waited 196 ms for the CPU, not for the slow client.
alone=(
  'hal_modbus:plant-server: a client sending one byte per 90 ms'
  'hal_modbus:plant-server: a client that stops reading its replies'
  'hal_modbus:plant-server: with every slot held by idle connections'
  # Its Modbus client goes safe (HAL_FAULT) when inputs are older than the map's watchdog
  # (wall clock): a sanitized client starved of the CPU for that long would end the run.
  'rig:crash_resume:modbus'
)
join() { local IFS='|'; echo "$*"; }
ctest --test-dir build-asan --output-on-failure -j"$(nproc)" --timeout 1800 -E "$(join "${skip[@]}" "${alone[@]}")"
ctest --test-dir build-asan --output-on-failure -j1 --timeout 1800 -R "$(join "${alone[@]}")" -E "$(join "${skip[@]}")"

status=0
for t in config stepper plant_server; do
  work="build-asan/fuzz-corpus/$t" findings="build-asan/fuzz-findings/$t"
  mkdir -p "$work" "$findings"
  echo "== fuzz_$t: ${seconds} s"
  # New inputs go to the first folder (a scratch copy); the seeds and regressions are read only.
  if ! build-asan/tests/fuzz/fuzz_"$t" -max_total_time="$seconds" -timeout=30 -rss_limit_mb=4096 \
      -print_final_stats=1 -artifact_prefix="$findings/" "$work" tests/fuzz/corpus/"$t" tests/fuzz/regressions/"$t" \
      2>"build-asan/fuzz-$t.log"; then
    tail -n 60 "build-asan/fuzz-$t.log"
    for f in "$findings"/*; do
      [ -f "$f" ] || continue
      echo "fuzz_$t: finding kept in $f ($(stat -c %s "$f") bytes); add it to tests/fuzz/regressions/$t/:"
      head -c 4096 "$f" | od -An -tx1 -v
    done
    status=1
  else
    grep -E "^stat::(number_of_executed_units|peak_rss_mb)|^Done " "build-asan/fuzz-$t.log" || true
  fi
done
exit $status
