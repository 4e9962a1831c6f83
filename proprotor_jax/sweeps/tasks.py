"""One sweep task, as a worker runs it: an optimization into the task's own folder.

A task folder holds what ``proprotor-jax optimize`` writes (settings.json, history.jsonl,
result.json, design.png, convergence.png; :func:`proprotor_jax.cli.optimize_to_folder`) and
three files of the sweep:

- ``task.json``: the task (overrides, varied values, start point), written when planned;
- ``attempts.jsonl``: one line per start of the task (time, host, process id, the history
  records it found), so that a resubmission after a lost worker is visible;
- ``status.json``: written last, ``{"status": "finished" | "failed", ...}`` with the error
  and traceback of a failed task. A task is done when it says "finished" and result.json
  exists; anything else is run again (resuming from its history) by a resumed sweep.

:func:`run_task` never raises for a failure of the task itself (a bad setting, a solver
error): it records it and returns it, so that the sweep goes on and the engine's automatic
retries are kept for what they are for, a worker that died.
"""

from __future__ import annotations

import json
import os
import pathlib
import socket
import time
import traceback

from .bases import read_base
from .spec import SweepTask

STATUS_FILE = "status.json"
TASK_FILE = "task.json"
ATTEMPTS_FILE = "attempts.jsonl"


def run_task(task: SweepTask, folder, base_config: str) -> dict:
    """Optimize one task into ``folder``, resuming from its history where one exists.

    Args:
        task: the SweepTask (its overrides apply over ``base_config``; x0 its start point).
        folder: the task's folder (created); must be visible to the caller.
        base_config: path of the base config (TOML): a single-point case
            (:func:`proprotor_jax.cli.optimize_to_folder`) or a multi-point study
            (:func:`proprotor_jax.multipoint_run.optimize_multipoint_to_folder`).
    Returns:
        The status record written to ``folder/status.json``: status ("finished" or
        "failed"), task (the name), wall_time_s of this attempt, attempt (1 for the first
        start), and for a finished task success, iterations, objective; for a failed one
        error ("Type: message") and traceback.
    """
    from ..cli import optimize_to_folder
    from ..multipoint_run import optimize_multipoint_to_folder

    t0 = time.perf_counter()
    folder = pathlib.Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    attempt = _record_attempt(folder)
    status = {"task": task.name, "attempt": attempt}
    try:
        base = read_base(base_config)
        settings = base.task_settings(task.overrides)
        run = optimize_to_folder if base.kind == "case" else optimize_multipoint_to_folder
        _, record = run(settings, folder, x0=task.x0, resume=True, progress=False, announce=False)
        status.update(status="finished", success=bool(record["success"]),
                      iterations=int(record["iterations"]), objective=float(record["objective"]))
    except Exception as exc:  # noqa: BLE001 - a task's failure is its result, not the sweep's end
        status.update(status="failed", error=f"{type(exc).__name__}: {exc}",
                      traceback=traceback.format_exc())
    status["wall_time_s"] = time.perf_counter() - t0
    write_json_atomic(folder / STATUS_FILE, status)
    return status


def read_status(folder) -> dict | None:
    """The task's status.json, or None where there is none (not run, or still running)."""
    path = pathlib.Path(folder) / STATUS_FILE
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def is_finished(folder) -> bool:
    """True where the task finished (status "finished" and its result.json written)."""
    status = read_status(folder)
    return bool(status and status.get("status") == "finished"
                and (pathlib.Path(folder) / "result.json").is_file())


def read_attempts(folder) -> list:
    """The attempts.jsonl records of a task (a torn last line is skipped)."""
    path = pathlib.Path(folder) / ATTEMPTS_FILE
    if not path.is_file():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            break
    return out


def history_length(folder) -> int:
    """Complete records in the task's history.jsonl (0 where there is none)."""
    path = pathlib.Path(folder) / "history.jsonl"
    try:
        text = path.read_bytes()
    except OSError:
        return 0
    # a line is complete once its newline is written (the writer flushes whole records)
    return text.count(b"\n")


def write_json_atomic(path, value) -> None:
    """Write JSON so that a reader sees the old file or the new one, never half of one."""
    path = pathlib.Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(value, indent=2) + "\n")
    os.replace(tmp, path)


def _record_attempt(folder: pathlib.Path) -> int:
    attempt = len(read_attempts(folder)) + 1
    line = {"attempt": attempt, "time": time.time(), "host": socket.gethostname(),
            "pid": os.getpid(), "worker": _worker_address(),
            "history_records": history_length(folder)}
    (folder / STATUS_FILE).unlink(missing_ok=True)  # a rerun is not done until it says so
    with open(folder / ATTEMPTS_FILE, "a") as fh:
        fh.write(json.dumps(line) + "\n")
        fh.flush()
        os.fsync(fh.fileno())
    return attempt


def _worker_address() -> str | None:
    """The Dask worker running this task, or None outside one."""
    try:
        from distributed import get_worker
    except ImportError:
        return None
    try:
        return get_worker().address
    except ValueError:  # not inside a worker (the in-process executor)
        return None
