"""Running a sweep: its tasks on Dask distributed (a LocalCluster or a running scheduler) or
one after another in this process, with one progress line per task event.

Engine: Dask distributed (``pip install -e '.[distributed]'``). Each task is one
:func:`proprotor_jax.sweeps.tasks.run_task` call; a worker runs one task at a time (one thread
per worker: an optimization is one process's work, and JAX's compiled functions, kept per
process, are reused by the worker's next task of the same settings and shapes). A worker that
dies is replaced (by its nanny) and the scheduler runs its task again, which resumes from the
task's history (Dask's ``distributed.scheduler.allowed-failures`` deaths per task, default 3,
then the task is recorded as failed with KilledWorker). A task that fails records its error
and the others go on.

The output folder must be visible at the same path to every worker (this machine's disk for
a LocalCluster, a shared file system for a cluster of machines): the tasks write into it and
this process watches their files for the progress lines.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import dataclasses
import json
import logging
import os
import pathlib
import time

from ..settings import json_compatible
from .report import write_report
from .spec import SweepSpec, SweepTask
from .tasks import (
    STATUS_FILE,
    TASK_FILE,
    history_length,
    is_finished,
    read_attempts,
    read_status,
    run_task,
    write_json_atomic,
)

SWEEP_FILE = "sweep.json"
LOG_FILE = "sweep.log"


@dataclasses.dataclass(frozen=True)
class SweepEvent:
    """One progress event: elapsed_s since the sweep started, task (its name; None for the
    sweep as a whole), kind ("planned", "skipped", "started", "iteration", "finished",
    "failed", "summary") and a one-line message."""

    elapsed_s: float
    task: str | None
    kind: str
    message: str

    def __str__(self) -> str:
        who = self.task if self.task is not None else "sweep"
        return f"[{self.elapsed_s:8.1f} s] {who}: {self.message}"


@dataclasses.dataclass(frozen=True)
class SweepOutcome:
    """What a sweep did: out (the folder), rows (one dict per task, the table's rows),
    finished / failed / skipped (task names), wall_time_s, and the paths of the table (csv,
    markdown) and of the figure (None where none fits)."""

    out: str
    rows: tuple
    finished: tuple
    failed: tuple
    skipped: tuple
    wall_time_s: float
    csv: str
    markdown: str
    figure: str | None

    @property
    def converged(self) -> tuple:
        """Names of the finished tasks whose optimization met its KKT tolerances."""
        return tuple(r["task"] for r in self.rows if r["status"] == "finished" and r["success"])


def default_workers() -> int:
    """The CPU cores this process may use (one worker per core)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def worker_environment(threads: int) -> dict:
    """Environment of a worker process that may use ``threads`` cores: the native kernels'
    thread count (PROPROTOR_JAX_THREADS) and OpenMP's; with one thread, XLA's CPU thread pool
    off as well (XLA_FLAGS, read when the worker first uses JAX). XLA has no flag for a pool
    of more threads than one but fewer than the cores, so with several threads per worker it
    keeps its default (the BEMT's small arrays barely use it; the lattice's cost is native)."""
    if threads < 1:
        raise ValueError(f"threads must be >= 1, got {threads}")
    env = {"PROPROTOR_JAX_THREADS": str(threads), "OMP_NUM_THREADS": str(threads)}
    if threads == 1:
        flags = os.environ.get("XLA_FLAGS", "")
        env["XLA_FLAGS"] = (flags + " --xla_cpu_multi_thread_eigen=false "
                                    "intra_op_parallelism_threads=1").strip()
    return env


@contextlib.contextmanager
def local_cluster(workers: int, threads_per_worker: int | None = None):
    """A Dask LocalCluster of ``workers`` processes on this machine and a Client on it.

    Each worker runs one task at a time and may use ``threads_per_worker`` cores (default:
    the cores divided among the workers, at least 1), set in its environment before it first
    uses JAX (:func:`worker_environment`), so that the workers together do not oversubscribe
    the cores. No memory limit (a lattice optimization may need several GB; the nanny would
    otherwise kill it) and no dashboard.
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:
        raise ValueError("sweep: Dask distributed is not installed: pip install -e "
                         "'.[distributed]' (or run the tasks in this process: workers = 0)") from exc
    if workers < 1:
        raise ValueError(f"workers must be >= 1 for a LocalCluster, got {workers}")
    threads = threads_per_worker or max(1, default_workers() // workers)
    # silence_logs: the engine's warnings (a worker slow to shut down at the end) would
    # interleave with the progress lines; a lost worker shows there as a task's next attempt
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           memory_limit=0, dashboard_address=None, silence_logs=logging.ERROR,
                           env=worker_environment(threads))
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def run_sweep(spec, out, *, workers: int | None = None, scheduler: str | None = None,
              client=None, resume: bool = False, on_event=print, poll_s: float = 1.0,
              progress_s: float = 10.0) -> SweepOutcome:
    """Run every task of a sweep into ``out/<task>/`` and gather the results.

    Args:
        spec: a SweepSpec or the path of a sweep file.
        out: the sweep's folder: sweep.json (the plan), sweep.log (the progress lines), a
            folder per task (see proprotor_jax.sweeps.tasks), results.csv, results.md and
            sweep.png (proprotor_jax.sweeps.report).
        workers: processes of a LocalCluster started for the sweep (default: one per core);
            0 runs the tasks one after another in this process, without Dask.
        scheduler: address of a running Dask scheduler (``tcp://host:port``) instead.
        client: a distributed.Client to use instead (left open).
        resume: continue a sweep in ``out``: finished tasks are skipped, the others resume
            from their histories. Without it, a folder that holds a sweep is refused.
        on_event: called with each SweepEvent (default: print its line).
        poll_s: how often the task files are read for progress [s].
        progress_s: least time between two iteration lines of one task [s].
    Returns:
        SweepOutcome. Raises ValueError for a bad sweep file, a folder holding another sweep
        (or, without ``resume``, any sweep) and a missing Dask.
    """
    spec = spec if isinstance(spec, SweepSpec) else SweepSpec.from_toml(spec)
    if sum(v is not None for v in (workers, scheduler, client)) > 1:
        raise ValueError("give one of workers, scheduler and client")
    out = pathlib.Path(out)
    tasks = spec.tasks()
    _prepare_folder(spec, tasks, out, resume)
    t0 = time.perf_counter()
    with open(out / LOG_FILE, "a") as log:

        def emit(task, kind, message):
            event = SweepEvent(time.perf_counter() - t0, task, kind, message)
            log.write(str(event) + "\n")
            log.flush()
            if on_event is not None:
                on_event(event)

        skipped = [t for t in tasks if resume and is_finished(out / t.name)]
        todo = [t for t in tasks if t not in skipped]
        emit(None, "planned", f"{spec.name}: {len(tasks)} tasks, {len(todo)} to run, "
                              f"{len(skipped)} finished before")
        for t in skipped:
            emit(t.name, "skipped", "skipped (finished in an earlier run)")
        with _executor(workers, scheduler, client) as executor:
            statuses = _drive(executor, todo, out, spec.base, emit, poll_s, progress_s)
        report = write_report(spec, tasks, out)
        finished = tuple(t.name for t in todo if statuses[t.name].get("status") == "finished")
        outcome = SweepOutcome(
            out=str(out), rows=tuple(report["rows"]), finished=finished,
            failed=tuple(t.name for t in todo if t.name not in finished),
            skipped=tuple(t.name for t in skipped), wall_time_s=time.perf_counter() - t0,
            csv=report["csv"], markdown=report["markdown"], figure=report["figure"])
        converged = sum(name in outcome.converged for name in finished)
        emit(None, "summary", f"{spec.name}: {len(tasks)} tasks: {len(finished)} finished "
                              f"({converged} converged), {len(outcome.failed)} failed, "
                              f"{len(skipped)} skipped; {outcome.wall_time_s:.1f} s; "
                              f"table {report['markdown']}")
    return outcome


def _prepare_folder(spec: SweepSpec, tasks, out: pathlib.Path, resume: bool) -> None:
    """Write the plan (sweep.json, task.json per task); refuse a folder whose plan differs."""
    plan = {"name": spec.name, "sweep_file": str(pathlib.Path(spec.path).resolve()),
            "base": spec.base, "tasks": [t.as_json() for t in tasks]}
    path = out / SWEEP_FILE
    if path.is_file():
        if not resume:
            raise ValueError(f"out: {str(out)!r} holds a sweep already; pass --resume "
                             f"(resume=True) to continue it, or choose another folder")
        stored = json.loads(path.read_text())
        old = {t["name"]: t for t in stored.get("tasks", [])}
        new = {t["name"]: t for t in plan["tasks"]}
        changed = sorted(n for n in set(old) | set(new) if old.get(n) != new.get(n))
        if changed:
            raise ValueError(f"out: cannot resume {str(out)!r}: the sweep file's tasks differ "
                             f"from those it holds for {changed}; choose another folder")
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(path, json_compatible(plan))
    for t in tasks:
        (out / t.name).mkdir(exist_ok=True)
        write_json_atomic(out / t.name / TASK_FILE, t.as_json())


@contextlib.contextmanager
def _executor(workers, scheduler, client):
    if client is not None:
        yield _DaskExecutor(client)
    elif scheduler is not None:
        try:
            from distributed import Client
        except ImportError as exc:
            raise ValueError("sweep: --scheduler needs Dask distributed: pip install -e "
                             "'.[distributed]'") from exc
        c = Client(scheduler)
        try:
            yield _DaskExecutor(c)
        finally:
            c.close()
    elif workers == 0:
        executor = _InProcessExecutor()
        try:
            yield executor
        finally:
            executor.close()
    else:
        with local_cluster(workers if workers is not None else default_workers()) as c:
            yield _DaskExecutor(c)


class _InProcessExecutor:
    """Tasks one after another in a thread of this process (so that progress is watched)."""

    def __init__(self):
        self._pool = concurrent.futures.ThreadPoolExecutor(max_workers=1)

    def submit(self, task: SweepTask, folder: str, base: str):
        return self._pool.submit(run_task, task, folder, base)

    def close(self):
        self._pool.shutdown(wait=True)

    def wait(self, futures, timeout):
        done, _ = concurrent.futures.wait(futures, timeout=timeout,
                                          return_when=concurrent.futures.FIRST_COMPLETED)
        return done


class _DaskExecutor:
    """Tasks on a Dask cluster; ``retries`` covers errors raised outside run_task's own
    recording (e.g. a status file not written on a flaky shared file system)."""

    RETRIES = 1

    def __init__(self, client):
        self.client = client

    def submit(self, task: SweepTask, folder: str, base: str):
        # pure=False: a rerun of the same task in a resumed sweep is a new computation
        return self.client.submit(run_task, task, folder, base, pure=False,
                                  retries=self.RETRIES, key=f"proprotor-sweep-{task.name}-"
                                                            f"{time.time_ns()}")

    def wait(self, futures, timeout):
        from distributed import wait
        from distributed.client import FIRST_COMPLETED

        try:
            done, _ = wait(list(futures), timeout=timeout, return_when=FIRST_COMPLETED)
        except TimeoutError:
            return set()
        return done


def _drive(executor, todo, out: pathlib.Path, base: str, emit, poll_s, progress_s) -> dict:
    """Submit every task, report their events until all are done; the status per task name.

    Each poll reports the tasks that ended first (their start, if not seen yet, then their
    end) and then the new starts and iteration counts of the others, so that one task's end
    precedes the start of the task that took its worker."""
    futures = {executor.submit(t, str(out / t.name), base): t for t in todo}
    watches = {t.name: _Watch(t.name, out / t.name, emit) for t in todo}
    statuses = {}
    while futures:
        done = executor.wait(futures, timeout=poll_s)
        for future in done:
            t = futures.pop(future)
            watches[t.name].report_starts()
            status = statuses[t.name] = _status_of(future, out / t.name)
            if status.get("status") == "finished":
                emit(t.name, "finished", f"finished: {status['iterations']} iterations, "
                                         f"{'converged' if status['success'] else 'NOT converged'}, "
                                         f"objective {status['objective']:.8g}, "
                                         f"{status['wall_time_s']:.1f} s")
            else:
                emit(t.name, "failed", f"failed: {status.get('error')}")
        for t in futures.values():
            watches[t.name].report_starts()
            watches[t.name].report_iteration(progress_s)
    return statuses


class _Watch:
    """The progress lines of one task, read from its files (attempts.jsonl: a start of the
    task, history.jsonl: its iterations)."""

    def __init__(self, name: str, folder: pathlib.Path, emit):
        self.name, self.folder, self.emit = name, folder, emit
        self.seen = len(read_attempts(folder))  # earlier runs' attempts are not news
        self.last_line = 0.0
        self.last_iteration = -1

    def report_starts(self):
        attempts = read_attempts(self.folder)
        for a in attempts[self.seen:]:
            where = a.get("worker") or f"{a.get('host')}:{a.get('pid')}"
            more = (f", resuming from {a['history_records']} history records"
                    if a.get("history_records") else "")
            self.emit(self.name, "started", f"started (attempt {a['attempt']}, {where}{more})")
            self.last_line = time.perf_counter()
        self.seen = len(attempts)

    def report_iteration(self, every_s: float):
        iteration = history_length(self.folder) - 1  # record 0 is the start point
        if (iteration >= 0 and iteration != self.last_iteration
                and time.perf_counter() - self.last_line >= every_s):
            self.emit(self.name, "iteration", f"iteration {iteration}")
            self.last_iteration, self.last_line = iteration, time.perf_counter()


def _status_of(future, folder: pathlib.Path) -> dict:
    """The task's status: its return value, or, where the engine raised (KilledWorker after
    repeated worker deaths, a task that could not be sent), a failure recorded here."""
    try:
        return future.result()
    except Exception as exc:  # noqa: BLE001 - whatever the engine raised, the task failed
        recorded = read_status(folder)
        if recorded is not None and recorded.get("status") == "finished":
            return recorded
        status = {"task": folder.name, "status": "failed", "error": f"{type(exc).__name__}: {exc}",
                  "wall_time_s": 0.0}
        write_json_atomic(folder / STATUS_FILE, status)
        return status
