#!/usr/bin/env bash
# The coverage table of docs/verification.md: every cause hidden in twenty recordings of its own
# (sizes and noise from fixed seeds; core/tests/diagnosis.rs, coverage_over_twenty_seeds_per_cause)
# and diagnosed with the whole catalogue. Per cause, from the runs' RUN lines: the share named
# first, the share of fitted sizes within two standard errors (95.4 % if the standard errors
# are right), the mean z = (fitted − truth)/se and Σz² against χ²'s central 99 % range
# (Wilson–Hilferty); then over every cause.
# Usage: bench/diagnosis-coverage.sh [log]    (runs the bench, keeping its output in log;
#        LVCAL_COVERAGE_CAUSES=a,b runs those causes only, LVCAL_COVERAGE_SEEDS=s,t those seeds,
#        any of cause i's block 2000 + 100 i + k, k < 100)
#        bench/diagnosis-coverage.sh --read LOG...  (the table of existing logs, added up)
set -uo pipefail
cd "$(dirname "$0")/.."
. bench/chi2.sh
if [ "${1:-}" = "--read" ]; then
    shift
    logs=("$@")
else
    log=${1:-$(mktemp)}
    cargo test --release -p lvcal-core --test diagnosis coverage_over_twenty_seeds_per_cause -- \
        --nocapture --ignored >"$log" 2>&1
    logs=("$log")
fi
echo "| hidden cause | runs | named first | z within ±2 | mean z | Σz² | χ² 99 % |"
echo "|---|---:|---:|---:|---:|---:|---:|"
cat "${logs[@]}" | grep '^RUN ' | awk "$CHI2_99"'
function row(name, r, n, k, c, s, q) {
    chi2_99(k); printf "| %s | %d | %d | %d/%d | %+.2f | %.1f | %.1f–%.1f |\n", name, r, n, c, k, s / k, q, lo, hi
}
{
    cause = $2; if (!(cause in runs)) order[++m] = cause
    runs[cause]++; if ($8 == "true") named[cause]++
    for (i = 10; i <= NF; i++) { z = $i + 0; k[cause]++; s[cause] += z; q[cause] += z * z; if (z <= 2 && z >= -2) c[cause]++ }
}
END {
    for (j = 1; j <= m; j++) {
        x = order[j]; row("`" x "`", runs[x], named[x], k[x], c[x], s[x], q[x])
        R += runs[x]; N += named[x]; K += k[x]; C += c[x]; S += s[x]; Q += q[x]
    }
    row("**all**", R, N, K, C, S, Q)
}'
cat "${logs[@]}" | grep -E '^test .* \.\.\. (ok|FAILED)' | sed -E 's/^test ([a-z_0-9]+) \.\.\. /\1: /'
