#!/bin/bash
# One shard of a stir run per SLURM array task. Submit with submit.sh, or by hand:
#
#   sbatch --array=1-N scripts/slurm/stir-array.sbatch SCENE.toml OUTDIR [N]
#
# Task I runs `stir run SCENE --shard I/N --resume` into OUTDIR/shard-I-of-N. With N given,
# the task id is the shard number (1..N), so some shards can be run again alone
# (`sbatch --array=2,5 … SCENE OUTDIR 8`); without it, N is the array's size and shards are
# numbered from the array's first id. Every completed realization is journaled there, so a task that is
# requeued (node failure, preemption, or its own requeue at the time limit, below) continues
# where it stopped instead of starting over. When all tasks have ended, stir-merge.sbatch
# combines the shards into OUTDIR/merged, bitwise identical to the run in one piece.
#
# Signals:
# - USR1, 5 minutes before the time limit (--signal=B:USR1@300, to this script only): passed
#   on to stir as TERM; stir abandons the realizations in flight, writes partial outputs and
#   exits with code 3, and the task requeues itself (at most STIR_MAX_REQUEUE times, default
#   20). SLURM starts a requeued task again after its requeue delay (about 2 minutes).
# - TERM or INT (`scancel`, preemption, SLURM ending the job): passed on to stir likewise, and
#   the task ends with stir's code, without requeueing, so `scancel` cancels. SLURM may signal
#   stir directly too; stir takes any later TERM as the same request (it never cuts the
#   shutdown short), and the script passes on one signal only, so stir writes its partial set.
# Any other exit code of stir ends the task with that code.
#
# Environment: STIR (the binary, default `stir` on PATH), STIR_MAX_REQUEUE.
#SBATCH --job-name=stir-shard
#SBATCH --cpus-per-task=4
#SBATCH --time=04:00:00
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --signal=B:USR1@300
#SBATCH --output=stir-shard-%A_%a.log

set -u
if [ $# -lt 2 ] || [ $# -gt 3 ]; then
    echo "usage: sbatch --array=1-N $0 SCENE.toml OUTDIR [N]" >&2
    exit 2
fi
scene=$1
outdir=$2
: "${SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch --array=1-N}"
if [ $# -eq 3 ]; then
    n=$3
    i=$SLURM_ARRAY_TASK_ID
    if ! [ "$i" -ge 1 ] 2>/dev/null || ! [ "$i" -le "$n" ] 2>/dev/null; then
        echo "stir-array: array task id $i is not a shard of 1..$n" >&2
        exit 2
    fi
else
    first=${SLURM_ARRAY_TASK_MIN:-1}
    if [ -n "${SLURM_ARRAY_TASK_COUNT:-}" ]; then
        n=$SLURM_ARRAY_TASK_COUNT
    else
        n=$((${SLURM_ARRAY_TASK_MAX:?} - first + 1))
    fi
    # Arrays may start at 0 or 1: shards are numbered 1..N.
    i=$((SLURM_ARRAY_TASK_ID - first + 1))
fi
dir="$outdir/shard-$i-of-$n"
mkdir -p "$outdir"
task="${SLURM_ARRAY_JOB_ID:-$SLURM_JOB_ID}_$SLURM_ARRAY_TASK_ID"
echo "stir-array: task $task: shard $i/$n into $dir on ${HOSTNAME:-?} (restart ${SLURM_RESTART_COUNT:-0})" >&2

"${STIR:-stir}" run "$scene" --shard "$i/$n" --resume --out "$dir" \
    --threads "${SLURM_CPUS_PER_TASK:-0}" &
pid=$!
# Why stir was stopped: "timelimit" (USR1) requeues; "cancel" (TERM, INT) does not, and wins.
reason=
forwarded=0
stop() {
    if [ "$1" = cancel ] || [ -z "$reason" ]; then
        reason=$1
    fi
    # One signal only: stir needs no more (a later TERM changes nothing; SLURM's own KILL
    # after KillWait is the end of any wait).
    if [ $forwarded -eq 0 ]; then
        forwarded=1
        kill -TERM "$pid" 2>/dev/null
    fi
}
trap 'stop timelimit' USR1
trap 'stop cancel' TERM INT
rc=0
while :; do
    wait "$pid"
    rc=$?
    # `wait` also returns when a trapped signal arrives; stir may still be writing.
    kill -0 "$pid" 2>/dev/null || break
done
# A signal that came as stir ended returned from `wait` with 128 + its number: ask again
# (bash keeps the status of an ended child).
if [ $rc -gt 128 ]; then
    wait "$pid" 2>/dev/null
    r=$?
    [ $r -ne 127 ] && rc=$r
fi
if [ $rc -eq 3 ]; then
    restarts=${SLURM_RESTART_COUNT:-0}
    if [ "$reason" != timelimit ]; then
        echo "stir-array: shard $i/$n interrupted (${reason:-stir was signalled}); not requeued: continue with \`sbatch --array=$i stir-array.sbatch $scene $outdir $n\`" >&2
    elif [ "$restarts" -lt "${STIR_MAX_REQUEUE:-20}" ]; then
        echo "stir-array: shard $i/$n stopped before the time limit; requeueing (restart $((restarts + 1)))" >&2
        scontrol requeue "$task"
    else
        echo "stir-array: shard $i/$n stopped at the time limit $restarts times; giving up: continue with \`sbatch --array=$i stir-array.sbatch $scene $outdir $n\`" >&2
    fi
fi
exit $rc
