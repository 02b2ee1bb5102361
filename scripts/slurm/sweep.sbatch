#!/usr/bin/env bash
# One shard of an `iivs sweep` per task of a Slurm job array.
#
#   sbatch --array=1-N scripts/slurm/sweep.sbatch SWEEP_DIR N [iivs sweep arguments...]
#   scripts/slurm/merge SWEEP_DIR            # once the array has finished
#
# For example, from the repository on a login node (the binary built there, cargo build --release):
#   sbatch --array=1-8 scripts/slurm/sweep.sbatch out/phi_h 8 \
#       --vary camera.phi=-0.6:0.6:40 --vary 'camera.h=[0.5,1,2]' --set sim.duration=20
#
# Arguments
#   SWEEP_DIR  the sweep's folder. Task I writes SWEEP_DIR/shard_I/ (sweep.csv, sweep.json, the
#              iivs output in task.log, one line of status in task.status) and SWEEP_DIR/sweep.args
#              (what was submitted, which scripts/slurm/merge reads to print a rerun command).
#              A relative SWEEP_DIR (and any relative path among the sweep arguments) is
#              taken from the job's folder: the submission folder, unless sbatch --chdir.
#   N          the shard count. The array must cover 1..N; N is not read from the array so that a
#              rerun of some tasks only (sbatch --array=3 ... with the same arguments) runs the
#              same shards.
#   the rest   handed to `iivs sweep` as they are: a scenario file, --vary, --samples, --seed,
#              --set, --no-figure, --threads. Not --shard or --out: this script sets them.
# Environment
#   IIVS       the iivs binary (default: target/release/iivs of the job's folder if it is
#              there, else iivs on PATH)
# Threads per task: --threads if given, else SLURM_CPUS_PER_TASK (sbatch -c), else 1.
#
# The #SBATCH lines are defaults: options given to sbatch on its command line win over them.
#SBATCH --job-name=iivs-sweep
#SBATCH --array=1-4
#SBATCH --cpus-per-task=1
#SBATCH --output=slurm-%x-%A_%a.out

set -uo pipefail

die() {
    echo "sweep.sbatch: $*" >&2
    exit 2
}

[[ -n "${SLURM_ARRAY_TASK_ID:-}" ]] ||
    die "not a job-array task; submit it: sbatch --array=1-N $0 SWEEP_DIR N [iivs sweep arguments]"
(($# >= 2)) || die "usage: sbatch --array=1-N sweep.sbatch SWEEP_DIR N [iivs sweep arguments]"
SWEEP_DIR=$1
N=$2
shift 2
[[ "$N" =~ ^[1-9][0-9]*$ ]] || die "N (the shard count) must be a positive integer, not '$N'"
I=$SLURM_ARRAY_TASK_ID
((I >= 1 && I <= N)) || die "array task $I is outside the shards 1..$N (use --array=1-$N)"
threads=(--threads "${SLURM_CPUS_PER_TASK:-1}")
for a in "$@"; do
    case $a in
    --shard | --shard=* | --out | --out=*) die "do not pass $a: the script sets it" ;;
    --threads | --threads=*) threads=() ;;
    esac
done

submit_dir=$PWD # the job's folder: the submission folder unless sbatch was given --chdir
[[ "$SWEEP_DIR" == /* ]] || SWEEP_DIR=$submit_dir/$SWEEP_DIR
SWEEP_DIR=$(realpath -m -- "$SWEEP_DIR") || die "cannot resolve SWEEP_DIR $SWEEP_DIR"
if [[ -z "${IIVS:-}" ]]; then
    if [[ -x "$submit_dir/target/release/iivs" ]]; then
        IIVS=$submit_dir/target/release/iivs
    else
        IIVS=$(command -v iivs) || die "no iivs binary: set IIVS=/path/to/iivs (or build target/release/iivs)"
    fi
fi
[[ "$IIVS" == */* && "$IIVS" != /* ]] && IIVS=$submit_dir/$IIVS
[[ -x "$IIVS" ]] || die "IIVS=$IIVS is not an executable"

dir=$SWEEP_DIR/shard_$I
mkdir -p "$dir" || die "cannot create $dir"

# What was submitted, for scripts/slurm/merge (every task writes the same, atomically).
record=$(mktemp "$SWEEP_DIR/.sweep.args.XXXXXX") || die "cannot write in $SWEEP_DIR"
{
    echo "# written by sweep.sbatch, job ${SLURM_ARRAY_JOB_ID:-?} task $I"
    printf 'SUBMIT_DIR=%q\n' "$submit_dir"
    printf 'SWEEP_DIR=%q\n' "$SWEEP_DIR"
    printf 'SHARDS=%q\n' "$N"
    printf 'RECORDED_IIVS=%q\n' "$IIVS"
    printf 'RECORDED_PARTITION=%q\n' "${SLURM_JOB_PARTITION:-}"
    printf 'RECORDED_CPUS=%q\n' "${SLURM_CPUS_PER_TASK:-}"
    printf 'SWEEP_ARGS=('
    printf ' %q' "$@"
    printf ' )\n'
} >"$record" && mv -f "$record" "$SWEEP_DIR/sweep.args"

# An earlier attempt of this shard (cancelled, killed at its time limit, or its node lost)
# left its finished rows in sweep.csv: --resume keeps them and runs only the runs they lack.
# Files of another sweep there fail the task, naming them (never merged as this one's).
task="job ${SLURM_ARRAY_JOB_ID:-?}_${I} on $(hostname)"
echo "running: $task since $(date -u +%FT%TZ)" >"$dir/task.status"
# On SIGTERM (scancel, the time limit) iivs is told too and waited for: it stops its runs and
# writes sweep.json beside the rows it streamed; exiting at once let Slurm kill it mid-write.
pid=
on_term() {
    echo "killed (SIGTERM: scancel or time limit): $task at $(date -u +%FT%TZ)" >"$dir/task.status"
    if [[ -n "$pid" ]]; then
        kill -TERM "$pid" 2>/dev/null
        wait "$pid"
    fi
    cat "$dir/task.log"
    exit 143
}
trap on_term TERM

"$IIVS" sweep "$@" --shard "$I/$N" "${threads[@]}" --resume --out "$dir" >"$dir/task.log" 2>&1 &
pid=$!
wait "$pid"
rc=$?
pid=
cat "$dir/task.log"
if ((rc == 0)); then
    echo "finished: $task at $(date -u +%FT%TZ)" >"$dir/task.status"
else
    echo "failed with exit $rc: $task at $(date -u +%FT%TZ) (see $dir/task.log)" >"$dir/task.status"
fi
exit $rc
