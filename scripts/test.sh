#!/usr/bin/env bash
# Build with warnings as errors, then run every test through CTest. The fuzz targets' seeds
# and regressions replay here as ordinary tests (fuzz_replay:*). Then the sanitizer and fuzzing
# stage (scripts/sanitize.sh): the whole suite again in a clang ASan+UBSan tree, and each
# libFuzzer target for ROWFEED_FUZZ_SECONDS (60). ROWFEED_SKIP_SANITIZE=1 stops after the
# normal suite (a quick local run; CI never sets it).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh --test || echo "rowfeed: test peers missing; the tests that need them skip" >&2
bash scripts/build.sh -DROWFEED_WERROR=ON
ctest --test-dir build --output-on-failure -j"$(nproc)" --timeout 600
if [ "${ROWFEED_SKIP_SANITIZE:-0}" = 1 ]; then
  echo "rowfeed: ROWFEED_SKIP_SANITIZE=1: the sanitizer and fuzzing stage was not run" >&2
  exit 0
fi
bash scripts/sanitize.sh
