#!/usr/bin/env bash
# The hidden-cause table of docs/verification.md: runs the diagnosis's hidden-effect tests
# (core/tests/diagnosis.rs) and prints, per hidden parameter, the true size, the fitted value ±
# its standard error and the simulations the diagnosis ran, then each test's outcome. It runs
# the tests CI leaves to it (ignored there: every cause beyond one a part, the ten null seeds)
# and the ignored findings, which are expected to fail until mended.
# Usage: bench/diagnosis-table.sh [log]  (the log keeps the output).
set -uo pipefail
cd "$(dirname "$0")/.."
log=${1:-$(mktemp)}
cargo test --release -p lvcal-core --test diagnosis -- --nocapture --include-ignored >"$log" 2>&1
echo "| hidden cause | parameter | true size | fitted ± se | simulations |"
echo "|---|---|---:|---:|---:|"
grep '^SIZE ' "$log" | sed -E 's/^SIZE ([a-z_]+): ([a-z0-9_]+) truth ([^ ]+) fitted ([^ ]+) ± ([^,]+), ([0-9]+) simulations/| `\1` | `\2` | \3 | \4 ± \5 | \6 |/'
echo
grep -E '^test .* \.\.\. (ok|FAILED|ignored)' "$log" | sed -E 's/^test ([a-z_0-9]+) \.\.\. /\1: /'
grep -E '^false alarms' "$log"
