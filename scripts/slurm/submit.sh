#!/bin/bash
# Submit a stir run as N shards (a SLURM job array) and the merge that follows them:
#
#   scripts/slurm/submit.sh SCENE.toml OUTDIR N [sbatch options] [-- sbatch options for the array]
#
# Options before `--` go to both jobs (--account, --partition, --qos, --mail-user, …); those
# after it to the array only (--cpus-per-task, --time, --mem, …), e.g.
#
#   submit.sh s.toml /scratch/$USER/s 16 --account=proj --partition=cpu -- --cpus-per-task=8 --time=02:00:00
#
# Results: OUTDIR/merged (msd.csv, summary.csv, …); each shard's in OUTDIR/shard-I-of-N.
# Logs: OUTDIR/logs/stir-shard-<array job>_<task>.log (appended across requeues) and
# OUTDIR/logs/stir-merge-<job>.log (an --output among the options replaces them).
# The merge starts once every task has ended, however it ended (afterany): `stir merge` checks
# the shards itself, and names any that is missing or unfinished with the command that
# finishes it (exit code 2), so a cancelled array never leaves it waiting.
set -eu
if [ $# -lt 3 ]; then
    echo "usage: $0 SCENE.toml OUTDIR N [sbatch options] [-- sbatch options for the array]" >&2
    exit 2
fi
scene=$1
outdir=$2
n=$3
shift 3
both=()
array_only=()
split=0
for a in "$@"; do
    if [ $split -eq 0 ] && [ "$a" = "--" ]; then
        split=1
    elif [ $split -eq 0 ]; then
        both+=("$a")
    else
        array_only+=("$a")
    fi
done
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$outdir/logs"
array=$(sbatch --parsable --array="1-$n" --output="$outdir/logs/stir-shard-%A_%a.log" \
    ${both[@]+"${both[@]}"} ${array_only[@]+"${array_only[@]}"} \
    "$here/stir-array.sbatch" "$scene" "$outdir" "$n")
array=${array%%;*}
merge=$(sbatch --parsable --dependency="afterany:$array" \
    --output="$outdir/logs/stir-merge-%j.log" ${both[@]+"${both[@]}"} \
    "$here/stir-merge.sbatch" "$outdir" "$n")
echo "array job $array ($n shards), merge job ${merge%%;*}: results in $outdir/merged, logs in $outdir/logs"
