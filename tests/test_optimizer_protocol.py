"""OptimizationProblem: what the optimizers ask of a problem. DesignProblem satisfies it, with
signatures that accept the protocol's calls; a problem lacking a member is refused by name."""

import inspect

import numpy as np
import pytest
from test_auglag_analytic import QuadraticProblem

import proprotor_jax as pj
from proprotor_jax.optimizers.protocol import MEMBERS, OptimizationProblem


def _methods():
    return [n for n in MEMBERS if callable(getattr(OptimizationProblem, n, None))]


def test_members_list_is_the_protocol():
    """MEMBERS (used for the error message) names every member of the protocol: a class with
    exactly those attributes satisfies it, and one without any single member does not."""
    def make(names):
        return type("P", (), {n: (lambda self, *a, **k: None) for n in names})()

    assert isinstance(make(MEMBERS), OptimizationProblem)
    for name in MEMBERS:
        assert not isinstance(make([m for m in MEMBERS if m != name]), OptimizationProblem), name


def test_design_problem_satisfies_the_protocol(case1_problem):
    prob = case1_problem
    assert isinstance(prob, OptimizationProblem)
    for name in _methods():
        wanted = inspect.signature(getattr(OptimizationProblem, name))
        have = inspect.signature(getattr(type(prob), name))
        assert list(wanted.parameters) == list(have.parameters), name
    lower, upper = prob.bounds
    assert lower.shape == upper.shape == prob.initial_point().shape
    assert len(prob.constraint_names) == len(prob.constraint_kinds)
    assert set(prob.constraint_kinds) <= {"eq", "ineq"}
    report = prob.progress_report(prob.initial_point())
    assert list(report) == ["rpm", "efficiency", "thrust", "oaspl"]
    assert report["rpm"] == pytest.approx(7000.0)
    with pytest.raises(ValueError, match="x must have shape"):
        prob.check_x(np.zeros(3))
    with pytest.raises(ValueError, match="x must be finite"):
        prob.check_x(np.full(13, np.nan))


def test_analytic_test_problems_satisfy_it():
    from test_slsqp_history import RosenbrockOnACircle
    from test_slsqp_restart import SymmetricPlateau

    for cls in (QuadraticProblem, RosenbrockOnACircle, SymmetricPlateau):
        assert isinstance(cls(), OptimizationProblem), cls


def test_a_problem_lacking_members_is_refused_by_name():
    members = {k: v for c in reversed(QuadraticProblem.__mro__) for k, v in vars(c).items()}
    del_check = type("NoCheck", (), {k: v for k, v in members.items() if k != "check_x"})
    with pytest.raises(ValueError, match=r"prob: a NoCheck is not an OptimizationProblem; it lacks \['check_x'\]"):
        pj.optimize(del_check(), progress=False)
    bare = type("Bare", (), {"bounds": (np.zeros(2), np.ones(2))})
    with pytest.raises(ValueError, match="objective_and_constraints"):
        pj.optimize(bare(), method="auglag", progress=False)
