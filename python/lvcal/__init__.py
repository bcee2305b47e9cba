"""lvcal in Python: the left ventricle over one beat, calibrated to pressure–volume data.

The same solver, calibrator and diagnosis as the ``coordinator`` command, reached from a
notebook. Every function takes the job files' own fields and units (kPa, mm³, s, mm; see
``docs/job-files.md``), and a job run here is the job the coordinator runs — the same parser,
checks and code, the same numbers to the last bit.

- :func:`run` — any job kind, as ``coordinator --job`` runs it; ``result.json`` as a dict.
- :class:`HeartModel` — a model file: :meth:`~HeartModel.beat`, :meth:`~HeartModel.filling`.
- :class:`Recording` — a recorded beat (CSV), and :func:`import_traces` for raw traces.
- :func:`calibrate`, :func:`diagnose` — the calibration and diagnosis jobs' fields as arguments.
- :func:`schema` — the JSON Schema of a job kind.

Errors are :class:`JobError` (a ``ValueError``: the message names the field and the reason, as
the CLI's do) and :class:`RunError` (a ``RuntimeError``: a valid job that failed while it ran).
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import sysconfig
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._native import JobError, RunError

__all__ = [
    "Beat",
    "Filling",
    "HeartModel",
    "JobError",
    "Recording",
    "RunError",
    "calibrate",
    "diagnose",
    "import_traces",
    "run",
    "schema",
]

#: A job: a dict of the job file's fields, or the path of a job file.
Job = Union[Mapping[str, Any], str, "os.PathLike[str]"]
#: A progress sink: a callable taking each event's dict, ``True`` for a bar, or ``None``.
Progress = Union[Callable[[Dict[str, Any]], None], bool, None]


def _job_text(job: Job, base_dir: Optional[Union[str, "os.PathLike[str]"]]) -> Tuple[str, str]:
    """The job's JSON text and the folder its relative paths start from."""
    if isinstance(job, Mapping):
        return json.dumps(dict(job)), str(base_dir if base_dir is not None else Path.cwd())
    path = Path(job)
    try:
        text = path.read_text()
    except OSError as e:
        raise JobError(f"cannot read job file {path}: {e}") from None
    return text, str(base_dir if base_dir is not None else (path.parent if str(path.parent) else "."))


def _worker_program() -> str:
    """The ``lvcal-worker`` command this package installs (the worker of ``local=N``)."""
    name = "lvcal-worker" + (".exe" if os.name == "nt" else "")
    scripts = Path(sysconfig.get_path("scripts")) / name
    found = scripts if scripts.is_file() else shutil.which(name)
    if not found:
        raise RunError("local workers need the `lvcal-worker` command of this package, which is not on PATH")
    return str(found)


class _Bar:
    """Progress as a tqdm bar when tqdm is installed, else one line per event on stderr."""

    def __init__(self) -> None:
        try:
            from tqdm.auto import tqdm  # type: ignore[import-not-found]

            self._bar: Any = tqdm(unit="iteration")
        except ImportError:
            self._bar = None

    def __call__(self, event: Dict[str, Any]) -> None:
        if self._bar is not None:
            if "iteration" in event:
                self._bar.update(1)
                self._bar.set_postfix(cost=f"{event['cost']:.6e}", evaluations=event["evaluations"])
            else:
                self._bar.set_description(event.get("stage", ""))
        elif "iteration" in event:
            print(f"lvcal: iteration {event['iteration']}: cost {event['cost']:.6e}, "
                  f"{event['evaluations']} evaluations", file=sys.stderr)
        else:
            print(f"lvcal: {event.get('stage', '')}", file=sys.stderr)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def run(
    job: Job,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    *,
    local: int = 0,
    workers: Sequence[str] = (),
    threads: Optional[int] = None,
    resume: bool = False,
    progress: Progress = None,
    base_dir: Optional[Union[str, "os.PathLike[str]"]] = None,
) -> Dict[str, Any]:
    """Runs a job of any kind, as ``coordinator --job`` does, and returns ``result.json``.

    Args:
        job: the job's fields as a dict (with ``kind``), or a job file's path.
        out: the output folder (``result.json``, CSV files, plots, the evaluation log that
            ``resume`` reads); ``None``: a temporary folder, removed once the result is read.
        local: local worker processes for a calibration's simulations; 0 runs them in this
            process on ``threads`` threads.
        workers: addresses (``host:port``) of running ``worker`` processes.
        threads: threads for assembly and factorisation (default: all cores).
        resume: continue a killed calibration from the evaluation log in ``out``.
        progress: a callable taking each event as a dict — ``{"iteration", "cost",
            "evaluations"}`` per accepted optimiser iteration, ``{"stage"}`` per stage of a
            long job — or ``True`` for a bar (tqdm if installed).
        base_dir: where a dict job's relative paths start (default: the current folder; a job
            file's own folder for a path).

    Raises:
        JobError: the job cannot be run (the field and the reason).
        RunError: the job failed while it ran.
    """
    return _run(job, out, "result.json", local=local, workers=workers, threads=threads, resume=resume,
                progress=progress, base_dir=base_dir)


