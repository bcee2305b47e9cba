"""Type stubs of ``lvcal._native``, the Rust extension (``python/src/lib.rs``). JSON in, JSON out:
the job files' own forms and units."""

from typing import Any, Callable, Dict, List, Optional, Tuple

class JobError(ValueError):
    """A job, model or recording that cannot be run: names the field and the reason."""

class RunError(RuntimeError):
    """A valid job that failed while it ran."""

def run_job(
    job: str,
    base_dir: str,
    out_dir: str,
    local: int = 0,
    workers: List[str] = ...,
    threads: Optional[int] = None,
    worker_program: Optional[str] = None,
    resume: bool = False,
    progress: Optional[Callable[[Dict[str, Any]], None]] = None,
) -> Tuple[str, List[str]]: ...
def read_model(source: str, base_dir: str) -> str: ...
def model_with_parameters(model_json: str, values: Dict[str, float]) -> str: ...
def beat(model_json: str, threads: Optional[int] = None) -> str: ...
def filling(model_json: str, pressures_kpa: List[float], threads: Optional[int] = None) -> str: ...
def read_recording(csv: str, origin: str) -> str: ...
def recording_csv(recording_json: str) -> str: ...
def schema(kind: str) -> str: ...
def worker(argv: List[str]) -> None: ...
