#!/usr/bin/env bash
# Build with warnings as errors, then run every test through CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh --test || echo "rowfeed: test peers missing; the tests that need them skip" >&2
bash scripts/build.sh -DROWFEED_WERROR=ON
ctest --test-dir build --output-on-failure -j"$(nproc)" --timeout 600
