"""Pieces shared by the optimizers: KKT bookkeeping, history records and progress lines."""

from __future__ import annotations

import sys
import time

import numpy as np

from .kkt import kkt_measures


def checked_design_vector(x, num_variables: int) -> np.ndarray:
    """x as float64 (num_variables,); ValueError naming ``x`` when it is not numeric, has
    another shape or is not finite (the problems' ``check_x``)."""
    try:
        x = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError("x must be a numeric vector") from exc
    if x.shape != (num_variables,):
        raise ValueError(f"x must have shape ({num_variables},), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"x must be finite, got {x}")
    return x


def kkt_at(prob, x, active_tol=1e-6):
    """KKT measures of ``prob`` at x (see kkt.kkt_measures) plus the active constraint names."""
    f, g, df, dg = prob.objective_and_constraints(x, gradients=True)
    lower, upper = prob.bounds
    k = kkt_measures(x, df, g, dg, prob.constraint_kinds, lower, upper, active_tol=active_tol)
    k["active_constraints"] = [n for n, a in zip(prob.constraint_names, k.pop("active_constraint_mask")) if a]
    return f, g, k


def make_record(prob, iteration, x, t_start, extra=None, evaluation_offset=0):
    """One history record at x. Evaluation counts are those of the whole run: this process's
    (``prob.num_evaluations``) plus ``evaluation_offset`` (see :func:`evaluations_before`)."""
    f, g, k = kkt_at(prob, x)
    record = {
        "iteration": int(iteration),
        "x": np.asarray(x).tolist(),
        "objective": float(f),
        "constraints": dict(zip(prob.constraint_names, np.asarray(g).tolist())),
        "stationarity": k["stationarity"],
        "feasibility": k["feasibility"],
        "complementarity": k["complementarity"],
        "function_evaluations": int(prob.num_evaluations) + int(evaluation_offset),
        "gradient_evaluations": int(prob.num_gradient_evaluations) + int(evaluation_offset),
        "cumulative_counts": True,
        "wall_time_s": time.perf_counter() - t_start,
    }
    record.update(prob.progress_report(x))
    if extra:
        record.update(extra)
    return record


def evaluations_before(records) -> int:
    """Model evaluations (each with its gradient) spent by the processes that wrote
    ``records``: the last record's count when records are cumulative; for older histories,
    whose counts restart with each resumed process, the sum of each segment's last count."""
    if not records:
        return 0
    if records[-1].get("cumulative_counts"):
        return int(records[-1]["function_evaluations"])
    total, prev = 0, 0
    for r in records:
        n = int(r["function_evaluations"])
        if r.get("cumulative_counts"):
            total, prev = n, 0  # a cumulative record carries everything before it
            continue
        if n < prev:  # a resumed process: its counter restarted
            total += prev
        prev = n
    return total + prev


def max_violation(kinds, g) -> float:
    """Largest constraint violation: max of |g| over the "eq" rows and of max(g, 0) over the
    "ineq" rows (0 without constraints)."""
    g = np.asarray(g)
    kinds = np.asarray(kinds)
    return float(max(np.max(np.abs(g[kinds == "eq"]), initial=0.0),
                     np.max(np.maximum(g[kinds == "ineq"], 0.0), initial=0.0)))


class Recorder:
    """History records and progress lines of one run of ``prob``.

    ``t0``: the run's start on ``time.perf_counter()`` (earlier processes' wall time already
    subtracted); ``evaluation_offset``: added to ``prob.num_evaluations`` so that counts are
    those of the whole run (:func:`make_record`). With ``progress`` each shown record prints
    one line on stderr: iteration, objective, max violation, stationarity and the problem's
    progress report (a header line before the first).
    """

    def __init__(self, prob, t0: float, evaluation_offset: int, label: str, progress: bool):
        self.prob, self.t0, self.offset = prob, t0, int(evaluation_offset)
        self.label, self.progress = label, progress
        self.report_keys = None  # known from the first record; the header waits for it
        self._header_printed = False

    def record(self, x, iteration: int = -1, extra=None) -> dict:
        rec = make_record(self.prob, iteration, x, self.t0, extra=extra, evaluation_offset=self.offset)
        if self.report_keys is None:
            self.report_keys = tuple(k for k in rec if k not in _BASE_KEYS and k not in (extra or {}))
        return rec

    def evaluations(self) -> tuple[int, int]:
        """(model evaluations, gradient evaluations) of the whole run so far."""
        return (int(self.prob.num_evaluations) + self.offset,
                int(self.prob.num_gradient_evaluations) + self.offset)

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def show(self, record) -> None:
        if not self.progress:
            return
        keys = self.report_keys or ()
        if not self._header_printed:
            self._header_printed = True
            print(f"[{self.label}] {'iter':>5} {'objective':>14} {'max viol':>10} {'KKT stat':>10}"
                  + "".join(f" {k:>10}" for k in keys), file=sys.stderr, flush=True)
        values = "".join(" " + (f"{'-':>10}" if record.get(k) is None else f"{record[k]:10.6g}") for k in keys)
        print(f"[{self.label}] {record['iteration']:5d} {record['objective']:14.10f} "
              f"{record['feasibility']:10.2e} {record['stationarity']:10.2e}{values}",
              file=sys.stderr, flush=True)


#: the keys make_record writes before the problem's progress report
_BASE_KEYS = ("iteration", "x", "objective", "constraints", "stationarity", "feasibility",
              "complementarity", "function_evaluations", "gradient_evaluations", "cumulative_counts",
              "wall_time_s")
