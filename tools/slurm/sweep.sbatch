#!/usr/bin/env bash
# One shard of a `rowfeed sweep`, as one task of a Slurm job array (submit.sh submits it).
# The environment (exported by sbatch) names the program, the sweep and where parts go:
#   ROWFEED     the rowfeed program
#   SWEEP_ARGS  the sweep's options, e.g. "--design L9 --seed 1" (split on spaces)
#   SHARDS      the number of shards = the array's size (--array=1-SHARDS)
#   PARTS_DIR   the folder of this sweep's part files
# A task whose part is already complete skips its runs, so a re-submitted array only redoes
# the shards that did not finish.
#SBATCH --job-name=rowfeed-sweep
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
set -euo pipefail
: "${ROWFEED:?}" "${SWEEP_ARGS:?}" "${SHARDS:?}" "${PARTS_DIR:?}" "${SLURM_ARRAY_TASK_ID:?}"
# shellcheck disable=SC2086  # SWEEP_ARGS is a list of options
exec "$ROWFEED" sweep $SWEEP_ARGS --no-progress --shard "$SLURM_ARRAY_TASK_ID/$SHARDS" --parts-dir "$PARTS_DIR"
