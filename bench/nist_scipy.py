"""scipy.optimize.least_squares (trf and lm, 2-point Jacobian) on the 54 NIST StRD
problem-starts. Prints `name start trf_ok trf_evals lm_ok lm_evals`, tab-separated; evaluations
count every call of the residual function, so a forward-difference Jacobian counts as n."""
import math
import pathlib
import sys

import numpy as np
from scipy.optimize import least_squares

DATA = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data" / "nist-strd"
NAMES = ("Misra1a Chwirut2 Chwirut1 Lanczos3 Gauss1 Gauss2 DanWood Misra1b Kirby2 Hahn1 Nelson MGH17 "
         "Lanczos1 Lanczos2 Gauss3 Misra1c Misra1d Roszman1 ENSO MGH09 Thurber BoxBOD Rat42 MGH10 "
         "Eckerle4 Rat43 Bennett5").split()


def load(name):
    starts, cert, y, x, data = [[], []], [], [], [], False
    for line in (DATA / f"{name}.dat").read_text().splitlines():
        t = line.strip()
        if data:
            v = [float(s) for s in t.split()]
            if v:
                y.append(v[0]); x.append(v[1:])
        elif t.startswith("b") and "=" in t and t[1:2].isdigit():
            v = [float(s) for s in t.split("=")[1].split()]
            starts[0].append(v[0]); starts[1].append(v[1]); cert.append(v[2])
        elif t.startswith("Data:") and t.split()[1:2] == ["y"]:
            data = True
    x = np.array(x)
    y = np.array(y)
    return starts, np.array(cert), (np.log(y) if name == "Nelson" else y), x


def model(name, b, X):
    x = X[:, 0]
    pi = math.pi
    e = np.exp
    if name in ("Misra1a", "BoxBOD"): return b[0] * (1 - e(-b[1] * x))
    if name in ("Chwirut1", "Chwirut2"): return e(-b[0] * x) / (b[1] + b[2] * x)
    if name.startswith("Lanczos"): return b[0] * e(-b[1] * x) + b[2] * e(-b[3] * x) + b[4] * e(-b[5] * x)
    if name.startswith("Gauss"):
        return b[0] * e(-b[1] * x) + b[2] * e(-(x - b[3]) ** 2 / b[4] ** 2) + b[5] * e(-(x - b[6]) ** 2 / b[7] ** 2)
    if name == "DanWood": return b[0] * x ** b[1]
    if name == "Misra1b": return b[0] * (1 - (1 + b[1] * x / 2) ** -2)
    if name == "Kirby2": return (b[0] + b[1] * x + b[2] * x ** 2) / (1 + b[3] * x + b[4] * x ** 2)
    if name in ("Hahn1", "Thurber"):
        return (b[0] + b[1] * x + b[2] * x ** 2 + b[3] * x ** 3) / (1 + b[4] * x + b[5] * x ** 2 + b[6] * x ** 3)
    if name == "Nelson": return b[0] - b[1] * x * e(-b[2] * X[:, 1])
    if name == "MGH17": return b[0] + b[1] * e(-x * b[3]) + b[2] * e(-x * b[4])
    if name == "Misra1c": return b[0] * (1 - (1 + 2 * b[1] * x) ** -0.5)
    if name == "Misra1d": return b[0] * b[1] * x / (1 + b[1] * x)
    if name == "Roszman1": return b[0] - b[1] * x - np.arctan2(b[2], x - b[3]) / pi
    if name == "ENSO":
        return (b[0] + b[1] * np.cos(2 * pi * x / 12) + b[2] * np.sin(2 * pi * x / 12) + b[4] * np.cos(2 * pi * x / b[3])
                + b[5] * np.sin(2 * pi * x / b[3]) + b[7] * np.cos(2 * pi * x / b[6]) + b[8] * np.sin(2 * pi * x / b[6]))
    if name == "MGH09": return b[0] * (x ** 2 + x * b[1]) / (x ** 2 + x * b[2] + b[3])
    if name == "Rat42": return b[0] / (1 + e(b[1] - b[2] * x))
    if name == "MGH10": return b[0] * e(b[1] / (x + b[2]))
    if name == "Eckerle4": return (b[0] / b[1]) * e(-0.5 * ((x - b[2]) / b[1]) ** 2)
    if name == "Rat43": return b[0] / (1 + e(b[1] - b[2] * x)) ** (1 / b[3])
    if name == "Bennett5": return b[0] * (b[1] + x) ** (-1 / b[2])
    raise ValueError(name)


def lre(v, c):
    if not np.isfinite(v): return 0.0
    rel = abs(v - c) / abs(c)
    return 11.0 if rel == 0 else min(max(-math.log10(rel), 0.0), 11.0)


def main():
    np.seterr(all="ignore")
    for name in NAMES:
        starts, cert, y, X = load(name)
        for s, b0 in enumerate(starts, 1):
            row = [name, str(s)]
            for method in ("trf", "lm"):
                calls = [0]

                def fun(b):
                    calls[0] += 1
                    return model(name, b, X) - y

                try:
                    r = least_squares(fun, np.array(b0), method=method, jac="2-point", ftol=1e-15, xtol=1e-15, gtol=1e-15,
                                      max_nfev=10000)
                    ok = min(lre(v, c) for v, c in zip(r.x, cert)) >= 4
                    evals = calls[0]
                except Exception:  # a diverging model raises inside scipy
                    ok, evals = False, 0
                row += [str(int(ok)), str(evals)]
            print("\t".join(row))


if __name__ == "__main__":
    sys.exit(main())
