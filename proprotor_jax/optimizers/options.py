"""The optimizers as typed, validated option objects: :class:`SLSQP` and :class:`AugmentedLagrangian`.

Pass one to :func:`proprotor_jax.optimize` (``pj.optimize(problem, pj.SLSQP(maxiter=50))``).
Both are frozen ``eqx.Module``s with keyword-only fields; a bad value raises ValueError naming
the field when the object is built, before any model runs. :func:`solver_from_method` is the keyword form
(``method="slsqp"`` plus options), which rejects an option the method does not take.
"""

from __future__ import annotations

import math

import equinox as eqx
import numpy as np


def _check_count(value, name: str, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")


def _check_tolerance(value, name: str) -> None:
    if (isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating))
            or not (math.isfinite(value) and value > 0)):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")


class AbstractOptimizer(eqx.Module):
    """What every optimizer object carries: its iteration limit and the KKT tolerances that
    define convergence (the scaled problem's stationarity and feasibility, kkt.kkt_measures)."""

    maxiter: eqx.AbstractVar[int]
    stationarity_tol: eqx.AbstractVar[float]
    feasibility_tol: eqx.AbstractVar[float]


class SLSQP(AbstractOptimizer):
    """scipy's SLSQP with exact gradients, fresh restarts and a KKT stop.

    The run stops at the first accepted iterate (or line-search trial point) that meets both
    KKT tolerances and whose tied PCHIP control points, if any, pass the one-sided check
    (:func:`~proprotor_jax.optimizers.ties.one_sided_tie_check`).

    Fields:
        maxiter: iterations per scipy pass (scipy's ``maxiter``), >= 1.
        ftol: scipy's own stopping test on the objective change, > 0.
        stationarity_tol: KKT stationarity (inf-norm of the Lagrangian gradient, scaled
            variables) at which the run has converged, > 0.
        feasibility_tol: largest constraint or bound violation counted as feasible, > 0.
        restarts: fresh restarts (identity quasi-Newton Hessian, from the last accepted
            iterate) allowed in all, >= 0, shared by the three stall rules below and by an
            exit of scipy short of the KKT tolerances without tied control points.
        tie_stall_iterations: accepted iterates in a row with a run of tied control points off
            the bounds (a plateau: a kink of PCHIP, where the curvature rows let the plateau
            move only as a whole) after which SLSQP restarts from the run bent apart
            (:func:`~proprotor_jax.optimizers.ties.bend_tied_runs`), >= 1.
        stall_window: accepted iterates over which an objective change of at most
            1e-9 (1 + |f|) while stationarity (above its tolerance) does not halve counts as
            a stall (:func:`~proprotor_jax.optimizers.slsqp.no_progress_over`); the restart
            starts with control points just below a plateau on a bound moved onto it
            (:func:`~proprotor_jax.optimizers.ties.snap_to_bound_plateaus`), >= 2.
        stall_evaluations: None (off) or an integer >= 1: restart after an accepted step that
            cost that many model evaluations or more. Off by default because the first steps
            after a fresh start backtrack by design, so a low threshold restarts repeatedly.
        tie_restarts: restarts from tied control points pulled apart
            (:func:`~proprotor_jax.optimizers.ties.separate_ties`) after a pass ends at a tie
            that the one-sided check does not settle, each kept only if it ends converged,
            feasible and lower, >= 0.
    """

    maxiter: int = eqx.field(static=True, default=300, kw_only=True)
    ftol: float = eqx.field(static=True, default=1e-12, kw_only=True)
    stationarity_tol: float = eqx.field(static=True, default=1e-6, kw_only=True)
    feasibility_tol: float = eqx.field(static=True, default=1e-8, kw_only=True)
    restarts: int = eqx.field(static=True, default=3, kw_only=True)
    tie_stall_iterations: int = eqx.field(static=True, default=3, kw_only=True)
    stall_window: int = eqx.field(static=True, default=8, kw_only=True)
    stall_evaluations: int | None = eqx.field(static=True, default=None, kw_only=True)
    tie_restarts: int = eqx.field(static=True, default=3, kw_only=True)

    def __check_init__(self):
        _check_count(self.maxiter, "maxiter", 1)
        for name in ("ftol", "stationarity_tol", "feasibility_tol"):
            _check_tolerance(getattr(self, name), name)
        _check_count(self.restarts, "restarts", 0)
        _check_count(self.tie_stall_iterations, "tie_stall_iterations", 1)
        _check_count(self.stall_window, "stall_window", 2)
        if self.stall_evaluations is not None:
            _check_count(self.stall_evaluations, "stall_evaluations", 1)
        _check_count(self.tie_restarts, "tie_restarts", 0)


