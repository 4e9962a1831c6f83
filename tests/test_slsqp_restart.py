"""SLSQP's fresh restarts: after a stalled step, a persisting plateau of tied control points
off the bounds, or an exit short of the KKT tolerances, run_slsqp starts scipy's SLSQP again
(identity Hessian) from the last accepted iterate (a plateau bent apart).

1. Mechanics on an analytic problem (Rosenbrock on a circle, as test_slsqp_history), with a
   stall threshold low enough that a step with one rejected trial point triggers a restart:
   the history stays one sequence of accepted iterates, and after the last restart it is the
   gradient points of an independent scipy run started at the restart point.
2. Plateaus: tied runs off the bounds are found and bent apart the way the concavity rows
   allow, with no two neighbours left equal.
3. The BEMT analogue of case 5 (case 5's constraints with the BEMT model), on which SLSQP
   alone moved chord points 1-4 as one plateau and stopped at stationarity 2.3e-2: with
   restarts it converges, and to the optimum of the BEMT analogue of case 4 (the same problem
   without the OASPL row, which is inactive there: OASPL 69.3 dB against a limit of 76.7 dB,
   the BEMT baseline's 80.7 dB minus 4).
"""

import re

import numpy as np
import pytest
from test_slsqp_history import OPTIONS, X0, RosenbrockOnACircle, scipy_reference

import proprotor_jax as pj
from proprotor_jax.optimizers.slsqp import no_progress_over
from proprotor_jax.optimizers.ties import (
    bend_tied_runs,
    snap_to_bound_plateaus,
    tied_runs_off_bounds,
)
from proprotor_jax.problem import DesignProblem


class CountedRosenbrock(RosenbrockOnACircle):
    """The analytic problem with a one-entry cache: ``num_evaluations`` counts distinct points,
    as DesignProblem counts model evaluations."""

    def __init__(self):
        super().__init__()
        self._last = None

    def objective_and_constraints(self, x, gradients=True):
        x = np.asarray(x, float)
        if self._last is None or not np.array_equal(x, self._last[0]):
            self.num_evaluations += 1
            self._last = (x.copy(), self.parts(x))
        f, g, df, dg = self._last[1]
        return (f, g, df, dg) if gradients else (f, g, None, None)


def gradient_points_of_scipy_from(x_start):
    """Independent scipy run from x_start: the distinct points where it asked for gradients."""
    grads, _ = scipy_reference(x_start)
    return [g for i, g in enumerate(grads) if i == 0 or not np.array_equal(g, grads[i - 1])]


def test_restart_continues_the_history_from_the_accepted_iterate():
    res = pj.optimize(CountedRosenbrock(), pj.SLSQP(restarts=2, stall_evaluations=2, ftol=OPTIONS["ftol"]),
                      x0=X0, progress=False)
    print(res.message)
    found = re.search(r"after (\d+) fresh restarts?, at iterations? ([\d, ]+)\)", res.message)
    assert found, "the reference problem backtracks: at least one restart must have happened"
    restart_iterations = [int(i) for i in found.group(2).split(",")]
    assert int(found.group(1)) == len(restart_iterations) <= 2
    assert [r["iteration"] for r in res.restarts] == restart_iterations
    assert all("evaluations" in r["reason"] for r in res.restarts)
    assert res.success and res.result == "converged" and res.kkt["stationarity"] <= 1e-6
    records = res.history
    assert [r["iteration"] for r in records] == list(range(len(records)))
    xs = [np.asarray(r["x"]) for r in records]
    assert not any(np.array_equal(a, b) for a, b in zip(xs[:-1], xs[1:]))
    # after the last restart the history is a fresh SLSQP run from the restart point
    last = restart_iterations[-1]
    reference = gradient_points_of_scipy_from(xs[last])
    body = xs[last:-1] if records[-1].get("line_search_trial") else xs[last:]
    assert 1 < len(body) <= len(reference)
    for x, r in zip(body, reference):
        np.testing.assert_array_equal(x, r)


def test_no_restart_without_a_stall():
    """A threshold no step reaches and a converging run: the same history as restarts=0."""
    ra = pj.optimize(CountedRosenbrock(), pj.SLSQP(restarts=0, ftol=OPTIONS["ftol"]), x0=X0, progress=False)
    rb = pj.optimize(CountedRosenbrock(), pj.SLSQP(restarts=3, stall_evaluations=1000, ftol=OPTIONS["ftol"]),
                     x0=X0, progress=False)
    assert "restart" not in rb.message and rb.restarts == []
    np.testing.assert_array_equal(np.array([r["x"] for r in ra.history]), np.array([r["x"] for r in rb.history]))
    np.testing.assert_array_equal(ra.x, rb.x)


