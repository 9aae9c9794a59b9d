#!/usr/bin/env bash
# A throw-away single-node Slurm cluster on this machine, for testing the job-array
# scripts that `cargo xtask sweep STUDY --emit-slurm DIR` writes against a real Slurm.
#
#   slurm-local.sh install            install slurm-wlm and munge with apt-get if missing
#   slurm-local.sh start  STATE_DIR   write the config, start munged, slurmctld, slurmd
#   slurm-local.sh stop   STATE_DIR   stop the daemons that `start` started
#   slurm-local.sh status STATE_DIR   show which daemons run and the node's state
#
# Everything the cluster owns (config, munge key and socket, state, spool, logs, pid files)
# lives under STATE_DIR, so it never touches /etc/slurm, /etc/munge or a system munged, and
# `rm -rf STATE_DIR` after `stop` removes every trace. After `start`, callers run
# `source STATE_DIR/env.sh` to point sbatch, squeue, scontrol and sinfo at this cluster.
#
# Tunables (environment): SLURM_LOCAL_CTLD_PORT (6817), SLURM_LOCAL_SLURMD_PORT (6818),
# SLURM_LOCAL_WAIT (60, seconds to wait for the node to come up), SLURM_LOCAL_SELECT
# (select/cons_tres; select/linear is the fallback when slurmctld rejects it).
set -euo pipefail

# Root's PATH normally has the sbin dirs, but a CI environment or `sudo -E` may not.
export PATH="$PATH:/usr/sbin:/sbin"

CTLD_PORT=${SLURM_LOCAL_CTLD_PORT:-6817}
SLURMD_PORT=${SLURM_LOCAL_SLURMD_PORT:-6818}
WAIT_S=${SLURM_LOCAL_WAIT:-60}
SELECT=${SLURM_LOCAL_SELECT:-select/cons_tres}

die() {
    echo "slurm-local: $*" >&2
    exit 1
}

usage() {
    sed -n '5,8s/^# \{0,1\}//p' "$0" >&2
    exit 2
}

# Show the end of each daemon log, so a failed start explains itself without a second look.
log_tails() {
    local f
    for f in "$STATE/log/munged.log" "$STATE/log/slurmctld.log" "$STATE/log/slurmd.log"; do
        [[ -s $f ]] || continue
        echo "---- tail of $f" >&2
        tail -n 25 "$f" >&2
    done
}

fail() {
    echo "slurm-local: $*" >&2
    log_tails
    exit 1
}

# Is pid a running (not zombie) process called comm? The daemons detach, so their parent
# is pid 1, and in containers pid 1 may reap orphans only every few seconds: a daemon that
# has exited lingers as a zombie with its name, which must count as gone.
running() { # pid comm
    local stat
    stat=$(cat "/proc/$1/stat" 2>/dev/null) || return 1
    [[ $stat == "$1 ($2) "* && $stat != "$1 ($2) Z "* ]]
}

# A pid file alone is not proof: the pid may have been reused by an unrelated process after
# a crash or reboot. Accept it only while the process still has the expected name, so that
# `stop` can never signal a process this script did not start.
live_pid() { # pidfile expected-comm -> prints pid, status 0 if alive
    local pidfile=$1 comm=$2 pid
    [[ -s $pidfile ]] || return 1
    pid=$(tr -dc '0-9' <"$pidfile")
    [[ -n $pid ]] && running "$pid" "$comm" || return 1
    echo "$pid"
}

