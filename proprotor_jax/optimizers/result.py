"""The result record every optimizer returns, and its result code."""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np

#: How a run ended (:attr:`OptimizationResult.result`):
#: "converged": both KKT tolerances met, and every tie of control points on a bound passes the
#: one-sided check (``success`` is True exactly then);
#: "tie_check_failed": the KKT tolerances are met at a tie on a bound that fails the check;
#: "max_iterations": the optimizer used its iteration limit without converging;
#: "infeasible": it stopped for another reason at a point violating the feasibility tolerance;
#: "stalled": it stopped for another reason at a feasible point short of the stationarity
#: tolerance (SLSQP's objective-change test or line search, restarts used up).
ResultCode = Literal["converged", "tie_check_failed", "max_iterations", "infeasible", "stalled"]
RESULT_CODES = ("converged", "tie_check_failed", "max_iterations", "infeasible", "stalled")


def result_code(*, optimizer_ok: bool, stationary: bool, feasible: bool, tie_check_passed: bool,
                iteration_limit: bool) -> ResultCode:
    """The code of a run's end (RESULT_CODES), from: the optimizer's own success, whether the
    final point meets the stationarity and feasibility tolerances, whether its ties on bounds
    pass the one-sided check (True when there are none) and whether the last pass ended at its
    iteration limit."""
    if stationary and feasible:
        if not tie_check_passed:
            return "tie_check_failed"
        if optimizer_ok:
            return "converged"
    if iteration_limit:
        return "max_iterations"
    return "stalled" if feasible else "infeasible"


@dataclasses.dataclass
class OptimizationResult:
    """Outcome of :func:`proprotor_jax.optimize`.

    Fields: x (final scaled design vector), success (the optimizer's own success AND the KKT
    measures below tolerance AND any tie on a bound passing the one-sided check), result (the
    result code, ResultCode: "converged" exactly when success), message, kkt (stationarity,
    feasibility, complementarity, multipliers, bound_multipliers, active_bounds, tie_check),
    iterations (SLSQP: accepted iterates; augmented Lagrangian: outer iterations; counted over
    a resumed history), function_evaluations, gradient_evaluations (model evaluations,
    cumulative over a resumed history), wall_time_s, history (list of per-iteration
    records), method ("slsqp" or "auglag"), active_constraints (names), optimizer_success
    (the optimizer's own verdict), restarts (SLSQP: {"iteration", "reason"} per fresh start).
    """

    x: np.ndarray
    success: bool
    message: str
    kkt: dict
    iterations: int
    function_evaluations: int
    gradient_evaluations: int
    wall_time_s: float
    history: list
    method: str
    active_constraints: list
    result: ResultCode
    optimizer_success: bool = True
    restarts: list = dataclasses.field(default_factory=list)