def test_plateaus_off_the_bounds_are_bent_apart():
    v = np.array([0.05, 0.11, 0.11, 0.11, 0.11, 0.0])
    assert tied_runs_off_bounds(v) == [[1, 2, 3, 4]]
    assert tied_runs_off_bounds(np.array([1.0, 1.0, 1.0, 0.5, 0.0, 0.0])) == []  # on bounds only
    assert tied_runs_off_bounds(np.full(6, 0.125)) == [[0, 1, 2, 3, 4, 5]]
    assert bend_tied_runs(np.array([0.1, 0.2, 0.3]), 1.0) is None
    for bend in (1.0, -1.0):
        for values in (v, np.full(6, 0.125), np.array([0.3, 0.5, 0.5, 0.2])):
            out = bend_tied_runs(values, bend, gap=2e-3)
            assert tied_runs_off_bounds(out) == [] and np.all(np.abs(np.diff(out)) > 1e-6)
            moved = np.abs(out - values)
            assert np.max(moved) <= 2e-3 * 1.25 + 1e-15
            untouched = [i for i in range(len(values)) if not any(i in r for r in tied_runs_off_bounds(values))]
            np.testing.assert_array_equal(out[untouched], values[untouched])
            # the arch: the middle of a run moves the way of ``bend`` (second differences of
            # the move have the opposite sign of bend inside the run)
            run = tied_runs_off_bounds(values)[0]
            if len(run) >= 3:
                assert np.all(bend * np.diff(out[run] - values[run], 2) < 0)


def test_no_progress_and_snapping_onto_bound_plateaus():
    crawl = [(-0.8461604798 - 1e-11 * k, 4.6e-5 - 1e-7 * k) for k in range(8)]  # case 5, it. 56-63
    assert no_progress_over(crawl, 8, 1e-6)
    assert not no_progress_over(crawl[:7], 8, 1e-6)  # too short
    polishing = crawl[:7] + [(crawl[7][0], 1e-5)]  # stationarity halved
    assert not no_progress_over(polishing, 8, 1e-6)
    moving = crawl[:7] + [(crawl[7][0] - 1e-8, crawl[7][1])]  # objective still falling
    assert not no_progress_over(moving, 8, 1e-6)
    assert not no_progress_over([(f, 1e-7) for f, _ in crawl], 8, 1e-6)  # converged
    # the case-5 crawl: points 0-2 on the upper bound, point 3 just below it
    out = snap_to_bound_plateaus(np.array([1.0, 1.0, 1.0, 0.999331, 0.647, 0.0]))
    np.testing.assert_array_equal(out, [1.0, 1.0, 1.0, 1.0, 0.647, 0.0])
    np.testing.assert_array_equal(snap_to_bound_plateaus(np.array([0.2, 0.0009, 0.0004, 0.0])),
                                  [0.2, 0.0, 0.0, 0.0])  # along a chain
    assert snap_to_bound_plateaus(np.array([0.3, 0.4, 0.5, 0.0])) is None
    assert snap_to_bound_plateaus(np.array([0.5, 0.5005, 0.7])) is None  # near tie off the bounds


def test_bemt_case5_analogue_converges_to_the_case4_analogue_optimum():
    case4 = DesignProblem.from_case("case4", model="bemt")
    case5 = DesignProblem.from_case("case5", model="bemt")
    r4 = pj.optimize(case4, pj.SLSQP(), progress=False)
    r5 = pj.optimize(case5, pj.SLSQP(), progress=False)
    e4, e5 = case4.evaluate(r4.x), case5.evaluate(r5.x)
    print(f"case4 analogue: {r4.message}, eta {e4['efficiency']:.10f}, rpm {e4['rpm']:.2f}\n"
          f"case5 analogue: {r5.message}, eta {e5['efficiency']:.10f}, rpm {e5['rpm']:.2f}, "
          f"OASPL {e5['oaspl']:.2f} dB (limit {case5.oaspl_limit:.2f})")
    for r in (r4, r5):
        assert r.success and r.kkt["stationarity"] <= 1e-6 and r.kkt["feasibility"] <= 1e-8
    assert e5["oaspl"] < case5.oaspl_limit - 1.0  # inactive: the two problems share the optimum
    assert case5.thrust_target == pytest.approx(case4.thrust_target, rel=1e-12)
    assert e5["efficiency"] == pytest.approx(e4["efficiency"], abs=1e-8)
    np.testing.assert_allclose(r5.x, r4.x, atol=2e-3)


