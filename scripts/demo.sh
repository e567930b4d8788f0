#!/usr/bin/env bash
# The main job: build, then run the machine. Arguments replace the default run.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh >/dev/null
if [ $# -eq 0 ]; then set -- run --hal sim --program homing; fi
exec ./build/tools/rowfeed "$@"
