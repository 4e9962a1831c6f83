"""Pieces shared by the optimizers: KKT bookkeeping, history records and progress lines."""

from __future__ import annotations

import sys
import time

import numpy as np

from .kkt import kkt_measures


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
    values = prob.evaluate(x)
    record.update(rpm=values["rpm"], efficiency=values["efficiency"], thrust=values["thrust"],
                  oaspl=values["oaspl"])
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


class Progress:
    """One line per iteration on stderr: iteration, objective, max violation, stationarity."""

    def __init__(self, enabled: bool, label: str):
        self.enabled = enabled
        if enabled:
            print(f"[{label}] {'iter':>5} {'objective':>14} {'max viol':>10} {'KKT stat':>10} "
                  f"{'rpm':>8} {'thrust N':>10}", file=sys.stderr, flush=True)
            self.label = label

    def __call__(self, record):
        if self.enabled:
            print(f"[{self.label}] {record['iteration']:5d} {record['objective']:14.10f} "
                  f"{record['feasibility']:10.2e} {record['stationarity']:10.2e} "
                  f"{record['rpm']:8.1f} {record['thrust']:10.5f}", file=sys.stderr, flush=True)
