# %% [markdown]
# # lvcal from Python: a measured swine beat, imported, simulated and fitted
#
# A notebook in cells (`# %%`: Jupyter, VS Code and Spyder run them one by one; `python
# docs/tutorial.py` runs them all, as CI does). It needs the package (`pip install ./python`)
# and the swine recording in `../shared/data/pv-measured/` (test data, not shipped with lvcal).
# Units are lvcal's everywhere: kPa, mm³, s (DESIGN §3).

# %%
import os
from pathlib import Path

import numpy as np

import lvcal

ROOT = Path(__file__).resolve().parents[1] if "__file__" in globals() else Path.cwd()
EXAMPLES = ROOT / "examples"
OUT = Path(os.environ.get("LVCAL_TUTORIAL_OUT", ROOT / "out" / "tutorial"))

# %% [markdown]
# ## 1. The raw traces to beats
# The import job names the catheter's 1 kHz file and the MRI volume frames; the import finds
# each beat's end-diastole, aligns the frames and writes one recording per beat.

# %%
beats = lvcal.import_traces(EXAMPLES / "measured-import.json", OUT / "import", frame=False)
print(f"{len(beats)} beats")
for b in beats[:5]:
    print(f"beat {b['beat']:2}: EDV {b['edv_mm3'] / 1e3:5.1f} ml, ESV {b['esv_mm3'] / 1e3:5.1f} ml, "
          f"EDP {b['edp_kPa']:4.2f} kPa, P max {b['p_max_kPa']:5.2f} kPa")

# %%
beat1 = lvcal.Recording.from_csv(OUT / "import" / "beat-1.csv")
print(f"beat 1: {len(beat1)} volume frames over {beat1.time_s[-1]:.3f} s; "
      f"volume {beat1.volume_mm3.min() / 1e3:.1f}–{beat1.volume_mm3.max() / 1e3:.1f} ml")

# %% [markdown]
# ## 2. The model's own beat
# The 363-particle LV of `examples/lv-coarse.json`, with the thesis's parameters.

# %%
model = lvcal.HeartModel.from_file(EXAMPLES / "lv-coarse.json")
beat = model.beat()
print(f"model: EDV {beat.landmarks['end_diastole']['volume_mm3'] / 1e3:.1f} ml, "
      f"SV {beat.stroke_volume_mm3 / 1e3:.1f} ml, EF {beat.ejection_fraction:.2f}, "
      f"peak {beat.landmarks['peak_pressure']['pressure_kPa']:.1f} kPa")

# %% [markdown]
# ## 3. The pig's heart fitted to beat 1
# `examples/measured-fit.json` (a `subject` job: the wall sized to the pig's, the passive law
# fitted to the occlusion's end-diastolic pairs, then the beat), cut down so that it runs in
# about a minute: two of its six beat parameters, two iterations, two local workers.

# %%
import json

job = json.loads((EXAMPLES / "measured-fit.json").read_text())
job["parameters"] = [p for p in job["parameters"] if p["name"] in ("t_max_kpa", "compliance_mm3_per_kpa")]
job["passive"]["optimiser"] = dict(job["optimiser"])  # the passive stage to convergence
job["optimiser"]["max_iterations"] = 2
fit = lvcal.run(job, OUT / "fit", local=2, base_dir=EXAMPLES, progress=True)
for p in fit["passive"]:
    print(f"passive  {p['name']:>24} = {p['value']:.4g}")
for p in fit["beat-1"]["parameters"]:
    print(f"beat 1   {p['name']:>24} = {p['value']:.4g} ± {p['std_error']:.2g}")

# %% [markdown]
# ## 4. The loops, measured and fitted
# `fit.csv` holds each compared signal (`pressure_kPa`, `aortic_pressure_kPa`, `volume_mm3`), measured
# beside the model's, at the recording's own times; the fitted loop is the model's volume at
# the frames against its LV pressure there.

# %%
import csv

with open(OUT / "fit" / "beat-1" / "fit.csv") as f:
    rows = list(csv.DictReader(f))
signal = {name: [r for r in rows if r["signal"] == name] for name in {r["signal"] for r in rows}}
print({name: len(r) for name, r in sorted(signal.items())})
column = lambda name, key: np.array([float(r[key]) for r in signal[name]])
frames = column("volume_mm3", "time_s")
fitted_pressure = np.interp(frames, column("pressure_kPa", "time_s"), column("pressure_kPa", "model"))
fitted_volume = column("volume_mm3", "model")
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot(beat1.volume_mm3 / 1e3, beat1.pressure_kPa, "o-", label="measured (frames)")
    ax.plot(fitted_volume / 1e3, fitted_pressure, "s-", label="model, fitted")
    ax.plot(beat.volume_mm3 / 1e3, beat.pressure_kPa, label="model, thesis parameters")
    ax.set_xlabel("volume (ml)")
    ax.set_ylabel("pressure (kPa)")
    ax.legend()
    fig.savefig(OUT / "loops.png", dpi=120)
    print(f"wrote {OUT / 'loops.png'}")
except ImportError:
    print("matplotlib is not installed: no plot")
print(f"fitted loop: volume {fitted_volume.min() / 1e3:.1f}–{fitted_volume.max() / 1e3:.1f} ml, "
      f"pressure {fitted_pressure.min():.2f}–{fitted_pressure.max():.2f} kPa")
