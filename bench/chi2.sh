# The χ² central 99 % range as an awk function, shared by the diagnosis benches (source this):
# chi2_99(k) sets lo and hi to χ²_k's 0.5 % and 99.5 % quantiles by Wilson–Hilferty,
# k (1 − 2/(9k) ∓ 2.5758 √(2/(9k)))³.
# shellcheck disable=SC2034
CHI2_99='function chi2_99(k, a) { a = 2 / (9 * k); lo = k * (1 - a - 2.5758 * sqrt(a)) ^ 3; hi = k * (1 - a + 2.5758 * sqrt(a)) ^ 3 }'
