"""Optimizers for a :class:`proprotor_jax.DesignProblem`: SLSQP and an augmented Lagrangian."""

from __future__ import annotations

import pathlib

from .auglag import run_auglag
from .history import HistoryWriter, read_history
from .kkt import kkt_measures
from .result import OptimizationResult
from .slsqp import run_slsqp


def optimize(prob, method: str = "slsqp", x0=None, history_path=None, resume: bool = False,
             progress: bool = True, **options) -> OptimizationResult:
    """Optimize ``prob`` with exact gradients.

    Args:
        prob: a DesignProblem.
        method: "slsqp" (scipy SLSQP) or "auglag" (augmented Lagrangian, optax inner solver).
        x0: starting point (scaled); default ``prob.initial_point()``.
        history_path: JSON-lines file written one record per iteration (None: kept in memory).
        resume: continue from the last record of ``history_path`` (same result as an
            uninterrupted run, to the optimizer's tolerance).
        progress: print one line per iteration on stderr.
        options: passed to the optimizer (maxiter, stationarity_tol, feasibility_tol, ...).
    Returns:
        OptimizationResult (x, success, kkt, iterations, evaluation counts, wall time, history).
    """
    if method not in ("slsqp", "auglag"):
        raise ValueError(f"method must be 'slsqp' or 'auglag', got {method!r}")
    writer = HistoryWriter(history_path, resume=resume)
    x_start = prob.initial_point() if x0 is None else prob._check_x(x0)
    last = writer.records[-1] if (resume and writer.records) else None
    if last is not None:
        x_start = prob._check_x(last["x"])
    t_offset = float(last["wall_time_s"]) if last else 0.0
    if method == "slsqp":
        opts = {k: options[k] for k in ("maxiter", "ftol", "stationarity_tol", "feasibility_tol") if k in options}
        return run_slsqp(prob, x_start, history=writer, progress=progress,
                         iteration_offset=int(last["iteration"]) if last else 0, t_offset=t_offset, **opts)
    opts = {k: options[k] for k in ("max_outer", "max_inner", "stationarity_tol", "feasibility_tol", "rho0")
            if k in options}
    state = {"lam": last["lam"], "rho": last["rho"], "outer": last["outer"]} if last and "lam" in last else None
    if state is not None:
        # the record stores the multipliers used for that outer iteration; redo the update
        state = dict(state, outer=state["outer"] - 1)
    return run_auglag(prob, x_start, history=writer, progress=progress, state=state, t_offset=t_offset, **opts)


__all__ = ["optimize", "OptimizationResult", "HistoryWriter", "read_history", "kkt_measures"]
