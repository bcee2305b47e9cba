#!/usr/bin/env bash
# Writes measured-heldout.json — measured-fit.json's job for beats 2, 8 and 15, started at the
# fit's θ̂ (out/measured-fit/beat-1/result.json) with no iteration — and runs it: the held-out
# beats of the occlusion predicted at beat 1's fit (README, "Measured data").
set -euo pipefail
cd "$(dirname "$0")/.."
fit=out/measured-fit/beat-1/result.json
[ -f "$fit" ] || { echo "run target/release/coordinator --job examples/measured-fit.json first" >&2; exit 1; }
python3 - "$fit" <<'PY'
import json, sys
theta = {p["name"]: p["value"] for p in json.load(open(sys.argv[1]))["parameters"]}
job = json.load(open("examples/measured-fit.json"))
job["beats"] = [2, 8, 15]
for p in job["parameters"]:
    p["start"] = theta[p["name"]]
job["optimiser"]["max_iterations"] = 0
with open("examples/measured-heldout.json", "w") as f:
    json.dump(job, f, indent=2)
    f.write("\n")
PY
target/release/coordinator --job examples/measured-heldout.json "$@"
