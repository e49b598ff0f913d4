#!/usr/bin/env bash
# A real single-node Slurm cluster on this machine, for the integration test `make test-cluster`.
#
#   tests/cluster/slurm.sh up      install slurm + munge (Debian packages) if missing, write the config,
#                                  start munged, slurmctld, slurmd in the background, wait until the node is idle
#   tests/cluster/slurm.sh down    stop exactly the processes `up` started (by their recorded pids)
#   tests/cluster/slurm.sh status  show the recorded daemons and the node state
#
# Needs root on Debian (bookworm: Slurm 22.05). Idempotent: `up` on a running cluster started by this
# script checks it and returns; `up` after a crash or a reboot clears the stale pids and starts afresh.
# Everything listens on loopback only: slurmctld and slurmd on 127.0.0.1 (CommunicationParameters=
# NoInAddrAny, SlurmctldHost/NodeAddr 127.0.0.1), munged on a unix socket of its own in the state directory.
#
# Pitfalls this handles (see also the README, "Running on a Slurm cluster"):
# - jobs read the configuration from /etc/slurm/slurm.conf: the executor strips SLURM_* from the job
#   environment, so SLURM_CONF would be lost inside the job. This script writes /etc/slurm/slurm.conf
#   (marked as ours; it refuses to overwrite a configuration it did not write) and removes it on `down`.
# - no accounting database: the executor must query job status with squeue, which sees finished jobs
#   only for MinJobAge seconds; MinJobAge=1800 here (the slurm profile sets status-command squeue).
# - DefMemPerCPU is set, so a job without mem_mb gets a bounded, schedulable request.
# - package installation never starts services (a temporary policy-rc.d), and waits for the dpkg lock.
set -euo pipefail

STATE=${ISOLATOR_SLURM_STATE:-/var/lib/isolator-slurm}
CONF=/etc/slurm/slurm.conf
MARKER="# written by isolator tests/cluster/slurm.sh"
CTLD_PORT=${ISOLATOR_SLURMCTLD_PORT:-6817}
SLURMD_PORT=${ISOLATOR_SLURMD_PORT:-6818}
PACKAGES=(slurmctld slurmd slurm-client munge)
DAEMONS=(slurmd slurmctld munged)  # stop order; start order is the reverse
# The node and the controller are "localhost": Slurm binds to what that name resolves to (127.0.0.1).
NODE=localhost

log() { printf 'slurm.sh: %s\n' "$*" >&2; }
die() { log "error: $*"; exit 1; }

need_root() { [[ $(id -u) -eq 0 ]] || die "must run as root (installs packages, writes $CONF)"; }

pid_of() {  # the recorded pid of daemon $1 if that process is alive, else nothing
    local f="$STATE/run/$1.pid" pid
    [[ -s $f ]] || return 0
    pid=$(<"$f")
    if [[ $pid =~ ^[0-9]+$ ]] && kill -0 "$pid" 2>/dev/null; then echo "$pid"; fi
}

