"""The augmented Lagrangian on a problem with a closed-form KKT point: an equality, an active
inequality and a variable held at its upper bound, so each piece of the inner projected
L-BFGS (bounds, memory kept across outer iterations) and the multiplier updates is exercised."""

import numpy as np
import pytest

from proprotor_jax.optimizers.auglag import run_auglag


class QuadraticProblem:
    """min (x0 - 2)^2 + (x1 - 0.3)^2 + (x2 - 0.5)^2 over [0, 1]^3
    s.t. x1 + x2 - 0.6 = 0 and x2 - x1 <= 0.

    KKT point (by hand): x = (1, 0.3, 0.3); x0 at its upper bound (multiplier 2); grad f =
    (-2, 0, -0.4) = -(mu (0, 1, 1) + lam (0, -1, 1)) -> mu = 0.2 (equality), lam = 0.2 >= 0."""

    constraint_names = ("sum", "order")
    constraint_kinds = ("eq", "ineq")
    bounds = (np.zeros(3), np.ones(3))

    def __init__(self):
        self.num_evaluations = 0
        self.num_gradient_evaluations = 0

    def objective_and_constraints(self, x, gradients=True):
        self.num_evaluations += 1
        self.num_gradient_evaluations += int(gradients)
        x = np.asarray(x, float)
        f = (x[0] - 2) ** 2 + (x[1] - 0.3) ** 2 + (x[2] - 0.5) ** 2
        g = np.array([x[1] + x[2] - 0.6, x[2] - x[1]])
        df = np.array([2 * (x[0] - 2), 2 * (x[1] - 0.3), 2 * (x[2] - 0.5)])
        dg = np.array([[0.0, 1.0, 1.0], [0.0, -1.0, 1.0]])
        return (f, g, df, dg) if gradients else (f, g, None, None)

    def evaluate(self, x):
        return {"rpm": 0.0, "efficiency": 0.0, "thrust": 0.0, "oaspl": None}


@pytest.mark.parametrize("start", [(0.1, 0.9, 0.1), (0.5, 0.0, 1.0), (1.0, 1.0, 1.0)])
def test_auglag_finds_the_closed_form_kkt_point(start):
    prob = QuadraticProblem()
    res = run_auglag(prob, np.asarray(start), progress=False)
    assert res.success, res.message
    np.testing.assert_allclose(res.x, [1.0, 0.3, 0.3], atol=1e-6)
    assert res.kkt["feasibility"] <= 1e-8
    assert set(res.active_constraints) == {"sum", "order"}
    np.testing.assert_allclose(res.kkt["multipliers"], [0.2, 0.2], atol=1e-5)
