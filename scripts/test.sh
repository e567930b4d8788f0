#!/usr/bin/env bash
# Build with warnings as errors, then run every test through CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh -DROWFEED_WERROR=ON
ctest --test-dir build --output-on-failure -j"$(nproc)" --timeout 600
