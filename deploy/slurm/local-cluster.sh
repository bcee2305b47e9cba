#!/usr/bin/env bash
# A two-node Slurm cluster on this one host, for CI and for trying deploy/slurm/ without a
# cluster: slurmctld plus two slurmd "nodes" (node1, node2) that share localhost on different
# ports, munge for authentication. No systemd is needed: the daemons are started by hand.
#
#   deploy/slurm/local-cluster.sh up     # installs slurm-wlm and munge (Debian) if missing
#   export SLURM_CONF=/tmp/lvcal-slurm/slurm.conf
#   sbatch --wait deploy/slurm/calibrate.sbatch examples/passive-calibrate.json
#   deploy/slurm/local-cluster.sh down
#
# State, logs and the configuration live in $LVCAL_SLURM_STATE (default /tmp/lvcal-slurm).
set -euo pipefail
STATE=${LVCAL_SLURM_STATE:-/tmp/lvcal-slurm}
CPUS=${LVCAL_SLURM_CPUS:-2}

up() {
    if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
        echo "installing slurm-wlm and munge from Debian's packages"
        export DEBIAN_FRONTEND=noninteractive
        apt-get update -qq
        apt-get install -y -qq slurm-wlm munge >/dev/null
    fi
    mkdir -p "$STATE"/{ctld,log,run,spool/node1,spool/node2}
    # munge: a key, its run directory (no systemd to create it), the daemon as its own user.
    mkdir -p /etc/munge /run/munge /var/lib/munge /var/log/munge
    [ -s /etc/munge/munge.key ] || mungekey --create --keyfile /etc/munge/munge.key
    if id munge >/dev/null 2>&1; then
        chown munge:munge /etc/munge/munge.key /run/munge /var/lib/munge /var/log/munge
    fi
    chmod 0400 /etc/munge/munge.key
    chmod 0755 /run/munge
    if ! munge -n >/dev/null 2>&1; then
        if id munge >/dev/null 2>&1; then
            runuser -u munge -- munged
        else
            munged --force
        fi
    fi
    cat >"$STATE/slurm.conf" <<CONF
ClusterName=lvcal
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
SlurmctldPort=6817
AuthType=auth/munge
CredType=cred/munge
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/spool/%n
SlurmctldPidFile=$STATE/run/slurmctld.pid
SlurmdPidFile=$STATE/run/slurmd-%n.pid
SlurmctldLogFile=$STATE/log/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd-%n.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
KillWait=10
SlurmdTimeout=30
NodeName=node1 NodeHostname=localhost NodeAddr=127.0.0.1 Port=17001 CPUs=$CPUS State=UNKNOWN
NodeName=node2 NodeHostname=localhost NodeAddr=127.0.0.1 Port=17002 CPUs=$CPUS State=UNKNOWN
PartitionName=debug Nodes=node1,node2 Default=YES MaxTime=60 State=UP
CONF
    export SLURM_CONF="$STATE/slurm.conf"
    slurmctld -c
    slurmd -N node1
    slurmd -N node2
    for _ in $(seq 1 100); do
        if [ "$(sinfo -h -o %T 2>/dev/null | grep -c idle)" -ge 1 ] && [ "$(sinfo -h -N -o %T | grep -c idle)" -eq 2 ]; then
            echo "local Slurm cluster up: node1, node2 (export SLURM_CONF=$SLURM_CONF)"
            return 0
        fi
        sleep 0.1
    done
    echo "the local Slurm cluster did not come up; logs in $STATE/log" >&2
    sinfo -N >&2 || true
    return 1
}

down() {
    export SLURM_CONF="$STATE/slurm.conf"
    if [ -f "$SLURM_CONF" ]; then
        scancel --full --quiet --user="$(id -un)" 2>/dev/null || true
    fi
    for pidfile in "$STATE"/run/slurmd-node1.pid "$STATE"/run/slurmd-node2.pid "$STATE"/run/slurmctld.pid; do
        if [ -f "$pidfile" ]; then
            kill "$(cat "$pidfile")" 2>/dev/null || true
        fi
    done
    for _ in $(seq 1 50); do
        pgrep -f "slurm(ctld|d) " >/dev/null || break
        sleep 0.1
    done
    pkill -9 -x slurmd 2>/dev/null || true
    pkill -9 -x slurmctld 2>/dev/null || true
    rm -rf "$STATE"/ctld "$STATE"/spool "$STATE"/run
    echo "local Slurm cluster down"
}

case "${1:-}" in
    up) up ;;
    down) down ;;
    *) echo "usage: $0 up|down" >&2; exit 2 ;;
esac
