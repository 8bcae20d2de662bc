#!/usr/bin/env bash
#SBATCH --job-name=radiant-part
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --cpus-per-task=1
# One task of a split render, as an array job:
#
#   sbatch --array=0-3 scripts/slurm/render-part.sbatch OUT_DIR SCENE SPP [radiant render flags]
#
# Task I of the array's K renders share I of K of the SPP passes (whole blocks of 16:
# `radiant render --share I/K`) into OUT_DIR/part-I-of-K.rpart, saving a checkpoint
# (OUT_DIR/part-I-of-K.ckpt) every $RADIANT_CHECKPOINT_INTERVAL seconds (default 60). A requeued
# or restarted task resumes from its checkpoint, and its part is bitwise the one an uninterrupted
# task writes. The radiant binary is $RADIANT, else `radiant` on PATH. Array indices must be
# contiguous (--array=0-3 or 1-4, no steps or lists).
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: sbatch --array=0-(K-1) $0 OUT_DIR SCENE SPP [radiant render flags]" >&2
  exit 2
fi
out=$1 scene=$2 spp=$3
shift 3
: "${SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch --array}"
k=$SLURM_ARRAY_TASK_COUNT
i=$((SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN))
if [ $((SLURM_ARRAY_TASK_MAX - SLURM_ARRAY_TASK_MIN + 1)) -ne "$k" ]; then
  echo "render-part: array indices must be contiguous (got $SLURM_ARRAY_TASK_MIN-$SLURM_ARRAY_TASK_MAX with $k tasks)" >&2
  exit 2
fi
part=$out/part-$i-of-$k.rpart
ckpt=$out/part-$i-of-$k.ckpt
resume=()
[ -f "$ckpt" ] && resume=(--resume "$ckpt")
echo "render-part: task $i of $k, restart ${SLURM_RESTART_COUNT:-0}, ${resume[*]:-fresh start}" >&2
exec "${RADIANT:-radiant}" render "$scene" --spp "$spp" --share "$i/$k" --partial "$part" \
  --checkpoint "$ckpt" --checkpoint-interval "${RADIANT_CHECKPOINT_INTERVAL:-60}" \
  --progress plain "${resume[@]}" "$@"
