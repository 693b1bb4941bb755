#!/bin/bash
# Merge the shards written by stir-array.sbatch into OUTDIR/merged: submit it depending on
# the array (submit.sh does):
#
#   sbatch --dependency=afterany:ARRAY_JOB_ID scripts/slurm/stir-merge.sbatch OUTDIR N
#
# It runs once every task has ended, however it ended (afterany, not afterok: with afterok a
# cancelled or failed task would leave it pending for ever). `stir merge` checks that the N
# shards come from one scene and stir version, that none is missing or given twice, and that
# each is complete, and names those that are not with the command that finishes them (exit
# code 2; the merged folder is not touched): run those, then this script again.
#
# Environment: STIR (the binary, default `stir` on PATH).
#SBATCH --job-name=stir-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
#SBATCH --output=stir-merge-%j.log

set -u
if [ $# -ne 2 ]; then
    echo "usage: sbatch --dependency=afterany:JOBID $0 OUTDIR N" >&2
    exit 2
fi
outdir=$1
n=$2
shards=()
for i in $(seq 1 "$n"); do
    shards+=("$outdir/shard-$i-of-$n")
done
exec "${STIR:-stir}" merge "${shards[@]}" --out "$outdir/merged"
