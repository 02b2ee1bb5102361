#!/usr/bin/env bash
# End-to-end test of scripts/slurm/{sweep.sbatch,merge} on a one-node Slurm started here:
#
#   scripts/slurm/test.sh          # as root; builds target/debug/iivs (cargo build) and tests it
#   IIVS=/path/to/iivs scripts/slurm/test.sh     # tests that binary (CI: the one cargo test built)
#
# It installs slurm-wlm and munge with apt-get if they are missing, then, all under one temporary
# folder: a munge key and munged on its own socket, a slurm.conf for this host (one node, two CPUs,
# free ports of its own), slurmctld and slurmd started with -f on it. It never reads or changes
# /etc/slurm, /etc/munge or a running Slurm or munge of the machine.
#
#   1. A 4-task array of a 40-run Section V sweep; merge; the merged sweep.csv must equal the
#      unsharded `iivs sweep` of the same seed but for the wall_seconds column.
#   2. The same array with task 3 failing once (a wrapper around iivs): Slurm must record it
#      FAILED, merge must name shard 3 and print the rerun command; that command, run as printed,
#      reruns task 3 only, and the merge then succeeds with the same CSV.
#   3. scancel of a running task (task 1 of a 2-task array of longer runs): the shard
#      keeps the rows it had finished (sweep.csv streamed, the script waits for iivs on
#      SIGTERM), merge names the runs missing, and the printed rerun runs only those (its log
#      says how many rows it kept); the merge then equals the unsharded sweep.
#
# Where Slurm cannot be started (not root, no apt-get, packages not installable, a daemon that
# does not come up) it prints one line "slurm test skipped: <why>" and exits 0. Once the node is
# up, anything wrong is a failure (exit 1). The daemons it started are stopped, by their pid
# files, and the folder removed, whatever happens.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)
started=$(date +%s)

skip() { # IIVS_SLURM_TEST_REQUIRED=1 turns a skip into a failure (on a machine known to run it)
    if [[ "${IIVS_SLURM_TEST_REQUIRED:-}" == 1 ]]; then
        echo "slurm test FAILED (required, would skip): $*" >&2
        exit 1
    fi
    echo "slurm test skipped: $*"
    exit 0
}
fail() {
    echo "slurm test FAILED: $*" >&2
    exit 1
}

# --- Slurm and munge installed? ---------------------------------------------------------------
[[ $(id -u) == 0 ]] || skip "needs root to start slurmctld, slurmd and munged (running as $(id -un))"
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
    command -v apt-get >/dev/null || skip "slurm-wlm and munge are not installed and there is no apt-get"
    echo "installing slurm-wlm and munge (apt-get)"
    if ! (export DEBIAN_FRONTEND=noninteractive
        apt-get update -qq && apt-get install -y -qq --no-install-recommends slurm-wlm munge) >/tmp/iivs-slurm-apt.log 2>&1; then
        skip "apt-get install slurm-wlm munge failed: $(tail -n 1 /tmp/iivs-slurm-apt.log)"
    fi
fi
for c in slurmctld slurmd munged sbatch squeue scontrol sinfo scancel; do
    command -v "$c" >/dev/null || skip "$c is not on PATH after installing slurm-wlm and munge"
done

# --- the iivs binary ---------------------------------------------------------------------------
if [[ -z "${IIVS:-}" ]]; then
    (cd "$repo" && cargo build --quiet) || fail "cargo build"
    IIVS=$repo/target/debug/iivs
fi
[[ -x "$IIVS" ]] || fail "IIVS=$IIVS is not an executable"

