#!/bin/bash
# hymesh as a Slurm job array: array task K of N encodes the inputs of shard K/N of a list.
#
#   sbatch --array=0-15 deploy/slurm-encode.sbatch            # 16 shards
#   LIST=assets.txt OUTDIR=/scratch/hym PCT=0.05 sbatch --array=0-63%16 deploy/slurm-encode.sbatch
#
# Input i of the list (0-based, after blank and # lines are dropped) belongs to shard i mod N, so
# the shards are disjoint and cover the list. Outputs are written atomically and up-to-date ones
# are skipped, so a failed or preempted task can simply be rerun (`--requeue` does it for
# preemption; `sbatch --array=K ...` reruns one by hand).
#SBATCH --job-name=hymesh-encode
#SBATCH --array=0-15
#SBATCH --cpus-per-task=4
#SBATCH --mem=8G
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --output=hymesh-encode-%A_%a.log
set -euo pipefail

LIST=${LIST:-inputs.txt}       # one input per line: NAME.pc2 (NAME.obj beside it), OBJ folders, .gltf/.glb
OUTDIR=${OUTDIR:-encoded}      # shared by every task; receives NAME.hym per input
PCT=${PCT:-0.1}                # --max-error-pct
HYMESH=${HYMESH:-hymesh}       # the CLI (cargo install --path . on the cluster's nodes)
# N is the array's size: SLURM_ARRAY_TASK_COUNT for --array=0-(N-1); set SHARDS when the array
# is a subset of the indices (rerunning a few of them).
SHARDS=${SHARDS:-${SLURM_ARRAY_TASK_COUNT:?run as a job array (sbatch --array=0-N)}}
K=${SLURM_ARRAY_TASK_ID:?run as a job array (sbatch --array=0-N)}

# The encoder's thread pool to the cores Slurm gave the task.
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
mkdir -p "$OUTDIR"
# --keep-going: one bad input is reported (exit 3) without stopping the shard's others.
exec "$HYMESH" encode --list "$LIST" --shard "$K/$SHARDS" -o "${OUTDIR%/}/" --max-error-pct "$PCT" \
  --keep-going --json >"${OUTDIR%/}/.summary-shard-$K-of-$SHARDS.json"
