#!/usr/bin/env bash
#SBATCH --job-name=lvcal
#SBATCH --time=00:30:00
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=1
#SBATCH --output=lvcal-%j.out
#
# An lvcal calibration on a Slurm allocation: one worker step per allocated node (with that
# node's tasks; each task a worker using --cpus-per-task threads), the coordinator on the
# batch host. Workers listen on a port the system picks and publish host:port in a
# rendezvous directory on the shared file system; the coordinator (--slurm) waits for all of
# them, runs the job and then asks them to stop.
#
#   sbatch [--nodes N] [--ntasks-per-node K] [--cpus-per-task C] [--time T] \
#       deploy/slurm/calibrate.sbatch JOB.json [OUT_DIR] [coordinator flags…]
#
# Environment: LVCAL_BIN (directory of the binaries; default $SLURM_SUBMIT_DIR/target/release),
# LVCAL_WORKER_BIND (address workers listen on; default 0.0.0.0, 127.0.0.1 for a one-host
# cluster), LVCAL_TOKEN_FILE (bearer token both sides use), LVCAL_RENDEZVOUS.
#
# `scancel JOB` sends SIGTERM: workers finish or abandon their job (--grace) and exit cleanly,
# and the coordinator's evaluation log lets `coordinator --resume` continue in a new job.
# One worker step: `scancel --signal=TERM JOB.STEP` (plain `scancel JOB.STEP` is a SIGKILL).
set -euo pipefail
JOB=${1:?usage: sbatch deploy/slurm/calibrate.sbatch JOB.json [OUT_DIR] [coordinator flags…]}
OUT=${2:-out/slurm-$SLURM_JOB_ID}
shift $(($# < 2 ? $# : 2))
BIN=${LVCAL_BIN:-$SLURM_SUBMIT_DIR/target/release}
BIND=${LVCAL_WORKER_BIND:-0.0.0.0}
CPUS=${SLURM_CPUS_PER_TASK:-1}
export LVCAL_RENDEZVOUS=${LVCAL_RENDEZVOUS:-$SLURM_SUBMIT_DIR/.lvcal-rendezvous/$SLURM_JOB_ID}
mkdir -p "$LVCAL_RENDEZVOUS"
token=()
if [ -n "${LVCAL_TOKEN_FILE:-}" ]; then
    token=(--token-file "$LVCAL_TOKEN_FILE")
fi

# Worker steps share the allocation with this batch step: --overlap. One step per node, so a
# node can be cancelled (scancel JOB.STEP) without the others; several tasks on one node get
# distinct ports because each binds port 0.
tasks_per_node=${SLURM_NTASKS_PER_NODE:-1}
pids=()
for node in $(scontrol show hostnames "$SLURM_JOB_NODELIST"); do
    srun --overlap --nodes=1 --ntasks="$tasks_per_node" --cpus-per-task="$CPUS" --nodelist="$node" \
        --job-name="lvcal-worker-$node" --kill-on-bad-exit=0 \
        "$BIN/worker" --listen "$BIND:0" --publish "$LVCAL_RENDEZVOUS" --slots 1 --threads "$CPUS" "${token[@]}" &
    pids+=($!)
done

status=0
LVCAL_EXPECT_WORKERS=$((tasks_per_node * SLURM_JOB_NUM_NODES)) \
    "$BIN/coordinator" --job "$JOB" --out "$OUT" --slurm --threads "$CPUS" "${token[@]}" "$@" || status=$?
for pid in "${pids[@]}"; do
    wait "$pid" || true
done
exit "$status"
