#!/usr/bin/env bash
# The diagnosis's critical path on W workers, modelled from one measured run (issue 30): every
# batch the diagnosis handed to its evaluators (diagnosis.json's `dispatches`, in order) takes
# ⌈b / W⌉ rounds of one simulation's time t plus one dispatch's overhead o, so
#     T(W) = t Σ ⌈b / W⌉ + o · (number of batches),
# t calibrated on the measured run's wall time T₀ at its W₀ workers. Simulations are taken as
# equally long (a failed beat, a filling recomputed, make the model optimistic), workers as
# free of contention (W₀ = 2 on two cores is).
# Usage: bench/diagnosis-scaling.sh DIAGNOSIS_JSON T0_SECONDS [W0=2] [OVERHEAD_S=0.015]
set -euo pipefail
[ $# -ge 2 ] || { sed -n 2,9p "$0"; exit 2; }
python3 - "$@" <<'PY'
import json, math, sys
dispatches = json.load(open(sys.argv[1]))["dispatches"]
t0, w0 = float(sys.argv[2]), int(sys.argv[3]) if len(sys.argv) > 3 else 2
overhead = float(sys.argv[4]) if len(sys.argv) > 4 else 0.015
rounds = lambda w: sum(math.ceil(b / w) for b in dispatches)
t = (t0 - overhead * len(dispatches)) / rounds(w0)
print(f"{len(dispatches)} batches, {sum(dispatches)} simulations, widest {max(dispatches)}; "
      f"t = {t:.2f} s a simulation from {t0:.0f} s on {w0} workers, {1e3 * overhead:.0f} ms a dispatch")
print("| workers | rounds | modelled time | against 2 workers |")
print("|---:|---:|---:|---:|")
model = lambda w: t * rounds(w) + overhead * len(dispatches)
for w in [1, 2, 8, 32, 128, max(dispatches)]:
    print(f"| {w} | {rounds(w)} | {model(w):.0f} s | {model(w) / model(2):.3f} |")
PY