# --- a temporary folder and cleanup ------------------------------------------------------------
T=$(mktemp -d /tmp/iivs-slurm-test.XXXXXX)
chmod 755 "$T"
jobs_submitted=()
stop_pidfile() { # name pidfile: stops that daemon if the pid is still it
    local name=$1 file=$2 pid
    [[ -f "$file" ]] || return 0
    pid=$(cat "$file" 2>/dev/null) || return 0
    [[ "$pid" =~ ^[0-9]+$ ]] || return 0
    [[ "$(cat "/proc/$pid/comm" 2>/dev/null)" == "$name" ]] || return 0
    kill "$pid" 2>/dev/null || return 0
    for _ in $(seq 50); do
        kill -0 "$pid" 2>/dev/null || return 0
        sleep 0.1
    done
    kill -9 "$pid" 2>/dev/null || true
}
cleanup() {
    local rc=$?
    set +e
    if ((${#jobs_submitted[@]})) && [[ -f "$T/slurm.conf" ]]; then
        SLURM_CONF=$T/slurm.conf timeout 10 scancel "${jobs_submitted[@]}" 2>/dev/null
    fi
    stop_pidfile slurmd "$T/slurmd.pid"
    stop_pidfile slurmctld "$T/slurmctld.pid"
    stop_pidfile munged "$T/munge/munged.pid"
    if ((rc != 0)) && [[ -d "$T/log" ]]; then
        for f in "$T"/log/*.log; do
            echo "--- last lines of $(basename "$f")" >&2
            tail -n 15 "$f" >&2
        done
    fi
    rm -rf "$T"
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# --- munged on a socket and key of its own -----------------------------------------------------
mkdir -p "$T/munge" "$T/state" "$T/spool" "$T/log" "$T/work"
chmod 700 "$T/munge"
dd if=/dev/urandom of="$T/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$T/munge/munge.key"
munge_socket=$T/munge/socket
munged --force --socket="$munge_socket" --key-file="$T/munge/munge.key" \
    --pid-file="$T/munge/munged.pid" --log-file="$T/log/munged.log" --seed-file="$T/munge/seed" ||
    skip "munged does not start: $(tail -n 1 "$T/log/munged.log" 2>/dev/null)"
for _ in $(seq 50); do
    [[ -S "$munge_socket" ]] && break
    sleep 0.1
done
[[ -S "$munge_socket" ]] || skip "munged started but made no socket"

# --- slurm.conf: this host, free ports ---------------------------------------------------------
port_free() { ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
ports=()
while ((${#ports[@]} < 2)); do
    p=$((20000 + RANDOM % 30000))
    port_free "$p" && [[ " ${ports[*]} " != *" $p "* ]] && ports+=("$p")
done
node=$(hostname -s)
cat >"$T/slurm.conf" <<EOF
ClusterName=iivstest
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=${ports[0]}
SlurmdPort=${ports[1]}
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$munge_socket
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/log/slurmctld.log
SlurmdLogFile=$T/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
SlurmdParameters=config_overrides
MinJobAge=600
NodeName=$node NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=debug Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$T/slurm.conf
slurmctld -f "$SLURM_CONF" || skip "slurmctld does not start: $(tail -n 1 "$T/log/slurmctld.log" 2>/dev/null)"
slurmd -f "$SLURM_CONF" -N "$node" || skip "slurmd does not start: $(tail -n 1 "$T/log/slurmd.log" 2>/dev/null)"
state=
for _ in $(seq 60); do
    state=$(timeout 5 sinfo -h -n "$node" -o %T 2>/dev/null || true)
    [[ "$state" == idle ]] && break
    sleep 0.5
done
[[ "$state" == idle ]] ||
    skip "the node did not come up idle in 30 s (state '${state:-none}'): $(grep -h error "$T"/log/slurm*.log | tail -n 1)"
version=$(sinfo --version)
echo "$version up on node $node (ports ${ports[*]}) in $(($(date +%s) - started)) s"

# --- from here on, anything wrong is a failure -------------------------------------------------
sweep_args=(--vary camera.phi=-0.6:0.6:5 --vary 'camera.h=[0.5,1,1.5,2]'
    --vary 'robot.plant_mass_scale=uniform(0.8,1.2)' --samples 2 --seed 7 --set sim.duration=3)

submit() { # sbatch arguments...: submits from $T/work and prints the job id
    local out id
    out=$(cd "$T/work" && sbatch "$@") || fail "sbatch $*"
    id=${out##* }
    [[ "$id" =~ ^[0-9]+$ ]] || fail "sbatch said '$out'"
    echo "$id"
}
wait_job() { # job id: waits (bounded) until no task of it is pending or running
    local id=$1 left
    for _ in $(seq 240); do
        left=$(squeue -h -j "$id" -t PD,R,CG,S,CF -o %i 2>/dev/null || true)
        [[ -z "$left" ]] && return 0
        sleep 0.5
    done
    fail "job $id not done after 120 s: $(squeue -h -j "$id" -o '%i %T %R' | paste -sd ';')"
}
task_states() { # job id: "task:state" of each array task, sorted
    scontrol -o show job "$1" | sed -n 's/.*ArrayTaskId=\([0-9]*\).* JobState=\([A-Z_]*\).*/\1:\2/p' | sort -n | paste -sd ' '
}
without_wall() { # csv: the file without its wall_seconds column (found by header name)
    awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "wall_seconds") w = i; if (!w) exit 3 }
        { out = ""; sep = ""; for (i = 1; i <= NF; i++) if (i != w) { out = out sep $i; sep = "," } print out }' "$1"
}
same_as_whole() { # merged csv
    [[ -f "$1" ]] || fail "no merged CSV $1"
    without_wall "$T/whole/sweep.csv" >"$T/whole.nowall"
    without_wall "$1" >"$T/merged.nowall" || fail "$1 has no wall_seconds column"
    (($(wc -l <"$1") == 41)) || fail "$1 has $(wc -l <"$1") lines, not a header and 40 rows"
    diff -q "$T/whole.nowall" "$T/merged.nowall" >/dev/null ||
        fail "merged $1 differs from the unsharded sweep: $(diff "$T/whole.nowall" "$T/merged.nowall" | head -n 5)"
}

"$IIVS" sweep "${sweep_args[@]}" --no-figure --threads 2 --out "$T/whole" >/dev/null ||
    fail "the unsharded iivs sweep"

# 1. The array, merged, equals the unsharded sweep.
export IIVS
id=$(submit --array=1-4 "$here/sweep.sbatch" "$T/ok" 4 "${sweep_args[@]}")
jobs_submitted+=("$id")
wait_job "$id"
states=$(task_states "$id")
[[ "$states" == "1:COMPLETED 2:COMPLETED 3:COMPLETED 4:COMPLETED" ]] ||
    fail "array $id ended with task states $states: $(cat "$T"/ok/shard_*/task.log 2>/dev/null | tail -n 5)"
"$here/merge" "$T/ok" >"$T/merge_ok.out" 2>&1 || fail "merge of a finished array: $(cat "$T/merge_ok.out")"
same_as_whole "$T/ok/sweep.csv"
[[ -s "$T/ok/sweep.png" ]] || fail "merge drew no sweep.png"
echo "array of 4 shards merged: the 40 rows equal the unsharded sweep's (but for wall_seconds)"

# 2. Task 3 fails once; merge names it; its rerun command completes the sweep.
cat >"$T/flaky-iivs" <<EOF
#!/usr/bin/env bash
# iivs, except that shard 3/4 fails the first time (a node that went wrong).
if [[ " \$* " == *" 3/4 "* ]] && mkdir "$T/flaky.failed" 2>/dev/null; then
    echo "flaky-iivs: failing shard 3/4 on purpose" >&2
    exit 3
fi
exec $(printf %q "$IIVS") "\$@"
EOF
chmod +x "$T/flaky-iivs"
id=$(IIVS=$T/flaky-iivs submit --array=1-4 "$here/sweep.sbatch" "$T/fail" 4 "${sweep_args[@]}")
jobs_submitted+=("$id")
wait_job "$id"
states=$(task_states "$id")
[[ "$states" == "1:COMPLETED 2:COMPLETED 3:FAILED 4:COMPLETED" ]] ||
    fail "array $id with task 3 failing ended with task states $states"
if "$here/merge" "$T/fail" >"$T/merge_fail.out" 2>&1; then
    fail "merge passed with shard 3 failed: $(cat "$T/merge_fail.out")"
fi
grep -q '^shards to rerun: 3$' "$T/merge_fail.out" || fail "merge did not name shard 3: $(cat "$T/merge_fail.out")"
grep -q '^  shard 3: failed with exit 3' "$T/merge_fail.out" ||
    fail "merge did not give shard 3's status: $(cat "$T/merge_fail.out")"
[[ ! -e "$T/fail/sweep.csv" ]] || fail "a failed merge wrote $T/fail/sweep.csv"
rerun=$(grep -A1 '^merge: rerun just those array tasks' "$T/merge_fail.out" | sed -n '2s/^  //p')
[[ "$rerun" == *" sbatch --array=3 "* ]] || fail "merge printed no 'sbatch --array=3' command: $(cat "$T/merge_fail.out")"
echo "failed task 3 named by merge; rerunning it as told: ${rerun#* && }"
out=$(env -u IIVS bash -c "$rerun") || fail "the printed rerun command: $out"
rid=${out##* }
[[ "$rid" =~ ^[0-9]+$ ]] || fail "the rerun command said '$out'"
jobs_submitted+=("$rid")
wait_job "$rid"
states=$(task_states "$rid")
[[ "$states" == "3:COMPLETED" ]] || fail "the rerun $rid ended with task states '$states', not task 3 alone completed"
"$here/merge" "$T/fail" >"$T/merge_fail2.out" 2>&1 || fail "merge after the rerun: $(cat "$T/merge_fail2.out")"
same_as_whole "$T/fail/sweep.csv"
echo "after rerunning task 3 only, the merge equals the unsharded sweep"

# 3. scancel a running task: its finished rows stay, and a rerun runs only the missing ones.
long_args=(--vary camera.phi=-0.3:0.3:24 --set sim.duration=200)
"$IIVS" sweep "${long_args[@]}" --no-figure --threads 2 --out "$T/long_whole" >/dev/null ||
    fail "the unsharded long sweep"
id=$(submit --array=1-2 "$here/sweep.sbatch" "$T/cancel" 2 "${long_args[@]}" --no-figure)
jobs_submitted+=("$id")
csv=$T/cancel/shard_1/sweep.csv
for _ in $(seq 600); do
    (($( (cat "$csv" 2>/dev/null || true) | wc -l) >= 4)) && break
    sleep 0.1
done
(($(wc -l <"$csv") >= 4)) || fail "shard 1 of job $id wrote no 3 rows in 60 s"
scancel "${id}_1" || fail "scancel ${id}_1"
wait_job "$id"
grep -q '^killed (SIGTERM' "$T/cancel/shard_1/task.status" ||
    fail "shard 1's status after scancel: $(cat "$T/cancel/shard_1/task.status")"
kept=$(($(wc -l <"$csv") - 1))
((kept >= 3 && kept < 12)) || fail "shard 1 kept $kept rows after scancel (of 12)"
head -n $((kept + 1)) "$csv" >"$T/cancel_kept.csv"
if "$here/merge" "$T/cancel" >"$T/merge_cancel.out" 2>&1; then
    fail "merge passed after scancel: $(cat "$T/merge_cancel.out")"
fi
grep -q "did not finish: $kept of 12 runs, missing runs $kept..11" "$T/merge_cancel.out" ||
    fail "merge did not name shard 1's missing runs: $(cat "$T/merge_cancel.out")"
rerun=$(grep -A1 '^merge: rerun just those array tasks' "$T/merge_cancel.out" | sed -n '2s/^  //p')
[[ "$rerun" == *" sbatch --array=1 "* ]] || fail "merge printed no rerun of task 1: $(cat "$T/merge_cancel.out")"
echo "scancel: shard 1 kept $kept finished rows; rerunning: ${rerun#* && }"
out=$(env -u IIVS bash -c "$rerun") || fail "the printed rerun command: $out"
rid=${out##* }
[[ "$rid" =~ ^[0-9]+$ ]] || fail "the rerun command said '$out'"
jobs_submitted+=("$rid")
wait_job "$rid"
grep -q "kept $kept finished rows" "$T/cancel/shard_1/task.log" ||
    fail "the rerun of shard 1 did not keep its $kept rows: $(cat "$T/cancel/shard_1/task.log")"
cmp -s "$T/cancel_kept.csv" <(head -n $((kept + 1)) "$csv") || fail "the rerun changed the kept rows"
"$here/merge" "$T/cancel" >"$T/merge_cancel2.out" 2>&1 || fail "merge after the rerun: $(cat "$T/merge_cancel2.out")"
without_wall "$T/long_whole/sweep.csv" >"$T/long_whole.nowall"
without_wall "$T/cancel/sweep.csv" >"$T/long_merged.nowall"
diff -q "$T/long_whole.nowall" "$T/long_merged.nowall" >/dev/null ||
    fail "the merge after scancel and rerun differs from the unsharded sweep"
echo "after scancel and a rerun of the missing runs only, the merge equals the unsharded sweep"
echo "slurm test passed ($version) in $(($(date +%s) - started)) s"
