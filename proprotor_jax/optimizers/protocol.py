"""What the optimizers need from a problem: the :class:`OptimizationProblem` protocol.

:class:`proprotor_jax.DesignProblem` satisfies it; so can any class with these members (no
inheritance needed), for example an analytic test problem.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class OptimizationProblem(Protocol):
    """A box-bounded, constrained minimization in scaled variables with exact gradients::

        minimize f(x)  subject to  g_i(x) = 0 ("eq"), g_i(x) <= 0 ("ineq"),  lower <= x <= upper

    Attributes:
        constraint_names: the m constraint names, in the order of g.
        constraint_kinds: the m kinds, each "eq" or "ineq".
        num_evaluations: model evaluations so far (a cache hit is not one); the drivers report
            the difference over their run.
        num_gradient_evaluations: those of them with gradients.
    """

    constraint_names: Sequence[str]
    constraint_kinds: Sequence[str]
    num_evaluations: int
    num_gradient_evaluations: int

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), each (n,): the box of x."""
        ...

    def initial_point(self) -> np.ndarray:
        """(n,) default start point, inside the box."""
        ...

    def check_x(self, x) -> np.ndarray:
        """x as a float64 (n,) array; ValueError naming ``x`` when it is not numeric, has
        another shape or is not finite."""
        ...

    def objective_and_constraints(self, x, gradients: bool = True):
        """(f, g, df, dg): f scalar, g (m,), df (n,), dg (m, n); df and dg None when
        ``gradients`` is False. Called repeatedly at the same x: cache the last point."""
        ...

    def progress_report(self, x) -> Mapping[str, float | None]:
        """Quantities at x that each history record stores and each progress line prints
        beside the objective (e.g. rpm, efficiency, thrust); numbers or None."""
        ...

    def control_point_groups(self) -> Sequence[Sequence[int]]:
        """Index groups of x that are the control points of one PCHIP curve, scaled to [0, 1]
        (their ties are kinks of the spline: the tie check and restarts act on them); empty
        for a problem without spline control points."""
        ...

    def control_point_bends(self) -> Sequence[float]:
        """Per control-point group, +1 or -1: the way a plateau of tied points is bent apart
        (the way its curvature constraint allows)."""
        ...

    def one_sided_gradients(self, x, index: int, sign: float, eps: float = 1e-8):
        """(df (n,), dg (m, n)) on the smooth piece that a move of ``x[index]`` by ``sign`` eps
        enters. Called only for control points of ``control_point_groups`` tied on a bound."""
        ...


#: the members of OptimizationProblem, for the error message that names the missing ones
MEMBERS = ("constraint_names", "constraint_kinds", "num_evaluations", "num_gradient_evaluations",
           "bounds", "initial_point", "check_x", "objective_and_constraints", "progress_report",
           "control_point_groups", "control_point_bends", "one_sided_gradients")


def check_problem(prob) -> None:
    """ValueError naming ``prob`` and each member of :class:`OptimizationProblem` it lacks."""
    if not isinstance(prob, OptimizationProblem):
        missing = [m for m in MEMBERS if not hasattr(prob, m)]
        raise ValueError(f"prob: a {type(prob).__name__} is not an OptimizationProblem; "  # noqa: TRY004
                         f"it lacks {missing}")


__all__ = ["OptimizationProblem", "check_problem"]
