#!/usr/bin/env bash
# Integration test `make test-cluster`: the quick workflow on a real (local, single-node) Slurm cluster.
#
# 1. brings the cluster up (tests/cluster/slurm.sh up: installs slurm + munge if needed, loopback only);
# 2. runs the quick configuration twice, at the same time, in scratch copies of the workflow: locally
#    (workflow/profiles/default) and through the Slurm executor (workflow/profiles/slurm, unchanged but for
#    keeping the Slurm logs of successful jobs and checking job status sooner);
# 3. checks (tests/cluster/check_cluster_run.py) that every non-local job ran as a Slurm job, and that the
#    results equal those of the local run apart from isolator.compare.VOLATILE (times, provenance);
# 4. tears the cluster down, also on failure or interruption.
# Each Snakemake run has a hard timeout (ISOLATOR_CLUSTER_RUN_TIMEOUT seconds, default 1080). The scratch
# directory is removed on success and kept on failure (its path is printed).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
PY=${PY:-$ROOT/.venv/bin/python}
RUN_TIMEOUT=${ISOLATOR_CLUSTER_RUN_TIMEOUT:-1080}
SLURM_SH=(bash "$ROOT/tests/cluster/slurm.sh")
WORK=$(mktemp -d "${TMPDIR:-/tmp}/isolator-cluster-test.XXXXXX")
T0=$SECONDS

LOCAL_PID=""
SLURM_PID=""

cleanup() {
    local rc=$?
    trap - EXIT
    trap "" INT TERM HUP  # a second signal (timeout signals us, then our process group) must not cut cleanup short
    # our own Snakemake runs, if still going: each is the process group of its `timeout` (TERM, then KILL)
    local pid t
    for pid in $LOCAL_PID $SLURM_PID; do
        kill -0 "$pid" 2>/dev/null || continue
        kill -TERM -- "-$pid" 2>/dev/null || true
        for t in $(seq 1 30); do kill -0 -- "-$pid" 2>/dev/null || break; sleep 0.5; done
        kill -KILL -- "-$pid" 2>/dev/null || true
        wait "$pid" 2>/dev/null || true
    done
    # then whatever Slurm jobs of this run are still queued or running, then the cluster
    if command -v scancel >/dev/null && [[ -s $WORK/slurm_run_name ]]; then
        scancel --name "$(<"$WORK/slurm_run_name")" 2>/dev/null || true
    fi
    "${SLURM_SH[@]}" down || rc=$((rc ? rc : 1))
    if [[ $rc -eq 0 ]]; then
        rm -rf "$WORK"
        echo "test-cluster: passed in $((SECONDS - T0)) s"
    else
        echo "test-cluster: FAILED (exit $rc) after $((SECONDS - T0)) s; scratch kept in $WORK" >&2
    fi
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM HUP

copy_workflow() {  # the tracked workflow files, as tests/conftest.py copy_workflow does
    mkdir -p "$1/results"
    cp -a "$ROOT/Snakefile" "$ROOT/workflow" "$ROOT/config" "$ROOT/notebooks" "$1/"
    find "$1" -name __pycache__ -prune -exec rm -rf {} +
}

run_snakemake() {  # dir output profile args...: Snakemake in dir, in the background, with a hard timeout
    local dir=$1 out=$2 profile=$3
    shift 3
    cd "$dir"
    # timeout makes itself the leader of a new process group holding the run and its local jobs
    exec timeout --kill-after=20 "$RUN_TIMEOUT" "$PY" -m snakemake \
        --workflow-profile "workflow/profiles/$profile" --configfile config/quick.yaml "$@" >"$out" 2>&1
}

show_failure() {  # what output
    echo "test-cluster: the $1 run failed; the end of its output ($2):" >&2
    tail -n 60 "$2" >&2 || true
}

"${SLURM_SH[@]}" up
echo "test-cluster: cluster up after $((SECONDS - T0)) s"
copy_workflow "$WORK/local"
copy_workflow "$WORK/slurm"

# The Slurm run: the slurm profile as a user runs it, plus keeping the Slurm logs of successful jobs
# (checked below) and a first status check after 5 s instead of 20 s (the jobs here take seconds).
(run_snakemake "$WORK/slurm" "$WORK/slurm.out" slurm \
    --slurm-keep-successful-logs --slurm-init-seconds-before-status-checks 5) &
SLURM_PID=$!
# The local reference run, meanwhile (the Slurm run mostly waits for its jobs).
(run_snakemake "$WORK/local" "$WORK/local.out" default) &
LOCAL_PID=$!

# this run's Slurm job name (the executor's run id): for the checks, and for cleanup to cancel its jobs
for _ in $(seq 1 120); do
    name=$(sed -n 's/.*SLURM run ID: \([0-9A-Za-z_-]*\).*/\1/p' "$WORK/slurm.out" 2>/dev/null | head -n 1)
    if [[ -n $name ]]; then echo "$name" >"$WORK/slurm_run_name"; break; fi
    kill -0 "$SLURM_PID" 2>/dev/null || break
    sleep 1
done

rc=0
wait "$SLURM_PID" || rc=$?
SLURM_PID=""
[[ $rc -eq 0 ]] || { show_failure Slurm "$WORK/slurm.out"; exit 1; }
echo "test-cluster: Slurm run done after $((SECONDS - T0)) s"
wait "$LOCAL_PID" || rc=$?
LOCAL_PID=""
[[ $rc -eq 0 ]] || { show_failure local "$WORK/local.out"; exit 1; }
echo "test-cluster: local run done after $((SECONDS - T0)) s"

"$PY" "$ROOT/tests/cluster/check_cluster_run.py" --local "$WORK/local" --slurm "$WORK/slurm" \
    --run-name "$(cat "$WORK/slurm_run_name" 2>/dev/null || true)"
