"""Optimizers for an :class:`~proprotor_jax.optimizers.protocol.OptimizationProblem` such as
:class:`proprotor_jax.DesignProblem`: SLSQP and an augmented Lagrangian."""

from __future__ import annotations

from .auglag import run_auglag
from .history import HistoryWriter, InnerCheckpoint, read_history
from .kkt import kkt_measures
from .options import (
    AUGLAG_OPTIONS,
    SLSQP,
    SLSQP_OPTIONS,
    AbstractOptimizer,
    AugmentedLagrangian,
    solver_from_method,
)
from .protocol import OptimizationProblem, check_problem
from .result import RESULT_CODES, OptimizationResult
from .resume import auglag_start, slsqp_start
from .slsqp import run_slsqp


def optimize(prob, solver: AbstractOptimizer | str | None = None, *, method: str | None = None,
             x0=None, history_path=None, resume: bool = False, progress: bool = True,
             **options) -> OptimizationResult:
    """Optimize ``prob`` with exact gradients.

    Args:
        prob: an :class:`OptimizationProblem` (a DesignProblem, or any class with its members).
        solver: an optimizer object, :class:`SLSQP` or :class:`AugmentedLagrangian` (their
            fields are the options; default ``SLSQP()``), or a method name (below).
        method: "slsqp" or "auglag" with the options as keywords: the keyword form of
            ``solver`` (``pj.optimize(prob, method="slsqp", maxiter=50)`` is
            ``pj.optimize(prob, pj.SLSQP(maxiter=50))``).
        x0: scaled start point; default ``prob.initial_point()``.
        history_path: JSON-lines file written one record per iteration (None: kept in memory).
            SLSQP: iteration 0 is the start point, then each iterate its line search accepted
            (scipy's callback sees line-search trial points, which are not recorded unless
            the run stops at one on the KKT test: that record carries ``line_search_trial``).
        resume: continue from the last record of ``history_path`` (same result as an
            uninterrupted run, to the optimizer's tolerance). SLSQP: when an earlier record
            already met the KKT tolerances (the run was stopped in its tie restart), the
            best such record is the incumbent and is kept unless the resumed pass beats it
            (:mod:`proprotor_jax.optimizers.resume`).
        progress: print one line per iteration on stderr.
        options: with a method name only: the fields of its optimizer object (SLSQP_OPTIONS,
            AUGLAG_OPTIONS; auglag also takes ``max_outer`` for ``maxiter``).
    Returns:
        OptimizationResult: x, success, result (the result code: "converged",
        "tie_check_failed", "max_iterations", "infeasible", "stalled"), message, kkt,
        iterations, evaluation counts, wall time, history.
    Raises:
        ValueError: naming ``prob`` and its missing members when it is not an
            OptimizationProblem; naming ``solver`` or ``method`` when neither is valid or both
            are given; naming an unknown option, or a field with a bad value; naming
            ``options`` given beside an optimizer object; from ``prob.check_x`` for a bad x0.
    """
    check_problem(prob)
    solver = _solver(solver, method, options)
    writer = HistoryWriter(history_path, resume=resume)
    records = writer.records if resume else []
    if isinstance(solver, SLSQP):
        start = slsqp_start(prob, records, x0, solver.stationarity_tol, solver.feasibility_tol)
        return run_slsqp(prob, solver, start, history=writer, progress=progress)
    start, checkpoint = auglag_start(prob, records, x0, history_path, resume)
    return run_auglag(prob, solver, start, history=writer, progress=progress, checkpoint=checkpoint)


def _solver(solver, method, options) -> AbstractOptimizer:
    """The optimizer object that optimize's ``solver``, ``method`` and ``options`` describe."""
    if solver is not None and method is not None:
        raise ValueError(f"give the optimizer as solver or as method, not both (solver={solver!r}, "
                         f"method={method!r})")
    if method is None and (solver is None or isinstance(solver, str)):
        method, solver = solver or "slsqp", None
    if solver is None:
        return solver_from_method(method, **options)
    if not isinstance(solver, AbstractOptimizer):
        raise ValueError(f"solver must be an SLSQP or AugmentedLagrangian object or a method name, "  # noqa: TRY004
                         f"got {solver!r}")
    if options:
        raise ValueError(f"options: {sorted(options)} given beside the optimizer object {solver!r}; "
                         "set them as its fields")
    return solver


__all__ = [
    "AUGLAG_OPTIONS",
    "RESULT_CODES",
    "SLSQP",
    "SLSQP_OPTIONS",
    "AbstractOptimizer",
    "AugmentedLagrangian",
    "HistoryWriter",
    "InnerCheckpoint",
    "OptimizationProblem",
    "OptimizationResult",
    "kkt_measures",
    "optimize",
    "read_history",
]
