#!/usr/bin/env bash
# A real Slurm, not a mock: starts a one-node cluster on localhost (slurmctld + slurmd,
# 2 CPUs, a generated slurm.conf), submits a 4-trial search as a job array with `empathic
# train --slurm --submit` and a tiny `eval paper --slurm --submit` (a task per cohort),
# waits for their final jobs, and checks that the results equal local runs' with the
# same seed. It needs root (the daemons run as root) and
# Debian's slurm-wlm and munge: `--install` installs them when missing. It says when it
# skips, and why. The test suite runs it (tests/integration/slurm_cluster.rs) with the
# binary cargo built; .ci/run installs the packages first.
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
NAME=tests/slurm/run.sh

skip() { echo "$NAME: SKIPPED: $*"; exit 0; }
fail() { echo "$NAME: FAILED: $*" >&2; exit 1; }

[ "$(id -u)" = 0 ] || skip "needs root to start slurmctld, slurmd and munged"
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
    [ "${1:-}" = --install ] || skip "slurm-wlm and munge are not installed ($NAME --install installs them)"
    echo "$NAME: installing slurm-wlm and munge from Debian's packages"
    if ! (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge) >/tmp/empathic-slurm-install.log 2>&1; then
        skip "slurm-wlm and munge could not be installed (log: /tmp/empathic-slurm-install.log)"
    fi
fi
BIN=${EMPATHIC_BIN:-$ROOT/target/debug/empathic}
[ -x "$BIN" ] || cargo build --quiet
[ -x "$BIN" ] || fail "no binary at $BIN"

WORK=$(mktemp -d /tmp/empathic-slurm.XXXXXX)
started=()
cleanup() {
    local status=$?
    set +e
    # Only this script's own cluster: never another controller's jobs.
    if [ "${SLURM_CONF:-}" = "$WORK/slurm.conf" ]; then scancel --quiet --user=root 2>/dev/null || true; fi
    local pids=()
    for pid_file in "${started[@]}"; do
        [ -f "$pid_file" ] && pids+=("$(cat "$pid_file")")
    done
    [ ${#pids[@]} -gt 0 ] && kill "${pids[@]}" 2>/dev/null
    # The daemons write their state while stopping: remove the folder once they are gone.
    for _ in $(seq 50); do
        alive=0
        for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
        [ $alive = 0 ] && break
        sleep 0.1
    done
    for _ in 1 2 3; do
        rm -rf "$WORK" 2>/dev/null && break
        sleep 0.5
    done
    exit "$status"
}
trap cleanup EXIT

# munge: the key the package made (or a new one), the daemon unless one runs already.
mkdir -p /etc/munge /var/lib/munge /var/log/munge /run/munge
if [ ! -s /etc/munge/munge.key ]; then
    dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
fi
chmod 0400 /etc/munge/munge.key
if ! munge -n >/dev/null 2>&1; then
    if id munge >/dev/null 2>&1; then
        chown -R munge:munge /etc/munge /var/lib/munge /var/log/munge /run/munge
        runuser -u munge -- munged || fail "munged did not start"
        started+=(/run/munge/munged.pid)
    else
        munged --force || fail "munged did not start"
        started+=(/run/munge/munged.pid)
    fi
fi
munge -n | unmunge >/dev/null || fail "munge cannot encode and decode a credential"

# One node, this host, 2 CPUs; no cgroups to manage here, hence linuxproc and task/none.
HOST=$(hostname -s)
# Ports of this run only, so no other cluster (or a stale one) answers in its place.
PORT=$(( 20000 + (RANDOM % 10000) * 2 ))
MEMORY_MB=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024 ))
mkdir -p "$WORK/state" "$WORK/spool"
export SLURM_CONF=$WORK/slurm.conf
cat > "$SLURM_CONF" <<CONF
ClusterName=empathic-test
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/slurmctld.log
SlurmdLogFile=$WORK/slurmd.log
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=2 RealMemory=$MEMORY_MB State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld -i || fail "slurmctld did not start (log: $WORK/slurmctld.log)"
started+=("$WORK/slurmctld.pid")
slurmd || fail "slurmd did not start (log: $WORK/slurmd.log)"
started+=("$WORK/slurmd.pid")
for _ in $(seq 60); do
    sinfo -h -o %T 2>/dev/null | grep -qx idle && break
    sleep 0.5
