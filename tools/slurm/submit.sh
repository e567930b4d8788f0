#!/usr/bin/env bash
# Usage: tools/slurm/submit.sh SHARDS PARTS_DIR OUT_JSON [SBATCH_OPTION...] -- SWEEP_OPTION...
# Submits a `rowfeed sweep` as a Slurm job array of SHARDS tasks (one shard each, parts into
# PARTS_DIR, one folder per sweep) and a merge job that runs when every task has succeeded
# (sbatch --dependency=afterok:ARRAY), writing OUT_JSON. Prints the two job ids.
# ROWFEED (default: build/tools/rowfeed of this repository) names the program; it must be
# reachable from the compute nodes, as must PARTS_DIR.
set -euo pipefail
[ $# -ge 4 ] || { echo "usage: $0 SHARDS PARTS_DIR OUT_JSON [SBATCH_OPTION...] -- SWEEP_OPTION..." >&2; exit 2; }
here=$(cd "$(dirname "$0")" && pwd)
SHARDS=$1 PARTS_DIR=$(realpath -m "$2") OUT_JSON=$(realpath -m "$3"); shift 3
sbatch_opts=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do sbatch_opts+=("$1"); shift; done
[ "${1:-}" = "--" ] || { echo "$0: missing -- before the sweep's options" >&2; exit 2; }
shift
case $SHARDS in ''|*[!0-9]*|0) echo "$0: SHARDS '$SHARDS' is not a whole number >= 1" >&2; exit 2 ;; esac
ROWFEED=$(realpath "${ROWFEED:-$here/../../build/tools/rowfeed}")
mkdir -p "$PARTS_DIR"
export ROWFEED SHARDS PARTS_DIR OUT_JSON SWEEP_ARGS="$*"
# The environment travels with the jobs (sbatch's default --export=ALL): option lists hold
# commas, which --export=NAME=VALUE would split.
array=$(sbatch --parsable "${sbatch_opts[@]}" --array="1-$SHARDS" --output="$PARTS_DIR/shard-%a.out" "$here/sweep.sbatch")
array=${array%%;*}
merge=$(sbatch --parsable "${sbatch_opts[@]}" --dependency="afterok:$array" --output="$PARTS_DIR/merge.out" "$here/merge.sbatch")
echo "array $array merge ${merge%%;*}"