def _run(job: Job, out: Optional[Union[str, "os.PathLike[str]"]], read: str, *, local: int = 0,
         workers: Sequence[str] = (), threads: Optional[int] = None, resume: bool = False,
         progress: Progress = None, base_dir: Optional[Union[str, "os.PathLike[str]"]] = None) -> Dict[str, Any]:
    """Runs `job` into `out` (or a temporary folder) and returns the JSON file `read` of it."""
    text, base = _job_text(job, base_dir)
    if resume and out is None:
        raise JobError("resume: needs `out`, the folder of the run to continue")
    scratch = None if out is not None else tempfile.mkdtemp(prefix="lvcal-")
    target = Path(out) if out is not None else Path(scratch)
    sink = _Bar() if progress is True else (progress or None)
    try:
        _native.run_job(
            text,
            base,
            str(target),
            local=local,
            workers=list(workers),
            threads=threads,
            worker_program=_worker_program() if local > 0 else None,
            resume=resume,
            progress=sink,
        )
        return json.loads((target / read).read_text())
    finally:
        if isinstance(sink, _Bar):
            sink.close()
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)


def _job_of(kind: str, fields: Mapping[str, Any]) -> Dict[str, Any]:
    job = {"kind": kind}
    for k, v in fields.items():
        job[k] = v.to_dict() if isinstance(v, HeartModel) else v
    return job


def calibrate(
    *,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    local: int = 0,
    workers: Sequence[str] = (),
    threads: Optional[int] = None,
    progress: Progress = None,
    base_dir: Optional[Union[str, "os.PathLike[str]"]] = None,
    **fields: Any,
) -> Dict[str, Any]:
    """Fits model parameters to data: a ``calibrate`` job with ``fields`` (``ventricle`` — a
    model file's path, a dict or a :class:`HeartModel` — ``parameters``, ``data``, ``cycle``,
    ``optimiser``; see ``docs/schema/calibrate.schema.json``). Returns the report: the fitted
    parameters with their standard errors, the cost, the iterations, why it stopped."""
    return run(_job_of("calibrate", fields), out, local=local, workers=workers, threads=threads,
               progress=progress, base_dir=base_dir)


def diagnose(
    *,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    local: int = 0,
    workers: Sequence[str] = (),
    threads: Optional[int] = None,
    progress: Progress = None,
    base_dir: Optional[Union[str, "os.PathLike[str]"]] = None,
    **fields: Any,
) -> Dict[str, Any]:
    """What the calibrated model gets wrong on a recorded beat, and why: a ``diagnose`` job
    with ``fields`` (a calibration's, plus ``catalogue``, ``heldout``, ``significance``,
    ``fit_best``). Returns the report (``diagnosis.json``): the ``verdict`` and ``cause``, the
    baseline, the ``candidates`` with their scores, fitted parameters and standard errors, and
    the held-out beats."""
    return _run(_job_of("diagnose", fields), out, "diagnosis.json", local=local, workers=workers,
                threads=threads, progress=progress, base_dir=base_dir)


def import_traces(
    job: Job,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    *,
    frame: bool = True,
    base_dir: Optional[Union[str, "os.PathLike[str]"]] = None,
) -> Any:
    """Measured traces to beats: runs an ``import`` job (``pressure``, ``volume`` files and
    their columns; see ``docs/schema/import.schema.json``) and returns the beat table — a
    pandas DataFrame when pandas is installed and ``frame``, else a list of dicts. With
    ``out``, the per-beat recordings (``Recording.from_csv``) and loops are written there."""
    if isinstance(job, Mapping):
        job = {"kind": "import", **dict(job)}
    beats = run(job, out, base_dir=base_dir)["beats"]
    if frame:
        try:
            import pandas  # type: ignore[import-not-found]

            return pandas.DataFrame(beats)
        except ImportError:
            pass
    return beats


