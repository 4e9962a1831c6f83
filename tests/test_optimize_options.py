"""The optimizer objects pj.SLSQP and pj.AugmentedLagrangian: validation, the keyword alias
(method= plus options), and each documented option reaching its driver, shown by what it
changes in a short case-1 run (BEMT, a few iterations each)."""

import dataclasses

import numpy as np
import pytest

import proprotor_jax as pj
from proprotor_jax.optimizers import RESULT_CODES
from proprotor_jax.optimizers.options import solver_from_method
from proprotor_jax.optimizers.result import result_code


@pytest.mark.parametrize("cls,field,value", [
    (pj.SLSQP, "maxiter", 0), (pj.SLSQP, "maxiter", 2.5), (pj.SLSQP, "ftol", 0.0),
    (pj.SLSQP, "stationarity_tol", float("nan")), (pj.SLSQP, "feasibility_tol", -1e-8),
    (pj.SLSQP, "restarts", -1), (pj.SLSQP, "tie_stall_iterations", 0), (pj.SLSQP, "stall_window", 1),
    (pj.SLSQP, "stall_evaluations", 0), (pj.SLSQP, "stall_evaluations", True), (pj.SLSQP, "tie_restarts", -1),
    (pj.AugmentedLagrangian, "maxiter", 0), (pj.AugmentedLagrangian, "max_inner", 0),
    (pj.AugmentedLagrangian, "rho0", 0.0), (pj.AugmentedLagrangian, "stationarity_tol", "1e-6"),
])
def test_bad_option_values_name_the_field(cls, field, value):
    with pytest.raises(ValueError, match=field):
        cls(**{field: value})


