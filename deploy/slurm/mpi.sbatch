#!/usr/bin/env bash
#SBATCH --job-name=lvcal-mpi
#SBATCH --time=00:30:00
#SBATCH --ntasks=3
#SBATCH --cpus-per-task=1
#SBATCH --output=lvcal-mpi-%j.out
#
# MPI-style: one launch of one binary on all tasks. Rank 0 (SLURM_PROCID) runs the job; every
# other rank becomes a worker that publishes its address in the job's rendezvous directory.
# The same works under Open MPI outside Slurm:
#   mpirun -np 3 target/release/coordinator --mpi --rendezvous DIR --job JOB.json
#
#   sbatch [--ntasks K] deploy/slurm/mpi.sbatch JOB.json [OUT_DIR] [coordinator flags…]
set -euo pipefail
JOB=${1:?usage: sbatch deploy/slurm/mpi.sbatch JOB.json [OUT_DIR] [coordinator flags…]}
OUT=${2:-out/slurm-$SLURM_JOB_ID}
shift $(($# < 2 ? $# : 2))
BIN=${LVCAL_BIN:-$SLURM_SUBMIT_DIR/target/release}
srun --kill-on-bad-exit=0 "$BIN/coordinator" --mpi --slurm --job "$JOB" --out "$OUT" \
    --worker-bind "${LVCAL_WORKER_BIND:-0.0.0.0}" --threads "${SLURM_CPUS_PER_TASK:-1}" "$@"