def schema(kind: str) -> Dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a job kind — ``cantilever``, ``calibrate``,
    ``simulate``, ``land2015``, ``synthesize``, ``diagnose``, ``import``, ``subject`` — or of a
    model file (``model``)."""
    return json.loads(_native.schema(kind))


@dataclass(frozen=True)
class Filling:
    """A quasi-static filling curve, the unloaded state first."""

    #: Cavity pressure (kPa).
    pressure_kPa: np.ndarray
    #: Cavity volume (mm³).
    volume_mm3: np.ndarray

    @staticmethod
    def _of(points: List[Dict[str, float]]) -> "Filling":
        return Filling(
            pressure_kPa=np.array([p["pressure_kPa"] for p in points], dtype=float),
            volume_mm3=np.array([p["volume_mm3"] for p in points], dtype=float),
        )


@dataclass(frozen=True)
class Beat:
    """One simulated beat from end-diastole (t = 0): the trace at the accepted time steps."""

    #: Time since end-diastole (s).
    time_s: np.ndarray
    #: Cavity pressure (kPa).
    pressure_kPa: np.ndarray
    #: Cavity volume (mm³).
    volume_mm3: np.ndarray
    #: Aortic outflow −dV/dt (mm³/s; 0 in the isovolumic phases).
    flow_mm3_per_s: np.ndarray
    #: The phase of each step (``ivc``, ``ejection``, ``ivr``, ``refilling``).
    phase: np.ndarray
    #: The filling from the unloaded state to end-diastole.
    filling: Filling
    #: Landmarks reached: ``end_diastole``, ``end_ivc``, ``peak_pressure``, ``end_ejection``,
    #: ``end_ivr`` — each ``{"time_s", "pressure_kPa", "volume_mm3"}`` or ``None``.
    landmarks: Dict[str, Any]
    #: Why the beat stopped early (``None``: it did not).
    failure: Optional[Dict[str, Any]]
    #: Cost accounting (steps, Newton iterations).
    stats: Dict[str, Any] = field(default_factory=dict)

    @property
    def stroke_volume_mm3(self) -> Optional[float]:
        """EDV − the volume at the end of ejection (mm³), where both were reached."""
        ed, ee = self.landmarks.get("end_diastole"), self.landmarks.get("end_ejection")
        return None if ed is None or ee is None else ed["volume_mm3"] - ee["volume_mm3"]

    @property
    def ejection_fraction(self) -> Optional[float]:
        """Stroke volume / EDV (dimensionless)."""
        sv, ed = self.stroke_volume_mm3, self.landmarks.get("end_diastole")
        return None if sv is None else sv / ed["volume_mm3"]


class HeartModel:
    """An LV model: the model file's fields (geometry, discretisation, material, fibres,
    active law, activation, afterload, cycle), read and checked as a job's ``ventricle`` is."""

    def __init__(self, spec: Mapping[str, Any]):
        self._json = _native.read_model(json.dumps(dict(spec)), ".")

    @classmethod
    def _of_json(cls, text: str) -> "HeartModel":
        model = cls.__new__(cls)
        model._json = text
        return model

    @classmethod
    def from_file(cls, path: Union[str, "os.PathLike[str]"]) -> "HeartModel":
        """Reads a model file (``examples/lv-coarse.json``)."""
        return cls._of_json(_native.read_model(json.dumps(str(path)), "."))

    @classmethod
    def from_dict(cls, spec: Mapping[str, Any]) -> "HeartModel":
        """A model from the model file's fields."""
        return cls(spec)

    def to_dict(self) -> Dict[str, Any]:
        """The model file's fields (every default written out)."""
        return json.loads(self._json)

    def with_parameters(self, **values: float) -> "HeartModel":
        """A copy with parameters set, by the names of a calibration's ``parameters``, each in
        its own unit: ``model.with_parameters(t_max_kpa=120.0, compliance_mm3_per_kpa=4000)``."""
        return HeartModel._of_json(_native.model_with_parameters(self._json, {k: float(v) for k, v in values.items()}))

    def beat(self, threads: Optional[int] = None) -> Beat:
        """Simulates one beat: filling to end-diastole, then the cycle (the GIL released)."""
        b = json.loads(_native.beat(self._json, threads))
        return Beat(
            time_s=np.array(b["time_s"], dtype=float),
            pressure_kPa=np.array(b["pressure_kPa"], dtype=float),
            volume_mm3=np.array(b["volume_mm3"], dtype=float),
            flow_mm3_per_s=np.array(b["flow_mm3_per_s"], dtype=float),
            phase=np.array(b["phase"], dtype=str),
            filling=Filling._of(b["filling"]),
            landmarks=b["landmarks"],
            failure=b["failure"],
            stats=b["stats"],
        )

    def filling(self, pressures_kPa: Sequence[float], threads: Optional[int] = None) -> Filling:
        """The quasi-static filling through ``pressures_kPa`` (kPa, ascending), the unloaded
        state first."""
        return Filling._of(json.loads(_native.filling(self._json, [float(p) for p in pressures_kPa], threads)))

    def __repr__(self) -> str:
        d = self.to_dict()
        return f"HeartModel(particles={d['discretisation']['particles']})"