cmd_install() {
    local need=() tool
    for tool in sbatch slurmctld slurmd munged; do
        command -v "$tool" >/dev/null || need+=("$tool")
    done
    if ((${#need[@]} == 0)); then
        return 0
    fi
    echo "slurm-local: installing slurm-wlm and munge (missing: ${need[*]})"
    # slurm-wlm pulls in slurmctld, slurmd and slurm-client; recommends (docs, mail, ...)
    # only cost time.
    export DEBIAN_FRONTEND=noninteractive
    # Without a policy-rc.d, munge's postinst would start the system munged through
    # /etc/init.d even with no init running, leaving a daemon nobody stops. Forbid service
    # starts for the duration of the install, unless the machine already has a policy.
    local policy=/usr/sbin/policy-rc.d own_policy=""
    if [[ ! -e $policy ]]; then
        printf '#!/bin/sh\nexit 101\n' >"$policy"
        chmod 0755 "$policy"
        own_policy=$policy
        trap 'rm -f /usr/sbin/policy-rc.d' EXIT
    fi
    local log
    log=$(mktemp)
    if ! { apt-get update -qq && apt-get install -y -qq --no-install-recommends \
        slurm-wlm slurm-client munge; } >"$log" 2>&1; then
        tail -n 30 "$log" >&2
        rm -f "$log"
        die "install: apt-get failed"
    fi
    rm -f "$log"
    if [[ -n $own_policy ]]; then
        rm -f "$own_policy"
        trap - EXIT
    fi
    for tool in sbatch slurmctld slurmd munged; do
        command -v "$tool" >/dev/null || die "install: $tool still missing after apt-get"
    done
}

# The node's name must match what slurmctld thinks its own host is called (it refuses to
# run as controller otherwise) and what slurmd is told with -N, so both come from here.
node_name() {
    local h
    h=$(hostname -s 2>/dev/null || true)
    [[ $h =~ ^[A-Za-z0-9][A-Za-z0-9-]*$ ]] || h=localhost
    echo "$h"
}

write_conf() { # select-plugin
    local select=$1 host cpus mem
    host=$(node_name)
    cpus=$(nproc)
    # slurmd drains a node whose configured RealMemory exceeds what it measures, and it
    # measures slightly differently from MemTotal on some kernels: leave 1% headroom.
    mem=$(awk '/^MemTotal:/ { printf "%d", $2 / 1024 * 0.99 }' /proc/meminfo)
    cat >"$STATE/slurm.conf" <<EOF
# Written by xtask/scripts/slurm-local.sh: a single-node test cluster. Do not edit;
# \`start\` rewrites it.
ClusterName=granmix-local
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root

# Our own munged (own key, own socket) so a system munge, or its absence, does not matter.
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$STATE/munge/munge.socket

StateSaveLocation=$STATE/spool/ctld
SlurmdSpoolDir=$STATE/spool/d
SlurmctldPidFile=$STATE/run/slurmctld.pid
SlurmdPidFile=$STATE/run/slurmd.pid
SlurmctldLogFile=$STATE/log/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info

# No cgroups: containers and CI runners rarely give a writable cgroup tree, and a test
# cluster needs no resource fencing.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
# Debian's default mail program is not installed; this only silences a startup error.
MailProg=/bin/true

# No slurmdbd: sacct will not work. Finished jobs are still visible to scontrol for
# MinJobAge seconds, and every finished job (each array task) gets a line in JobCompLoc.
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc=$STATE/log/jobcomp.log
MinJobAge=600

# CPUs are the consumable: one array task per CPU, memory not fenced.
SelectType=$select
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill

# Fast turnaround for short test jobs; a restarted node goes back to service by itself.
ReturnToService=2
SlurmdTimeout=60
InactiveLimit=0
KillWait=5
Waittime=0

NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
    # select/linear takes no SelectTypeParameters=CR_CPU
    if [[ $select == select/linear ]]; then
        sed -i '/^SelectTypeParameters=/d' "$STATE/slurm.conf"
    fi
    cat >"$STATE/env.sh" <<EOF
# Source this to use the local test cluster: source $STATE/env.sh
export SLURM_CONF=$STATE/slurm.conf
export PATH="\$PATH:/usr/sbin:/sbin"
EOF
}

start_munged() {
    local key=$STATE/munge/munge.key
    if live_pid "$STATE/run/munged.pid" munged >/dev/null; then
        return 0
    fi
    # munged is picky both ways: the key must be readable by its owner only, but the
    # socket's directory must be searchable by everyone (clients of any user connect)
    # and writable by nobody but root.
    chmod 0755 "$STATE/munge"
    if [[ ! -s $key ]]; then
        dd if=/dev/urandom of="$key" bs=1024 count=1 status=none
    fi
    chmod 0400 "$key"
    rm -f "$STATE/munge/munge.socket" "$STATE/munge/munge.socket.lock"
    munged --key-file="$key" --socket="$STATE/munge/munge.socket" \
        --pid-file="$STATE/run/munged.pid" --log-file="$STATE/log/munged.log" \
        --seed-file="$STATE/munge/munged.seed" ||
        fail "munged did not start"
    local i
    for ((i = 0; i < 50; i++)); do
        if munge -n -S "$STATE/munge/munge.socket" 2>/dev/null | unmunge -S "$STATE/munge/munge.socket" >/dev/null 2>&1; then
            return 0
        fi
        sleep 0.1
    done
    fail "munged started but a munge/unmunge round trip through its socket fails"
}

# Returns non-zero (rather than exiting) if slurmctld dies at once, so that `start` can
# retry with select/linear.
start_slurmctld() {
    live_pid "$STATE/run/slurmctld.pid" slurmctld >/dev/null && return 0
    local log=$STATE/log/slurmctld.log seen=0 i
    [[ -f $log ]] && seen=$(wc -l <"$log")
    slurmctld -f "$STATE/slurm.conf" || return 1
    for ((i = 0; i < 50; i++)); do
        live_pid "$STATE/run/slurmctld.pid" slurmctld >/dev/null && scontrol ping >/dev/null 2>&1 && return 0
        # It daemonizes before reading its plugins, so a bad config shows up only here.
        [[ -f $log ]] && tail -n +$((seen + 1)) "$log" | grep -q 'fatal:' && return 1
        sleep 0.2
    done
    return 1
}

start_slurmd() {
    live_pid "$STATE/run/slurmd.pid" slurmd >/dev/null && return 0
    slurmd -f "$STATE/slurm.conf" -N "$(node_name)" || fail "slurmd did not start"
}

cmd_start() {
    cmd_install
    mkdir -p "$STATE"/{munge,run,log,spool/ctld,spool/d}
    STATE=$(cd "$STATE" && pwd -P)
    # munged wants every directory above its socket searchable by all users; a mktemp -d
    # directory is 0700, so open STATE_DIR itself and reject a closed parent up front.
    chmod go+rx "$STATE"
    local d=$STATE
    while [[ $d != / ]]; do
        d=$(dirname "$d")
        [[ $(stat -c %A "$d") == ?????????[xt] ]] ||
            die "munged needs $d to be searchable by all (chmod o+x) or a STATE_DIR elsewhere"
    done
    # A Unix socket path is limited to 107 bytes.
    ((${#STATE} <= 80)) || die "STATE_DIR path too long for munged's socket (over 80 bytes): $STATE"
    start_munged
    export SLURM_CONF=$STATE/slurm.conf
    if ! live_pid "$STATE/run/slurmctld.pid" slurmctld >/dev/null; then
        write_conf "$SELECT"
        if ! start_slurmctld; then
            echo "slurm-local: slurmctld did not come up with $SELECT; trying select/linear" >&2
            log_tails
            write_conf select/linear
            start_slurmctld || fail "slurmctld did not come up with select/linear either"
        fi
    fi
    start_slurmd

    # The node registers as "unknown", then "idle" once slurmd has reported in.
    local host state="" t0=$SECONDS
    host=$(node_name)
    while ((SECONDS - t0 < WAIT_S)); do
        state=$(sinfo -h -N -n "$host" -o '%T' 2>/dev/null || true)
        case $state in
        idle | mixed | allocated) break ;;
        drain* | down*)
            scontrol show node "$host" >&2 || true
            fail "node $host is $state"
            ;;
        esac
        live_pid "$STATE/run/slurmd.pid" slurmd >/dev/null || fail "slurmd exited"
        live_pid "$STATE/run/slurmctld.pid" slurmctld >/dev/null || fail "slurmctld exited"
        sleep 0.5
    done
    case $state in
    idle | mixed | allocated) ;;
    *) fail "node $host not idle after ${WAIT_S}s (state: ${state:-none})" ;;
    esac
    echo "slurm-local: cluster up ($(grep '^SelectType=' "$STATE/slurm.conf"), node $host $state," \
        "$(nproc) CPUs); use: source $STATE/env.sh"
}

# TERM, then a bounded wait, then KILL: a wedged daemon must not hang CI.
stop_one() { # name
    local name=$1 pid i
    pid=$(live_pid "$STATE/run/$name.pid" "$name") || {
        rm -f "$STATE/run/$name.pid"
        return 0
    }
    kill -TERM "$pid" 2>/dev/null || true
    for ((i = 0; i < 100; i++)); do
        running "$pid" "$name" || break
        sleep 0.1
    done
    if running "$pid" "$name"; then
        echo "slurm-local: $name ($pid) ignored TERM for 10 s; killing it" >&2
        kill -KILL "$pid" 2>/dev/null || true
    fi
    rm -f "$STATE/run/$name.pid"
}

cmd_stop() {
    [[ -d $STATE ]] || return 0
    STATE=$(cd "$STATE" && pwd -P)
    export SLURM_CONF=$STATE/slurm.conf
    # Cancel jobs first so that their slurmstepd processes and job scripts end with the
    # cluster instead of being orphaned when slurmd goes.
    if live_pid "$STATE/run/slurmctld.pid" slurmctld >/dev/null; then
        local jobs i
        jobs=$(squeue -h -o '%A' 2>/dev/null | tr '\n' ' ' || true)
        if [[ -n ${jobs// /} ]]; then
            # shellcheck disable=SC2086 # one word per job id
            scancel $jobs 2>/dev/null || true
            for ((i = 0; i < 30; i++)); do
                [[ -z $(squeue -h -o '%A' 2>/dev/null) ]] && break
                sleep 0.5
            done
        fi
    fi
    stop_one slurmd
    stop_one slurmctld
    stop_one munged
    echo "slurm-local: stopped"
}

cmd_status() {
    [[ -d $STATE ]] || die "no state dir $STATE"
    STATE=$(cd "$STATE" && pwd -P)
    export SLURM_CONF=$STATE/slurm.conf
    local name pid up=0
    for name in munged slurmctld slurmd; do
        if pid=$(live_pid "$STATE/run/$name.pid" "$name"); then
            echo "$name: running (pid $pid)"
            up=$((up + 1))
        else
            echo "$name: stopped"
        fi
    done
    if live_pid "$STATE/run/slurmctld.pid" slurmctld >/dev/null; then
        sinfo -N -o '%N %T %c %m' || true
    fi
    ((up == 3))
}

(($# >= 1)) || usage
sub=$1
shift
case $sub in
install) cmd_install ;;
start | stop | status)
    (($# == 1)) || usage
    STATE=$1
    "cmd_$sub"
    ;;
*) usage ;;
esac
