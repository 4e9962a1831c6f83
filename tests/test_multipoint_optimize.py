"""The multi-point problem under the existing optimizer machinery: it satisfies the
OptimizationProblem protocol, SLSQP converges on it to the KKT tolerances, and a run stopped
early and resumed from its history ends at the uninterrupted run's optimum. The committed
study's config (experiments/multipoint/hover_cruise.toml, w = 0.5) without its observers.
Budget: ~1.5 min (one compilation; the runs take seconds).

(A 10-station blade was tried first: SLSQP did not converge on it within 400 iterations; its
coarse hover loads are rougher in the design.)"""

from __future__ import annotations

import dataclasses
import json
import pathlib

import numpy as np
import pytest

import proprotor_jax as pj
from proprotor_jax.optimizers import OptimizationProblem, check_problem

TOLS = dict(stationarity_tol=1e-6, feasibility_tol=1e-8)


STUDY = pathlib.Path(__file__).resolve().parents[1] / "experiments" / "multipoint" / "hover_cruise.toml"


@pytest.fixture(scope="module")
def problem():
    settings = pj.read_multipoint_config(STUDY)
    quiet = tuple(dataclasses.replace(p, observers=None) for p in settings.points)  # no acoustics: faster
    return pj.MultipointProblem(settings.replace(points=quiet))


def test_satisfies_the_protocol(problem):
    assert isinstance(problem, OptimizationProblem)
    check_problem(problem)  # raises if a member is missing
    assert problem.variable_names[:3] == ("hover.rpm", "hover.collective", "cruise.rpm")
    assert problem.constraint_names == ("hover.thrust", "hover.tip_mach", "hover.alpha_max", "cruise.thrust")
    assert problem.constraint_kinds == ("eq", "ineq", "ineq", "eq")
    lower, upper = problem.bounds
    assert np.all((lower <= problem.initial_point()) & (problem.initial_point() <= upper))
    with pytest.raises(ValueError, match="x must have shape"):
        problem.check_x(np.zeros(3))


def test_slsqp_converges_and_a_resumed_run_reaches_the_same_optimum(problem, tmp_path):
    full = pj.optimize(problem, pj.SLSQP(**TOLS), progress=False)
    e = problem.evaluate(full.x)
    print(f"full run: {full.result}, {full.iterations} iterations, stationarity {full.kkt['stationarity']:.1e}, "
          f"FM {e['points']['hover']['figure_of_merit']:.4f}, eta {e['points']['cruise']['efficiency']:.4f}")
    assert full.result == "converged"
    assert full.kkt["stationarity"] <= 1e-6 and full.kkt["feasibility"] <= 1e-8
    assert e["points"]["hover"]["thrust"] == pytest.approx(147.10, rel=1e-7)
    assert e["points"]["cruise"]["thrust"] == pytest.approx(problem.thrust_required["cruise"], rel=1e-7)
    # both terms improve on the baseline blade's (FM 0.685 at 147.1 N, eta 0.796)
    assert e["points"]["hover"]["figure_of_merit"] > 0.75 and e["points"]["cruise"]["efficiency"] > 0.81

    history = tmp_path / "history.jsonl"
    stopped = pj.optimize(problem, pj.SLSQP(maxiter=5, restarts=0, **TOLS), history_path=history, progress=False)
    assert stopped.result != "converged"
    n_stopped = len(history.read_text().splitlines())
    resumed = pj.optimize(problem, pj.SLSQP(**TOLS), history_path=history, resume=True, progress=False)
    records = [json.loads(line) for line in history.read_text().splitlines()]
    print(f"stopped after {n_stopped} records; resumed: {resumed.result}, {len(records)} records, "
          f"f {resumed.history[-1]['objective']:.12f} vs {full.history[-1]['objective']:.12f}")
    assert resumed.result == "converged" and len(records) > n_stopped
    assert records[n_stopped]["iteration"] > records[n_stopped - 1]["iteration"] - 1  # the run continues
    f_full, _, _, _ = problem.objective_and_constraints(full.x, gradients=False)
    f_resumed, _, _, _ = problem.objective_and_constraints(resumed.x, gradients=False)
    assert f_resumed == pytest.approx(f_full, abs=1e-9)
    np.testing.assert_allclose(resumed.x, full.x, atol=1e-4)


def test_a_new_weight_or_target_compiles_nothing(problem):
    """The objective weights, thrust targets, limits, bounds and names are host-side: a problem
    built from settings that differ only in those reuses the compiled programs (traced once)."""
    from proprotor_jax.multipoint import TRACES

    s = problem.settings
    problem.objective_and_constraints(problem.initial_point(), gradients=True)  # compiled here at the latest
    before = dict(TRACES)
    hover = dataclasses.replace(s.point("hover"), thrust_N=150.0, tip_mach_limit=0.55, description="other")
    other = pj.MultipointProblem(s.replace(name="renamed", objective=s.objective.with_weights([0.2, 0.8]),
                                           points=(hover, s.point("cruise"))))
    x = other.initial_point() + 0.01
    f, g, df, dg = other.objective_and_constraints(x, gradients=True)
    assert TRACES == before
    assert other.thrust_required["hover"] == 150.0 and np.all(np.isfinite(df)) and np.all(np.isfinite(dg))
    # the control: a change the traced function reads (the hover point's flight speed) traces again
    climb = dataclasses.replace(s.point("hover"), v_inf=1.0)
    pj.MultipointProblem(s.replace(points=(climb, s.point("cruise")))).objective_and_constraints(x, gradients=False)
    assert TRACES["values"] == before["values"] + 1


def test_concavity_rows_per_station_at_the_baseline(problem):
    """concavity_form "stations": one row per interior station, host-side (no new program). At
    the baseline blade the chord is constant (c'' = 0: rows 0) and the twist atan(P / (2 pi r))
    is convex in r (theta'' = 16 pi^3 P r / (4 pi^2 r^2 + P^2)^2 > 0: rows -theta'' R^2 < 0)."""
    from proprotor_jax.multipoint import TRACES

    problem.objective_and_constraints(problem.initial_point(), gradients=True)  # compiled here at the latest
    before = dict(TRACES)
    s = problem.settings.replace(concavity=True, concavity_form="stations")
    prob = pj.MultipointProblem(s)
    n = s.num_stations - 2
    names = prob.constraint_names
    assert names[-2 * n:] == tuple(f"chord_concavity[{i}]" for i in range(1, n + 1)) + tuple(
        f"twist_concavity[{i}]" for i in range(1, n + 1))
    _, g, _, dg = prob.objective_and_constraints(prob.initial_point())
    chord_rows, twist_rows = g[-2 * n:-n], g[-n:]
    np.testing.assert_allclose(chord_rows, 0.0, atol=1e-9)
    assert np.all(twist_rows < 0)
    assert dg.shape == (len(names), prob.num_variables)
    assert TRACES == before
