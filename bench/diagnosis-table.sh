#!/usr/bin/env bash
# The hidden-cause table of docs/verification.md: runs the diagnosis's hidden-effect tests
# (core/tests/diagnosis.rs) and prints, per hidden parameter, the true size, the fitted value ±
# its standard error, z = (fitted − truth)/se and the simulations the diagnosis ran; then the
# joint check Σz² against χ²'s central 99 % range for that many parameters (Wilson–Hilferty),
# each test's outcome, and the false alarms over the null seeds (ten in CI; a hundred each of
# white and AR(1) noise in the ignored bench test, with their exact 95 % intervals), and every
# cause recovered from a noise-free recording (z = (fitted − truth)/se, bound |z| ≤ 0.1). It runs
# every test of the file, ignored ones included, but the coverage over twenty seeds per cause
# (bench/diagnosis-coverage.sh).
# Usage: bench/diagnosis-table.sh [log]  (the log keeps the output; an existing log is read
# instead of rerunning with `--read LOG`).
set -uo pipefail
cd "$(dirname "$0")/.."
. bench/chi2.sh
if [ "${1:-}" = "--read" ]; then
    log=$2
else
    log=${1:-$(mktemp)}
    cargo test --release -p lvcal-core --test diagnosis -- --nocapture --include-ignored \
        --skip coverage_over_twenty_seeds_per_cause --skip a_stiff_pericardium_at_a_fits_theta >"$log" 2>&1
fi
echo "| hidden cause | parameter | true size | fitted ± se | z | simulations |"
echo "|---|---|---:|---:|---:|---:|"
grep '^SIZE ' "$log" | awk "$CHI2_99"'{
    cause = $2; sub(":", "", cause); name = $3; truth = $5; fitted = $7; se = $9; sub(",", "", se); sims = $10
    z = (fitted - truth) / se; s += z * z; k += 1
    printf "| `%s` | `%s` | %s | %s ± %s | %+.2f | %s |\n", cause, name, truth, fitted, se, z, sims
} END {
    chi2_99(k)
    printf "\nΣz² = %.2f over %d parameters (χ² central 99 %%: %.2f – %.2f)\n", s, k, lo, hi
}'
echo
echo "| noise-free recording | parameter | true size | fitted ± se | z | simulations |"
echo "|---|---|---:|---:|---:|---:|"
grep '^EXACT ' "$log" | awk '{
    cause = $2; sub(":", "", cause); z = $11; sub(",", "", z)
    printf "| `%s` | `%s` | %s | %s ± %s | %s | %s |\n", cause, $3, $5, $7, $9, z, $12
}'
echo
grep -E '^test .* \.\.\. (ok|FAILED|ignored)' "$log" | sed -E 's/^test ([a-z_0-9]+) \.\.\. /\1: /'
grep -E '^false alarms|^NULL|^alarm at' "$log"