class AugmentedLagrangian(AbstractOptimizer):
    """Augmented Lagrangian with a projected L-BFGS inner solver (optimizers/auglag.py).

    Fields:
        maxiter: outer iterations (multiplier and penalty updates), >= 1.
        max_inner: projected L-BFGS steps per outer iteration, >= 1.
        stationarity_tol, feasibility_tol: the KKT tolerances of convergence, > 0 (as SLSQP).
        rho0: initial penalty parameter, > 0; it grows by 10 (at most to 1e10) after an
            outer iteration that did not reduce the violation by a factor of 4.
    """

    maxiter: int = eqx.field(static=True, default=40, kw_only=True)
    max_inner: int = eqx.field(static=True, default=300, kw_only=True)
    stationarity_tol: float = eqx.field(static=True, default=1e-6, kw_only=True)
    feasibility_tol: float = eqx.field(static=True, default=1e-8, kw_only=True)
    rho0: float = eqx.field(static=True, default=10.0, kw_only=True)

    def __check_init__(self):
        _check_count(self.maxiter, "maxiter", 1)
        _check_count(self.max_inner, "max_inner", 1)
        for name in ("stationarity_tol", "feasibility_tol", "rho0"):
            _check_tolerance(getattr(self, name), name)


#: the keyword options of each ``method`` (anything else is an error, not silently ignored)
SLSQP_OPTIONS = ("maxiter", "ftol", "stationarity_tol", "feasibility_tol", "restarts",
                 "tie_stall_iterations", "stall_window", "stall_evaluations", "tie_restarts")
#: auglag's ``max_outer`` is an older name of its ``maxiter`` (the outer iterations)
AUGLAG_OPTIONS = ("maxiter", "max_outer", "max_inner", "stationarity_tol", "feasibility_tol", "rho0")

METHODS = {"slsqp": (SLSQP, SLSQP_OPTIONS), "auglag": (AugmentedLagrangian, AUGLAG_OPTIONS)}


def solver_from_method(method: str, **options) -> AbstractOptimizer:
    """The optimizer object of ``method`` ("slsqp" or "auglag") with keyword ``options``.

    Raises:
        ValueError: naming ``method`` when it is neither; naming each option the method does
            not take (its list is SLSQP_OPTIONS or AUGLAG_OPTIONS); naming a field whose value
            is invalid; when auglag gets both ``maxiter`` and ``max_outer``.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {list(METHODS)}, got {method!r}")
    cls, allowed = METHODS[method]
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ValueError(f"options: {unknown} are not options of method {method!r} (it takes {list(allowed)})")
    opts = dict(options)
    if "max_outer" in opts:
        if "maxiter" in opts and opts["maxiter"] != opts["max_outer"]:
            raise ValueError("options: give auglag's outer-iteration limit as maxiter or max_outer, not both")
        opts["maxiter"] = opts.pop("max_outer")
    return cls(**opts)


__all__ = [
    "AUGLAG_OPTIONS",
    "SLSQP",
    "SLSQP_OPTIONS",
    "AbstractOptimizer",
    "AugmentedLagrangian",
    "solver_from_method",
]
