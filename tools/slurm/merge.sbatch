#!/usr/bin/env bash
# The merge after a sweep's array (submitted with --dependency=afterok:ARRAY by submit.sh):
# every part of PARTS_DIR into OUT_JSON (and the tables on stdout, the job's output file).
#SBATCH --job-name=rowfeed-merge
#SBATCH --ntasks=1
set -euo pipefail
: "${ROWFEED:?}" "${SHARDS:?}" "${PARTS_DIR:?}" "${OUT_JSON:?}"
shopt -s nullglob
parts=("$PARTS_DIR"/sweep-*-part-*-of-"$SHARDS".json)
[ ${#parts[@]} -gt 0 ] || { echo "merge: no part files in $PARTS_DIR" >&2; exit 2; }
exec "$ROWFEED" merge "${parts[@]}" --json "$OUT_JSON"
