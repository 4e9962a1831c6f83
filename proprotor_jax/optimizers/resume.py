"""Where a run starts: fresh, or continuing the history of an earlier, interrupted run.

All reading of an earlier run's history for ``pj.optimize(..., resume=True)`` is here: the
start point and the counts a resumed run continues (:func:`start_of`), the KKT point an
interrupted SLSQP run had already reached (:func:`best_kkt_record`), and the augmented
Lagrangian's multipliers, penalty and inner checkpoint (:func:`auglag_start`).
"""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np

from .common import evaluations_before
from .history import InnerCheckpoint


@dataclasses.dataclass(frozen=True)
class Start:
    """The start of a run.

    Fields: x (scaled start point), iteration (the last record's iteration number; 0 for a
    fresh run), wall_time_s and evaluations (the earlier processes' wall time [s] and model
    evaluations, which the run's counts continue), last_x (the last recorded point, not
    recorded again; None for a fresh run), incumbent (SLSQP: a record that already met the
    KKT tolerances, :func:`best_kkt_record`), auglag_state (the augmented Lagrangian's
    {"lam", "rho", "outer"[, "prev_violation"]} to continue from).
    """

    x: np.ndarray
    iteration: int = 0
    wall_time_s: float = 0.0
    evaluations: int = 0
    last_x: np.ndarray | None = None
    incumbent: dict | None = None
    auglag_state: dict | None = None


def start_of(prob, records, x0=None) -> Start:
    """A fresh start at ``x0`` (default ``prob.initial_point()``), or, when ``records`` (the
    earlier run's history) is not empty, the continuation of its last record."""
    x = prob.initial_point() if x0 is None else prob.check_x(x0)
    if not records:
        return Start(x=x)
    last = records[-1]
    return Start(x=prob.check_x(last["x"]), iteration=int(last["iteration"]),
                 wall_time_s=float(last["wall_time_s"]), evaluations=evaluations_before(records),
                 last_x=np.asarray(last["x"], float))


def slsqp_start(prob, records, x0, stationarity_tol: float, feasibility_tol: float) -> Start:
    """:func:`start_of`, with the incumbent of a resumed SLSQP run: the best earlier record that
    met the KKT tolerances (an interrupted run stopped during its tie restart). The last
    record is left out: a run stopped right at its KKT point resumes there and still does its
    own tie restart."""
    start = start_of(prob, records, x0)
    if not records:
        return start
    incumbent = best_kkt_record(records[:-1], stationarity_tol, feasibility_tol)
    return dataclasses.replace(start, incumbent=incumbent)


def best_kkt_record(records, stationarity_tol: float, feasibility_tol: float):
    """The record of lowest objective among those meeting both KKT tolerances, or None.

    Objectives within 1e-10 of the lowest count as equal; of those, the one with the
    smallest stationarity wins (consecutive iterates at a converged point differ by round-off).
    """
    ok = [r for r in records if r.get("stationarity", np.inf) <= stationarity_tol
          and r.get("feasibility", np.inf) <= feasibility_tol]
    if not ok:
        return None
    best = min(r["objective"] for r in ok)
    return min((r for r in ok if r["objective"] <= best + 1e-10), key=lambda r: r["stationarity"])


def auglag_start(prob, records, x0, history_path, resume: bool):
    """(Start, checkpoint) of an augmented-Lagrangian run.

    The last record stores the multipliers and penalty used for its outer iteration, so that
    iteration's update is redone. Inside an outer iteration the inner minimization checkpoints
    its latest x beside the history (``<history>.inner.json``, returned as ``checkpoint``;
    None without a history file); a checkpoint at least as new as the last record is where a
    resumed run starts. A fresh run (``resume`` False) deletes a stale checkpoint at once.
    """
    start = start_of(prob, records, x0)
    last = records[-1] if records else None
    if last is not None and "lam" in last:
        start = dataclasses.replace(start, auglag_state={"lam": last["lam"], "rho": last["rho"],
                                                         "outer": last["outer"] - 1})
    if history_path is None:
        return start, None
    checkpoint = InnerCheckpoint(pathlib.Path(history_path).with_suffix(".inner.json"))
    saved = checkpoint.read() if resume else None
    recorded_outer = int(last["outer"]) if last is not None and "outer" in last else 0
    if saved is not None and int(saved["outer"]) >= recorded_outer:
        start = dataclasses.replace(
            start, x=prob.check_x(saved["x"]), wall_time_s=float(saved["wall_time_s"]),
            evaluations=int(saved["function_evaluations"]),
            auglag_state={k: saved[k] for k in ("lam", "rho", "outer", "prev_violation")})
    elif not resume:
        checkpoint.clear()
    return start, checkpoint