class Recording:
    """A recorded beat: times since end-diastole with the cavity pressure and volume, and
    optionally each sample's phase (the job files' recording CSV)."""

    def __init__(self, data: Mapping[str, Any]):
        self._data = dict(data)

    @classmethod
    def from_csv(cls, path: Union[str, "os.PathLike[str]"]) -> "Recording":
        """Reads a recording CSV (``time_s``, ``pressure_kPa`` or ``pressure_mmHg``,
        ``volume_mm3`` or ``volume_ml``, optionally ``phase``); errors name the line and the
        column."""
        try:
            text = Path(path).read_text()
        except OSError as e:
            raise JobError(f"cannot read recording {path}: {e}") from None
        return cls(json.loads(_native.read_recording(text, str(path))))

    @classmethod
    def from_arrays(
        cls,
        time_s: Sequence[float],
        pressure_kPa: Sequence[float],
        volume_mm3: Sequence[float],
        phase: Optional[Sequence[str]] = None,
    ) -> "Recording":
        """A recording from columns (s, kPa, mm³), checked as a CSV file is."""
        columns = [np.asarray(time_s, dtype=float), np.asarray(pressure_kPa, dtype=float),
                   np.asarray(volume_mm3, dtype=float)]
        header = "time_s,pressure_kPa,volume_mm3" + (",phase" if phase is not None else "")
        rows = [header]
        for k in range(max(len(c) for c in columns)):
            cells = [repr(float(c[k])) if k < len(c) else "" for c in columns]
            if phase is not None:
                cells.append(str(phase[k]) if k < len(phase) else "")
            rows.append(",".join(cells))
        return cls(json.loads(_native.read_recording("\n".join(rows) + "\n", "from_arrays")))

    @property
    def time_s(self) -> np.ndarray:
        """Times of the volume frames since end-diastole (s)."""
        return np.array(self._data["time_s"], dtype=float)

    @property
    def pressure_kPa(self) -> np.ndarray:
        """Cavity pressure at the frames (kPa)."""
        return np.array(self._data["pressure_kPa"], dtype=float)

    @property
    def volume_mm3(self) -> np.ndarray:
        """Cavity volume at the frames (mm³)."""
        return np.array(self._data["volume_mm3"], dtype=float)

    @property
    def phase(self) -> Optional[np.ndarray]:
        """Each frame's phase, where the recording names it."""
        p = self._data.get("phase")
        return None if p is None else np.array(p, dtype=str)

    def to_dict(self) -> Dict[str, Any]:
        """The recording's fields (with the LV and aortic pressures at their own rate, where
        recorded)."""
        return json.loads(json.dumps(self._data))

    def to_csv(self, path: Optional[Union[str, "os.PathLike[str]"]] = None) -> str:
        """The recording as CSV text, written to ``path`` when given."""
        text = _native.recording_csv(json.dumps(self._data))
        if path is not None:
            Path(path).write_text(text)
        return text

    def __len__(self) -> int:
        return len(self._data["time_s"])
