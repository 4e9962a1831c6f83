"""SLSQP's history holds the iterates its line search accepted, not its trial points.

scipy's SLSQP calls its callback at the first trial point of each line search, before the
line search has accepted it (scipy issue #17648); it requests gradients only at accepted
iterates. On a problem where the line search backtracks, the recorded history must be the
gradient points of an independent scipy run (same problem, same start), and must differ from
what the callback alone would have recorded."""

import numpy as np
from conftest import WithoutControlPoints
from scipy.optimize import minimize

import proprotor_jax as pj


class RosenbrockOnACircle(WithoutControlPoints):
    """min sum 100 (x_{i+1} - x_i^2)^2 + (1 - x_i)^2 over [-2, 2]^4 s.t. |x|^2 = 2.5:
    a curved valley and a curved constraint, so full SQP steps are often rejected."""

    constraint_names = ("circle",)
    constraint_kinds = ("eq",)
    bounds = (np.full(4, -2.0), np.full(4, 2.0))

    def __init__(self):
        self.num_evaluations = 0
        self.num_gradient_evaluations = 0

    @staticmethod
    def parts(x):
        x = np.asarray(x, float)
        f = np.sum(100 * (x[1:] - x[:-1] ** 2) ** 2 + (1 - x[:-1]) ** 2)
        df = np.zeros_like(x)
        df[:-1] = -400 * x[:-1] * (x[1:] - x[:-1] ** 2) - 2 * (1 - x[:-1])
        df[1:] += 200 * (x[1:] - x[:-1] ** 2)
        return f, np.array([x @ x - 2.5]), df, 2 * x[None, :]

    def objective_and_constraints(self, x, gradients=True):
        self.num_evaluations += 1
        f, g, df, dg = self.parts(x)
        return (f, g, df, dg) if gradients else (f, g, None, None)

    # the rest of what an OptimizationProblem has (no spline control points: the mixin)
    def initial_point(self):
        return X0.copy()

    def progress_report(self, x):
        return {"radius": float(np.linalg.norm(x))}


X0 = np.array([-1.2, 1.0, -0.5, 0.8])


OPTIONS = {"maxiter": 300, "ftol": 1e-14}


def scipy_reference(start=X0):
    """Independent run from ``start``: the points where SLSQP asked for gradients, and the
    callback's points."""
    grads, callbacks = [], []
    def f(x):
        return RosenbrockOnACircle.parts(x)[0]

    def df(x):
        grads.append(np.array(x))
        return RosenbrockOnACircle.parts(x)[2]

    cons = {"type": "eq", "fun": lambda x: RosenbrockOnACircle.parts(x)[1],
            "jac": lambda x: RosenbrockOnACircle.parts(x)[3]}
    minimize(f, start, jac=df, method="SLSQP", bounds=list(zip(*RosenbrockOnACircle.bounds)),
             constraints=[cons], callback=lambda x: callbacks.append(np.array(x)), options=OPTIONS)
    return grads, callbacks


def test_history_is_the_accepted_iterates():
    grads, callbacks = scipy_reference()
    accepted = [g for i, g in enumerate(grads) if i == 0 or not np.array_equal(g, grads[i - 1])]
    rejected = [c for c in callbacks if not any(np.array_equal(c, g) for g in grads)]
    assert rejected, "the reference run must backtrack somewhere for this test to mean anything"

    res = pj.optimize(RosenbrockOnACircle(), pj.SLSQP(restarts=0, ftol=1e-14, stationarity_tol=1e-6,
                                                      feasibility_tol=1e-8), x0=X0, progress=False)
    records = res.history
    xs = [np.asarray(r["x"]) for r in records]
    print(f"{len(callbacks)} callbacks ({len(rejected)} rejected trial points), {len(accepted)} accepted "
          f"iterates; history {len(xs)} records, stop: {res.message}, x {res.x}, "
          f"stationarity {res.kkt['stationarity']:.1e}")
    assert res.success
    assert [r["iteration"] for r in records] == list(range(len(xs)))
    np.testing.assert_array_equal(xs[0], X0)
    # every record but a final KKT-stop trial point is an accepted iterate, in order
    body = xs[:-1] if records[-1].get("line_search_trial") else xs
    assert len(body) <= len(accepted)
    for x, a in zip(body, accepted):
        np.testing.assert_array_equal(x, a)
    assert not any(any(np.array_equal(x, c) for c in rejected) for x in xs)
