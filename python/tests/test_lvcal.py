"""The Python package against the coordinator it wraps: the same job gives the same bits through
``lvcal.run`` as through ``coordinator --job``; a beat, a coarse calibration and a coarse
diagnosis; bad input raises with the field named; every shipped job validates against its
JSON Schema. Coarse models keep the whole file near a minute on two cores."""

import csv
import json
import subprocess
from pathlib import Path

import jsonschema
import numpy as np
import pytest

import lvcal

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
COORDINATOR = ROOT / "target" / "release" / "coordinator"


def cli(job: dict, tmp: Path, name: str) -> Path:
    """Runs `job` with the coordinator binary into tmp/name and returns that folder."""
    path = tmp / f"{name}.json"
    path.write_text(json.dumps(job))
    return cli_file(path, tmp / name)


def cli_file(path: Path, out: Path) -> Path:
    """Runs the job file `path` with the coordinator binary into `out`."""
    done = subprocess.run([str(COORDINATOR), "--job", str(path), "--out", str(out), "--local", "0"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return out


#: The wall-clock fields of a result (everything else is compared to the bit).
TIMINGS = {"points_s", "assembly_s", "factorisation_s", "solves_s"}


def without_timings(value):
    """A result with its wall-clock fields (`elapsed*`, the solver's phase times) dropped."""
    if isinstance(value, dict):
        return {k: without_timings(v) for k, v in value.items() if not (k.startswith("elapsed") or k in TIMINGS)}
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value


def coarse_lv() -> dict:
    """The 48-particle LV of tests/diagnose.rs: Tables 7.11–7.12 on a [2, 6, 4] lattice."""
    lv = lvcal.HeartModel.from_file(EXAMPLES / "lv-coarse.json").to_dict()
    lv["discretisation"]["particles"] = [2, 6, 4]
    return lv


CYCLE = {"step_control": {"geometric": {"growth": 1.25}}, "initial_step_s": 0.001, "max_step_s": 0.01}


def test_a_beat_is_the_coordinators_beat_to_the_bit(tmp_path):
    model = {"kind": "simulate", "model": str(EXAMPLES / "lv-coarse.json"), "beat": True}
    out = cli(model, tmp_path, "beat")
    with open(out / "trace.csv") as f:
        rows = list(csv.DictReader(f))
    beat = lvcal.HeartModel.from_file(EXAMPLES / "lv-coarse.json").beat()
    assert beat.failure is None
    for column, values in [("time_s", beat.time_s), ("pressure_kPa", beat.pressure_kPa),
                           ("volume_mm3", beat.volume_mm3), ("flow_mm3_per_s", beat.flow_mm3_per_s)]:
        assert np.array_equal(np.array([float(r[column]) for r in rows]), values), column
    assert list(beat.phase) == [r["phase"] for r in rows]
    cli_result = json.loads((out / "result.json").read_text())
    assert beat.landmarks == cli_result["landmarks"]
    assert beat.stroke_volume_mm3 == cli_result["stroke_volume_mm3"]
    assert without_timings(lvcal.run(model)) == without_timings(cli_result)


def test_parameters_are_set_by_name_and_unknown_names_refused():
    model = lvcal.HeartModel.from_file(EXAMPLES / "lv-coarse.json")
    stiffer = model.with_parameters(a=2.0 * model.to_dict()["material"]["a"])
    soft, stiff = model.filling([1.0]), stiffer.filling([1.0])
    assert stiff.volume_mm3[-1] < soft.volume_mm3[-1], "a stiffer wall fills less at the same pressure"
    assert soft.volume_mm3[0] == stiff.volume_mm3[0], "the unloaded cavity does not depend on the stiffness"
    with pytest.raises(lvcal.JobError, match="heart_rate"):
        model.with_parameters(heart_rate=60.0)
    with pytest.raises(lvcal.JobError, match="ascending"):
        model.filling([1.0, 0.5])


def test_a_coarse_calibration_is_the_coordinators_on_one_worker_and_in_process(tmp_path):
    job = json.loads((EXAMPLES / "cantilever-calibrate.json").read_text())
    job["optimiser"] = {**job.get("optimiser", {}), "max_iterations": 3}
    cli_result = json.loads((cli(job, tmp_path, "cal") / "result.json").read_text())
    events = []
    in_process = lvcal.run(job, tmp_path / "py", progress=events.append)
    on_a_worker = lvcal.calibrate(local=1, **{k: v for k, v in job.items() if k != "kind"})
    assert without_timings(in_process) == without_timings(cli_result)
    assert without_timings(on_a_worker) == without_timings(cli_result)
    iterations = [e["iteration"] for e in events if "iteration" in e]
    assert iterations == list(range(1, len(iterations) + 1)) and iterations, events
    assert all(e["cost"] >= 0 and e["evaluations"] > 0 for e in events if "iteration" in e)
    assert (tmp_path / "py" / "result.json").is_file()


def test_a_coarse_diagnosis_names_the_hidden_offset(tmp_path):
    (tmp_path / "lv.json").write_text(json.dumps(coarse_lv()))
    size = 3000.0
    recording = lvcal.run({"kind": "synthesize", "model": "lv.json", "cycle": {**CYCLE, "end_diastolic_pressure_kpa": 1.0},
                           "truth": {}, "effects": {"volume_offset_mm3": size}, "interval_s": 0.008,
                           "noise": {"pressure_kPa": 0.05, "volume_mm3": 150.0, "seed": 7}},
                          tmp_path / "syn", base_dir=tmp_path)
    assert recording["kind"] == "synthesize"
    beat = lvcal.Recording.from_csv(tmp_path / "syn" / "recording.csv")
    assert len(beat) > 20 and beat.phase is not None
    parameters = [{"name": n, "start": 1.03 * v, "lower": 0.5 * v, "upper": 2.0 * v}
                  for n, v in [("t_max_kpa", 136.9), ("compliance_mm3_per_kpa", 4476.2),
                               ("resistance_kpa_s_per_mm3", 8.13e-5)]]
    report = lvcal.diagnose(ventricle="lv.json", cycle=CYCLE, parameters=parameters,
                            data={"recording": "syn/recording.csv"},
                            optimiser={"evaluation_precision": 1e-8, "eps_reduction": 1e-6, "trial_batch": 2},
                            catalogue=["volume_offset", "pressure_offset"], base_dir=tmp_path)
    assert report["verdict"] == "explained" and report["cause"] == "volume_offset", report["verdict"]
    fitted = report["candidates"][0]["parameters"][0]
    assert abs(fitted["value"] - size) <= 3.0 * fitted["std_error"], fitted


def test_bad_jobs_raise_naming_the_field(tmp_path):
    beam = {"size_m": [10, -1, 1], "youngs_modulus_pa": 2100, "poisson_ratio": 0.3, "tractions_pa": [1]}
    with pytest.raises(lvcal.JobError, match="size_m"):
        lvcal.run({"kind": "cantilever", "beam": beam})
    with pytest.raises(lvcal.JobError, match="unknown kind"):
        lvcal.run({"kind": "cantilevr"})
    with pytest.raises(lvcal.JobError, match="optimizer"):
        lvcal.calibrate(ventricle=str(EXAMPLES / "lv-coarse.json"), parameters=[], data={}, optimizer={})
    with pytest.raises(lvcal.JobError, match="cannot read job file"):
        lvcal.run(tmp_path / "missing.json")
    assert issubclass(lvcal.JobError, ValueError) and issubclass(lvcal.RunError, RuntimeError)


def test_recordings_round_trip_and_bad_cells_are_named(tmp_path):
    t = np.linspace(0.0, 0.4, 6)
    rec = lvcal.Recording.from_arrays(t, 1.0 + t, 9e4 - 1e5 * t, ["ivc", "ivc", "ejection", "ejection", "ivr", "ivr"])
    path = tmp_path / "r.csv"
    rec.to_csv(path)
    back = lvcal.Recording.from_csv(path)
    assert np.array_equal(back.time_s, t) and np.array_equal(back.volume_mm3, 9e4 - 1e5 * t)
    assert list(back.phase) == ["ivc", "ivc", "ejection", "ejection", "ivr", "ivr"]
    with pytest.raises(lvcal.JobError, match="volume_mm3"):
        lvcal.Recording.from_arrays(t, 1.0 + t, -1.0 - t)


def test_every_shipped_job_and_model_validates_against_its_schema():
    checked = 0
    for path in sorted(EXAMPLES.glob("*.json")):
        value = json.loads(path.read_text())
        kind = value.get("kind", "model")
        jsonschema.Draft202012Validator(lvcal.schema(kind)).validate(value)
        shipped = json.loads((ROOT / "docs" / "schema" / f"{kind}.schema.json").read_text())
        assert shipped == lvcal.schema(kind)
        checked += 1
    assert checked >= 15
    bad = json.loads((EXAMPLES / "systolic.json").read_text())
    bad["optimizer"] = bad.pop("optimiser")
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, lvcal.schema("calibrate"))
    with pytest.raises(lvcal.JobError, match="unknown kind"):
        lvcal.schema("beam")


@pytest.mark.skipif(not (ROOT.parent / "shared" / "data" / "pv-measured").is_dir(), reason="no measured recording")
def test_the_swine_traces_import_to_the_coordinators_beat_table(tmp_path):
    beats = lvcal.import_traces(EXAMPLES / "measured-import.json", tmp_path / "py", frame=False)
    out = cli_file(EXAMPLES / "measured-import.json", tmp_path / "cli")
    assert beats == json.loads((out / "result.json").read_text())["beats"]
    assert len(beats) == 20 and beats[0]["beat"] == 1
    assert (tmp_path / "py" / "beats.csv").read_text() == (out / "beats.csv").read_text()
    assert (tmp_path / "py" / "beat-1.csv").is_file()


def test_the_gil_is_released_while_a_beat_is_solved():
    import threading
    import time

    model = lvcal.HeartModel.from_file(EXAMPLES / "lv-coarse.json")
    done = threading.Event()
    solver = threading.Thread(target=lambda: (model.beat(threads=1), done.set()))
    ticks = 0
    solver.start()
    start = time.perf_counter()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    solver.join()
    elapsed = time.perf_counter() - start
    # Held for the whole beat, the GIL would let this loop tick a handful of times at most.
    assert elapsed > 0.2 and ticks > 0.2 * elapsed / 0.001, (ticks, elapsed)