class SymmetricPlateau:
    """min (x0 - 0.3)^2 + 2 (x1 - 0.6)^2 + 2 (x2 - 0.6)^2 + (x3 - 0.5)^2 over [0, 1]^4 s.t.
    sum x = 1.9, with x one control-point curve: from x1 = x2 the iterates keep that tie off
    the bounds (the problem is symmetric in x1, x2), as SLSQP keeps a plateau of PCHIP."""

    constraint_names = ("sum",)
    constraint_kinds = ("eq",)
    bounds = (np.zeros(4), np.ones(4))
    c = np.array([0.3, 0.6, 0.6, 0.5])
    w = np.array([1.0, 2.0, 2.0, 1.0])

    def __init__(self):
        self.num_evaluations = self.num_gradient_evaluations = 0

    def objective_and_constraints(self, x, gradients=True):
        self.num_evaluations += 1
        x = np.asarray(x, float)
        f, g = float(np.sum(self.w * (x - self.c) ** 2)), np.array([x.sum() - 1.9])
        return (f, g, 2 * self.w * (x - self.c), np.ones((1, 4))) if gradients else (f, g, None, None)

    def initial_point(self):
        return np.array([0.1, 0.4, 0.4, 0.9])

    def check_x(self, x):
        return np.asarray(x, float)

    def progress_report(self, x):
        return {}

    def control_point_groups(self):
        return [[0, 1, 2, 3]]

    def control_point_bends(self):
        return [1.0]

    def one_sided_gradients(self, x, index, sign, eps=1e-8):
        return self.objective_and_constraints(x)[2:]


def test_tie_stall_iterations_restart_from_the_plateau_bent_apart():
    opts = dict(restarts=1, stationarity_tol=1e-10, ftol=1e-14)
    res = pj.optimize(SymmetricPlateau(), pj.SLSQP(tie_stall_iterations=1, **opts), progress=False)
    print(res.message, res.restarts)
    assert len(res.restarts) == 1 and "tied control points off the bounds" in res.restarts[0]["reason"]
    k = res.restarts[0]["iteration"]
    tied, bent = (np.asarray(res.history[i]["x"]) for i in (k, k + 1))  # the restart's start point
    assert abs(tied[1] - tied[2]) <= 1e-9 and abs(bent[1] - bent[2]) > 1e-6
    assert np.max(np.abs(bent - tied)) <= 2e-3 * 1.25 + 1e-12
    patient = pj.optimize(SymmetricPlateau(), pj.SLSQP(tie_stall_iterations=1000, **opts), progress=False)
    assert patient.restarts == []


def test_stall_window_sets_the_no_progress_restart():
    """Rosenbrock's valley: over 2 iterates SLSQP's progress is often below the threshold."""
    short = pj.optimize(CountedRosenbrock(), pj.SLSQP(stall_window=2, ftol=OPTIONS["ftol"]), x0=X0,
                        progress=False)
    print(short.restarts)
    assert short.restarts and all(r["reason"] == "no progress over 2 iterates" for r in short.restarts)
    default = pj.optimize(CountedRosenbrock(), pj.SLSQP(ftol=OPTIONS["ftol"]), x0=X0, progress=False)
    assert default.restarts == [] and default.success


def test_stall_rules_in_order():
    from proprotor_jax.optimizers.slsqp import (
        StallWatch,
        keep_tie_restart,
        restart_after_exit,
        stall_restart,
    )

    opts = pj.SLSQP(stall_evaluations=3, tie_stall_iterations=2, stall_window=3)
    x, bent, snapped = np.array([0.5, 0.5]), np.array([0.5, 0.502]), np.array([1.0, 0.5])

    def rec(evaluations, f=-1.0, stationarity=1e-3):
        return {"x": x.tolist(), "function_evaluations": evaluations, "objective": f, "stationarity": stationarity}

    watch, r = stall_restart(StallWatch(), rec(5), bent, None, opts, True)
    assert r is None and watch == StallWatch(5, 1, ((-1.0, 1e-3),))
    _, r = stall_restart(watch, rec(8), None, None, opts, True)  # a step of 3 evaluations
    assert r.reason == "the step to it cost 3 evaluations" and np.array_equal(r.x, x)
    watch2, r = stall_restart(watch, rec(7), bent, None, opts, True)  # 2nd tied iterate
    assert "2 iterates in a row" in r.reason and np.array_equal(r.x, bent)
    watch3, r = stall_restart(watch2, rec(8), None, snapped, opts, True)  # 3 flat iterates
    assert r.reason.startswith("no progress over 3 iterates;") and np.array_equal(r.x, snapped)
    assert stall_restart(watch2, rec(8), None, snapped, opts, False) == (watch3, None)  # none left
    assert restart_after_exit(status=0, tied=False, converged=False)
    assert not restart_after_exit(status=9, tied=False, converged=False)  # iteration limit
    assert not restart_after_exit(status=8, tied=True, converged=False)  # ties: the tie restart
    assert not restart_after_exit(status=0, tied=False, converged=True)
    assert keep_tie_restart(True, -1.0, -0.9, 0.0, 1e-8)
    assert not keep_tie_restart(True, -1.0, -1.0 + 1e-13, 0.0, 1e-8)  # not lower by 1e-12
    assert not keep_tie_restart(True, -1.0, -0.9, 1e-7, 1e-8)  # infeasible
    assert not keep_tie_restart(False, -1.0, -0.9, 0.0, 1e-8)
