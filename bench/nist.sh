#!/usr/bin/env bash
# NIST StRD: lvcal's projected LM beside scipy.optimize.least_squares (trf, lm) on the same 54
# problem-starts, forward-difference Jacobians for all (counted as n evaluations each).
# Installs numpy and scipy into a virtual environment under target/ on first use.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/bench-venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet numpy scipy
fi
ours=$(cargo bench --quiet -p lvcal --bench nist)
theirs=$("$venv/bin/python" bench/nist_scipy.py)
paste <(echo "$ours") <(echo "$theirs") | awk -F'\t' '
  BEGIN { printf "%-10s %5s | %6s %6s %6s | %8s %6s | %7s %6s\n", "problem", "start", "lvcal", "evals", "minLRE", "scipy-trf", "evals", "scipy-lm", "evals" }
  {
    printf "%-10s %5s | %6s %6d %6.1f | %8s %6d | %7s %6d\n", $1, $2, ($3 ? "ok" : "MISS"), $4, $5, ($9 ? "ok" : "MISS"), $10, ($11 ? "ok" : "MISS"), $12
    ours += $3; trf += $9; lm += $11
    e1[NR] = $4; e2[NR] = $10; e3[NR] = $12
  }
  function median(a, n,   i, j, t) { for (i = 1; i <= n; i++) for (j = i + 1; j <= n; j++) if (a[j] < a[i]) { t = a[i]; a[i] = a[j]; a[j] = t }; return (n % 2) ? a[(n + 1) / 2] : (a[n / 2] + a[n / 2 + 1]) / 2 }
  END {
    n = NR
    printf "median evaluations: lvcal %g, scipy trf %g, scipy lm %g\n", median(e1, n), median(e2, n), median(e3, n)
    printf "scipy lm solved: %d/54\n", lm
    printf "solved: %d/54 (scipy trf: %d/54)\n", ours, trf
  }'
