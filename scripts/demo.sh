#!/usr/bin/env bash
# The main job: build, then run the 72-cell field trial at 16, 20 and 24 picks per minute.
# Arguments replace the default command line (e.g. `bash scripts/demo.sh run --program homing`).
# The build's progress goes to stderr (a first build takes minutes), so
# stdout carries only rowfeed's own output.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x build/tools/rowfeed ] || echo "rowfeed: first build, about 8 minutes on 2 cores" >&2
# ninja prints "[done/total] what" per step; show the count, one updating line on a terminal,
# every tenth of the way in a pipe. A failed build shows its whole log.
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! bash scripts/build.sh 2>&1 | tee "$log" | awk -v tty="$([ -t 2 ] && echo 1 || echo 0)" 'BEGIN { last = -1 }
  /^\[[0-9]+\/[0-9]+\]/ {
    split(substr($1, 2, length($1) - 2), m, "/")
    step = int(10 * m[1] / m[2])
    if (tty == 1) { printf "\rbuilding: %d/%d", m[1], m[2] > "/dev/stderr"; shown = 1 }
    else if (step > last) { printf "building: %d/%d\n", m[1], m[2] > "/dev/stderr"; last = step }
  }
  END { if (shown) printf "\r%40s\r", "" > "/dev/stderr" }'; then
  cat "$log" >&2
  echo "rowfeed: build failed (log above)" >&2
  exit 1
fi
if [ $# -eq 0 ]; then set -- cycletest --tray 72 --rates 16,20,24 --trays 2 --seed 1; fi
exec ./build/tools/rowfeed "$@"