done
sinfo -h -o %T | grep -qx idle || { cat "$WORK/slurmctld.log" "$WORK/slurmd.log" >&2; fail "the node never became idle"; }
echo "$NAME: one-node cluster up ($HOST, 2 CPUs, Slurm $(sinfo -V | awk '{print $2}'))"

# The same search twice: here, and as a job array with a dependent final job.
SEARCH=(--sessions "$ROOT/sessions" --search 4 --epochs 2 --repetitions 1 --seed 11)
"$BIN" train "${SEARCH[@]}" --out "$WORK/local" >/dev/null 2>"$WORK/local.err" || { cat "$WORK/local.err" >&2; fail "the local run failed"; }
"$BIN" train "${SEARCH[@]}" --out "$WORK/cluster" --slurm --submit --parallel 2 >"$WORK/submit.out" 2>"$WORK/submit.err" \
    || { cat "$WORK/submit.err" >&2; fail "submitting failed"; }
FINAL=$(awk '/^final job/ {print $3}' "$WORK/submit.out")
[ -n "$FINAL" ] || fail "no final job id in: $(cat "$WORK/submit.out")"
echo "$NAME: submitted: $(tr '\n' ' ' < "$WORK/submit.out")"
for _ in $(seq 600); do
    [ -z "$(squeue -h -j "$FINAL" 2>/dev/null)" ] && break
    sleep 0.5
done
[ -z "$(squeue -h -j "$FINAL" 2>/dev/null)" ] && [ -s "$WORK/cluster/summary.json" ] || {
    squeue >&2 || true
    tail -n +1 "$WORK"/cluster/slurm/logs/* >&2 || true
    fail "the final job did not finish with a summary within 5 minutes"
}

# The merged run must be the local run.
for file in summary.json curves.csv final_0.safetensors; do
    cmp -s "$WORK/local/$file" "$WORK/cluster/$file" || fail "$file differs from the local run's"
done
diff <(sort "$WORK/local/search.jsonl") <(sort "$WORK/cluster/search.jsonl") >/dev/null \
    || fail "search.jsonl holds other trials than the local run's"
tasks=$(find "$WORK/cluster/trials" -name 'trial-*.json' | wc -l)
[ "$tasks" = 4 ] || fail "expected 4 saved trials, found $tasks"
echo "$NAME: the search: 4 array tasks and the final job give the local run's search, final model, curves and summary"

# eval paper likewise: one array task per cohort, then the evaluation and report.
PAPER=(--seed 3 --persons 2 --episodes 3 --robot-persons 1 --epochs 1 --prior-repetitions 1
    --repetitions 1 --online-trials 1)
"$BIN" eval paper "${PAPER[@]}" --out "$WORK/paper-local" >/dev/null 2>"$WORK/paper-local.err" || { cat "$WORK/paper-local.err" >&2; fail "the local eval paper failed"; }
"$BIN" eval paper "${PAPER[@]}" --out "$WORK/paper-cluster" --slurm --submit >"$WORK/paper-submit.out" 2>"$WORK/paper-submit.err" \
    || { cat "$WORK/paper-submit.err" >&2; fail "submitting eval paper failed"; }
FINAL=$(awk '/^final job/ {print $3}' "$WORK/paper-submit.out")
[ -n "$FINAL" ] || fail "no final job id in: $(cat "$WORK/paper-submit.out")"
for _ in $(seq 600); do
    [ -z "$(squeue -h -j "$FINAL" 2>/dev/null)" ] && break
    sleep 0.5
done
[ -s "$WORK/paper-cluster/report.md" ] || {
    squeue >&2 || true
    tail -n +1 "$WORK"/paper-cluster/slurm/logs/* >&2 || true
    fail "eval paper's final job did not write its report within 5 minutes"
}
for file in paper.json report.md h1/report.md null/report.md priors/priors.csv robot/report.md; do
    diff <(sed "s#$WORK/paper-cluster#$WORK/paper-local#g" "$WORK/paper-cluster/$file") "$WORK/paper-local/$file" >/dev/null \
        || fail "eval paper's $file differs from the local run's"
done
echo "$NAME: PASSED: on a one-node cluster, a 4-trial search (4 array tasks and a final job) and eval paper (a task per cohort and a final job) give the local runs' results"
