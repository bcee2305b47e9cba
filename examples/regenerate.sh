#!/usr/bin/env bash
# Regenerates the example data the model itself produces — the main job's recording, the
# example diagnosis's recording and the passive calibration's filling curve — after a change
# that moves the model's numbers (a documented number is regenerated, never edited).
# Run from anywhere after `cargo build --release --workspace`; needs python3 for the JSON.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${COORDINATOR:-target/release/coordinator}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$bin" --job examples/systolic-data.json --local 0 --out "$tmp/systolic" >/dev/null
cp "$tmp/systolic/recording.csv" examples/data/systolic.csv
cp "$tmp/systolic/truth.json" examples/data/systolic.truth.json
"$bin" --job examples/recorded-beat-data.json --local 0 --out "$tmp/recorded" >/dev/null
cp "$tmp/recorded/recording.csv" examples/data/recorded-beat.csv
"$bin" --job examples/lv-filling.json --local 0 --out "$tmp/filling" >/dev/null
# The passive calibration fits the filling curve of `lv-filling.json` (volumes to 1e-3 mm³),
# the unloaded point left out.
python3 - "$tmp/filling/result.json" examples/passive-calibrate.json <<'PY'
import json, sys
filling = json.load(open(sys.argv[1]))["filling"]
job = json.load(open(sys.argv[2]))
job["data"]["filling"] = [
    {"pressure_kPa": p["pressure_kPa"], "volume_mm3": round(p["volume_mm3"], 3)} for p in filling if p["pressure_kPa"] > 0
]
with open(sys.argv[2], "w") as f:
    json.dump(job, f, indent=2, ensure_ascii=False)
    f.write("\n")
PY
git --no-pager diff --stat -- examples
