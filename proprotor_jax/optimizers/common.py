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


def make_record(prob, iteration, x, t_start, extra=None):
    f, g, k = kkt_at(prob, x)
    record = {
        "iteration": int(iteration),
        "x": np.asarray(x).tolist(),
        "objective": float(f),
        "constraints": dict(zip(prob.constraint_names, np.asarray(g).tolist())),
        "stationarity": k["stationarity"],
        "feasibility": k["feasibility"],
        "complementarity": k["complementarity"],
        "function_evaluations": int(prob.num_evaluations),
        "gradient_evaluations": int(prob.num_gradient_evaluations),
        "wall_time_s": time.perf_counter() - t_start,
    }
    values = prob.evaluate(x)
    record.update(rpm=values["rpm"], efficiency=values["efficiency"], thrust=values["thrust"],
                  oaspl=values["oaspl"])
    if extra:
        record.update(extra)
    return record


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