def test_options_are_frozen_and_the_keyword_form_builds_the_same_object():
    s = pj.SLSQP(maxiter=5, restarts=0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.maxiter = 6
    assert solver_from_method("slsqp", maxiter=5, restarts=0) == s
    assert solver_from_method("auglag", maxiter=3, max_inner=11) == pj.AugmentedLagrangian(maxiter=3, max_inner=11)
    assert solver_from_method("auglag", max_outer=3) == pj.AugmentedLagrangian(maxiter=3)
    with pytest.raises(ValueError, match="not both"):
        solver_from_method("auglag", maxiter=3, max_outer=4)


@pytest.mark.parametrize("method,option", [("slsqp", "max_inner"), ("auglag", "restarts"), ("slsqp", "tolerance")])
def test_unknown_options_are_rejected(case1_problem, method, option):
    with pytest.raises(ValueError, match=option):
        pj.optimize(case1_problem, method=method, progress=False, **{option: 1})


def test_bad_solver_arguments(case1_problem, tmp_path):
    history = tmp_path / "h.jsonl"
    history.write_text("keep\n")
    with pytest.raises(ValueError, match="method"):
        pj.optimize(case1_problem, method="newton", history_path=history, progress=False)
    with pytest.raises(ValueError, match="options"):
        pj.optimize(case1_problem, pj.SLSQP(), maxiter=3, history_path=history, progress=False)
    with pytest.raises(ValueError, match="not both"):
        pj.optimize(case1_problem, pj.SLSQP(), method="slsqp", history_path=history, progress=False)
    with pytest.raises(ValueError, match="solver"):
        pj.optimize(case1_problem, {"maxiter": 3}, history_path=history, progress=False)
    assert history.read_text() == "keep\n"  # rejected before the history is touched


def test_result_codes():
    ok = dict(optimizer_ok=True, stationary=True, feasible=True, tie_check_passed=True, iteration_limit=False)
    assert result_code(**ok) == "converged"
    assert result_code(**dict(ok, tie_check_passed=False)) == "tie_check_failed"
    assert result_code(**dict(ok, optimizer_ok=False, iteration_limit=True)) == "max_iterations"
    assert result_code(**dict(ok, stationary=False, iteration_limit=True)) == "max_iterations"
    assert result_code(**dict(ok, stationary=False)) == "stalled"
    assert result_code(**dict(ok, feasible=False)) == "infeasible"
    assert set(RESULT_CODES) == {"converged", "tie_check_failed", "max_iterations", "infeasible", "stalled"}


def _check_code(res):
    assert res.result in RESULT_CODES
    assert res.success == (res.result == "converged")


# ---- each SLSQP option reaches the driver (case 1, a few iterations) -----------------------

def test_slsqp_maxiter_bounds_the_iterations(case1_problem):
    res = pj.optimize(case1_problem, pj.SLSQP(maxiter=3, restarts=0), progress=False)
    assert res.iterations == 3 and len(res.history) == 4  # the start point is iteration 0
    assert res.result == "max_iterations" and not res.success and "Iteration limit" in res.message
    same = pj.optimize(case1_problem, method="slsqp", maxiter=3, restarts=0, progress=False)
    np.testing.assert_array_equal(same.x, res.x)


@pytest.mark.parametrize("restarts", [0, 2])
def test_restarts_and_stall_evaluations_set_the_restart_count(case1_problem, restarts):
    """stall_evaluations=1: every accepted step after a pass's first costs at least one model
    evaluation, so each pass restarts as long as restarts are left."""
    res = pj.optimize(case1_problem, pj.SLSQP(maxiter=3, restarts=restarts, stall_evaluations=1),
                      progress=False)
    print(res.restarts, res.message)
    assert len(res.restarts) == restarts
    assert all("evaluations" in r["reason"] for r in res.restarts)
    _check_code(res)
    if restarts == 0:
        off = pj.optimize(case1_problem, pj.SLSQP(maxiter=3, restarts=2), progress=False)
        assert off.restarts == []  # stall_evaluations off (None): no restart in those steps


def test_ftol_ends_scipy_early_and_a_short_exit_restarts(case1_problem):
    """From a start without tied control points (the baseline's chord points are all equal;
    a tie has the tie restart instead), scipy's objective-change test at ftol 0.1 ends the
    pass short of the KKT tolerances; with a restart left, SLSQP starts afresh there."""
    x0 = case1_problem.initial_point() + np.linspace(0.0, 0.06, 13)
    loose = pj.optimize(case1_problem, pj.SLSQP(ftol=0.1, restarts=0), x0=x0, progress=False)
    print(loose.message, loose.iterations, loose.kkt["stationarity"], loose.kkt["feasibility"])
    assert loose.optimizer_success and not loose.success and loose.iterations < 10
    assert loose.result == ("stalled" if loose.kkt["feasibility"] <= 1e-8 else "infeasible")
    again = pj.optimize(case1_problem, pj.SLSQP(ftol=0.1, restarts=1), x0=x0, progress=False)
    assert len(again.restarts) == 1 and "short of the KKT tolerances" in again.restarts[0]["reason"]
    assert again.restarts[0]["iteration"] == loose.iterations


def test_kkt_tolerances_define_the_stop(case1_problem):
    res = pj.optimize(case1_problem, pj.SLSQP(stationarity_tol=10.0, feasibility_tol=10.0), progress=False)
    assert res.success and res.result == "converged" and res.iterations <= 1
    assert res.message == f"KKT tolerances met at iteration {res.iterations}"


def test_tie_restarts_zero_leaves_the_tie_that_fails_the_check(case1_problem):
    """Case 1's first pass stops at chord control points 5-6 tied on the lower bound, which the
    one-sided check rejects; without the tie restart that is the result."""
    res = pj.optimize(case1_problem, pj.SLSQP(tie_restarts=0), progress=False)
    check = res.kkt["tie_check"]
    print(res.message, res.iterations, check)
    assert res.result == "tie_check_failed" and not res.success and res.optimizer_success
    assert check["indices"] == [5, 6] and not check["passed"]
    assert res.kkt["stationarity"] <= 1e-6 and res.kkt["feasibility"] <= 1e-8


# ---- the augmented Lagrangian's options ---------------------------------------------------

def test_auglag_maxiter_and_max_inner_bound_its_iterations(case1_problem):
    res = pj.optimize(case1_problem, pj.AugmentedLagrangian(maxiter=2, max_inner=3, rho0=7.0), progress=False)
    assert res.iterations == 2 and [r["outer"] for r in res.history] == [1, 2]
    assert res.result == "max_iterations" and not res.success
    assert [r["inner_iterations"] for r in res.history] == [3, 6]  # max_inner steps per outer
    assert res.history[0]["rho"] == 7.0
    alias = pj.optimize(case1_problem, method="auglag", maxiter=2, max_inner=3, rho0=7.0, progress=False)
    np.testing.assert_array_equal(alias.x, res.x)


def test_auglag_tolerances_define_convergence(case1_problem):
    res = pj.optimize(case1_problem, pj.AugmentedLagrangian(max_inner=2, stationarity_tol=10.0,
                                                            feasibility_tol=10.0), progress=False)
    assert res.iterations == 1 and res.success and res.result == "converged"
