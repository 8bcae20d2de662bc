#!/usr/bin/env bash
#SBATCH --job-name=radiant-merge
#SBATCH --cpus-per-task=1
# Joins the parts of a split render (render-part.sbatch) once every task has succeeded:
#
#   sbatch --dependency=afterok:ARRAY_JOB scripts/slurm/merge.sbatch OUT_DIR IMAGE.exr [merge flags]
#
# Merges OUT_DIR/part-*.rpart into IMAGE.exr + IMAGE.png; `radiant merge` refuses parts of other
# renders, overlaps, and missing passes (unless --allow-partial is passed through).
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: sbatch --dependency=afterok:JOB $0 OUT_DIR IMAGE.exr [radiant merge flags]" >&2
  exit 2
fi
out=$1 image=$2
shift 2
shopt -s nullglob
parts=("$out"/part-*.rpart)
if [ ${#parts[@]} -eq 0 ]; then
  echo "merge: no parts in $out" >&2
  exit 1
fi
exec "${RADIANT:-radiant}" merge -o "$image" "$@" "${parts[@]}"
