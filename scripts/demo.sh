#!/usr/bin/env bash
# The main job: build, then run the 72-cell field trial at 16, 20 and 24 picks per minute.
# Arguments replace the default command line (e.g. `bash scripts/demo.sh run --program homing`).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh >/dev/null
if [ $# -eq 0 ]; then set -- cycletest --tray 72 --rates 16,20,24 --trays 2 --seed 1; fi
exec ./build/tools/rowfeed "$@"