install_packages() {
    local missing=()
    for bin in slurmctld slurmd sbatch squeue munged; do
        command -v "$bin" >/dev/null || missing+=("$bin")
    done
    [[ ${#missing[@]} -eq 0 ]] && return 0
    log "installing ${PACKAGES[*]} (missing: ${missing[*]})"
    local policy=/usr/sbin/policy-rc.d own_policy=0
    if [[ ! -e $policy ]]; then  # forbid package scripts to start services: we start our own
        printf '#!/bin/sh\nexit 101\n' >"$policy" && chmod 0755 "$policy" && own_policy=1
    fi
    local opts=(-o DPkg::Lock::Timeout=600 -q -y)
    if ! apt-cache show slurmctld >/dev/null 2>&1; then
        DEBIAN_FRONTEND=noninteractive apt-get "${opts[@]}" update >&2
    fi
    local rc=0
    DEBIAN_FRONTEND=noninteractive apt-get "${opts[@]}" install --no-install-recommends "${PACKAGES[@]}" >&2 || rc=$?
    if [[ $rc -ne 0 ]]; then  # stale package lists: refresh them once and retry
        log "install failed ($rc); apt-get update and one more try"
        rc=0
        DEBIAN_FRONTEND=noninteractive apt-get "${opts[@]}" update >&2 || true
        DEBIAN_FRONTEND=noninteractive apt-get "${opts[@]}" install --no-install-recommends "${PACKAGES[@]}" >&2 || rc=$?
    fi
    [[ $own_policy -eq 1 ]] && rm -f "$policy"
    [[ $rc -eq 0 ]] || die "apt-get install ${PACKAGES[*]} failed ($rc)"
}

render_config() {  # the configuration for this machine, on stdout
    # This machine's hardware as slurmd sees it (CPUs, topology, memory); RealMemory a little below the
    # measured value so that the node is never drained for "Low RealMemory".
    local hw cpus mem topo
    hw=$(slurmd -C | head -n 1)
    cpus=$(sed -n 's/.* CPUs=\([0-9]*\).*/\1/p' <<<"$hw")
    mem=$(sed -n 's/.* RealMemory=\([0-9]*\).*/\1/p' <<<"$hw")
    topo=$(grep -o 'Boards=[0-9]* SocketsPerBoard=[0-9]* CoresPerSocket=[0-9]* ThreadsPerCore=[0-9]*' <<<"$hw" || true)
    [[ -n $cpus && -n $mem ]] || die "could not read CPUs/RealMemory from 'slurmd -C': $hw"
    mem=$((mem * 9 / 10))
    cat <<EOF
$MARKER
# A single-node test cluster on loopback; see tests/cluster/slurm.sh. Removed by 'slurm.sh down'.
ClusterName=isolator-test
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
CommunicationParameters=NoInAddrAny,NoCtldInAddrAny
SrunPortRange=60001-60100
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$STATE/run/munge.socket
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/spool
SlurmctldPidFile=$STATE/run/slurmctld.daemon.pid
SlurmdPidFile=$STATE/run/slurmd.daemon.pid
SlurmctldLogFile=$STATE/log/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
DefMemPerCPU=1000
# squeue (the status command without accounting) sees finished jobs for MinJobAge seconds (>= 300;
# 1800 here so that the checks after a run still find its first jobs).
MinJobAge=1800
ReturnToService=2
SlurmdTimeout=60
InactiveLimit=0
KillWait=10
NodeName=$NODE NodeAddr=127.0.0.1 NodeHostname=$NODE CPUs=$cpus $topo RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
}

write_config() {
    if [[ -e $CONF ]] && ! grep -qxF "$MARKER" "$CONF"; then
        die "$CONF exists and was not written by this script: not touching a real cluster's configuration"
    fi
    mkdir -p "$(dirname "$CONF")"
    render_config >"$CONF.tmp"
    mv "$CONF.tmp" "$CONF"
}

start_daemon() {  # name user exe args...: start in the background, in the foreground mode, record the pid
    local name=$1 user=$2 exe=$3
    shift 3
    start-stop-daemon --start --background --make-pidfile --pidfile "$STATE/run/$name.pid" \
        --chuid "$user" --output "$STATE/log/$name.out" --exec "$exe" -- "$@"
}

wait_for() {  # seconds description command...
    local timeout=$1 what=$2
    shift 2
    local t0=$SECONDS
    until "$@" >/dev/null 2>&1; do
        ((SECONDS - t0 < timeout)) || return 1
        sleep 1
    done
    log "$what after $((SECONDS - t0)) s"
}

node_state() { sinfo -h -n "$NODE" -o '%T' 2>/dev/null | head -n 1; }
node_idle() { [[ $(node_state) == idle ]]; }
munge_works() { munge -S "$STATE/run/munge.socket" -n </dev/null | unmunge -S "$STATE/run/munge.socket" >/dev/null; }

healthy() {
    for d in "${DAEMONS[@]}"; do [[ -n $(pid_of "$d") ]] || return 1; done
    [[ -f $CONF ]] && grep -qxF "$MARKER" "$CONF" && cmp -s "$CONF" <(render_config) && munge_works && node_idle
}

fail() {  # a bring-up step failed: show the daemons' logs, stop what was started, give up
    dump_logs
    down_daemons
    die "$*"
}

dump_logs() {
    for f in "$STATE"/log/*; do
        [[ -f $f ]] || continue
        log "---- tail $f"
        tail -n 30 "$f" >&2 || true
    done
}

up() {
    need_root
    if [[ -d $STATE/run ]] && healthy; then
        log "cluster already up (node $NODE idle); nothing to do"
        return 0
    fi
    # A partial or stale cluster of ours: stop what is recorded, then start from a clean state.
    down_daemons
    install_packages
    id munge >/dev/null 2>&1 || die "user munge missing after installing munge"
    rm -rf "$STATE/ctld" "$STATE/spool" "$STATE/log"
    install -d -m 0755 "$STATE" "$STATE/ctld" "$STATE/spool" "$STATE/log"
    install -d -m 0755 -o munge -g munge "$STATE/run" "$STATE/munge"
    chown munge:munge "$STATE/log"
    # The munge key of this test cluster (the package's own key is left alone).
    if [[ ! -s $STATE/munge/munge.key ]]; then
        dd if=/dev/urandom of="$STATE/munge/munge.key" bs=1024 count=1 status=none
    fi
    chown munge:munge "$STATE/munge/munge.key" && chmod 0400 "$STATE/munge/munge.key"
    write_config

    start_daemon munged munge "$(command -v munged)" --foreground --force \
        --socket="$STATE/run/munge.socket" --key-file="$STATE/munge/munge.key" \
        --pid-file="$STATE/run/munged.daemon.pid" --log-file="$STATE/log/munged.log" \
        --seed-file="$STATE/munge/munged.seed"
    wait_for 30 "munged answers" munge_works || fail "munged did not start"
    start_daemon slurmctld root "$(command -v slurmctld)" -D -i -f "$CONF"
    wait_for 60 "slurmctld answers" scontrol ping || fail "slurmctld did not start"
    start_daemon slurmd root "$(command -v slurmd)" -D -f "$CONF" -N "$NODE"
    if ! wait_for 90 "node $NODE idle" node_idle; then
        log "node state: '$(node_state)'; trying to resume it once"
        scontrol update nodename="$NODE" state=resume >/dev/null 2>&1 || true
        wait_for 30 "node $NODE idle" node_idle || fail "node $NODE not idle: $(sinfo -h -R 2>&1)"
    fi
    check_loopback
    log "cluster up: $(sinfo -h -o '%P %a %D %T %N' | tr '\n' ' ')"
}

check_loopback() {  # every TCP listener of our daemons is on 127.0.0.1
    command -v ss >/dev/null || { log "ss not found; skipping the loopback check"; return 0; }
    local pids bad
    pids=$(for d in "${DAEMONS[@]}"; do pid_of "$d"; done | paste -sd'|')
    [[ -n $pids ]] || return 0
    bad=$(ss -Hltnp 2>/dev/null | grep -E "pid=($pids)," | awk '{print $4}' | grep -v '^127\.0\.0\.1:' || true)
    [[ -z $bad ]] || { down_daemons; die "a daemon listens beyond loopback: $bad"; }
}

down_daemons() {
    [[ -d $STATE/run ]] || return 0
    for d in "${DAEMONS[@]}"; do
        local f="$STATE/run/$d.pid" pid
        [[ -f $f ]] || continue
        pid=$(pid_of "$d")
        if [[ -n $pid ]]; then
            kill -TERM "$pid" 2>/dev/null || true
            for _ in $(seq 1 40); do kill -0 "$pid" 2>/dev/null || break; sleep 0.25; done
            if kill -0 "$pid" 2>/dev/null; then
                log "$d (pid $pid) ignored TERM; killing"
                kill -KILL "$pid" 2>/dev/null || true
            fi
            log "stopped $d (pid $pid)"
        fi
        rm -f "$f"
    done
}

down() {
    need_root
    down_daemons
    if [[ -f $CONF ]] && grep -qxF "$MARKER" "$CONF"; then rm -f "$CONF"; fi
    log "cluster down"
}

status() {
    for d in "${DAEMONS[@]}"; do
        local pid
        pid=$(pid_of "$d")
        printf '%-10s %s\n' "$d" "${pid:-not running}"
    done
    if [[ -n $(pid_of slurmctld) ]]; then sinfo; fi
}

case ${1:-} in
    up) up ;;
    down) down ;;
    status) status ;;
    *) echo "usage: $0 up|down|status" >&2; exit 2 ;;
esac
