"""The result record every optimizer returns."""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class OptimizationResult:
    """Outcome of :func:`proprotor_jax.optimize`.

    Fields: x (final scaled design vector), success (the optimizer's own success AND the KKT
    measures below tolerance), message, kkt (stationarity, feasibility, complementarity,
    multipliers), iterations, function_evaluations, gradient_evaluations, wall_time_s,
    history (list of per-iteration records), method, active_constraints (names).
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
    optimizer_success: bool = True
