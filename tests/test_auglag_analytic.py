"""The augmented Lagrangian on a problem with a closed-form KKT point: an equality, an active
inequality and a variable held at its upper bound, so each piece of the inner projected
L-BFGS (bounds, memory kept across outer iterations) and the multiplier updates is exercised."""

import json

import numpy as np
import pytest
from conftest import WithoutControlPoints

import proprotor_jax as pj


class QuadraticProblem(WithoutControlPoints):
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

    # the rest of what an OptimizationProblem has: no spline control points here
    def initial_point(self):
        return np.array([0.1, 0.9, 0.1])

    def progress_report(self, x):
        return {"x0": float(x[0])}


class Crash(RuntimeError):
    pass


class CrashingProblem(QuadraticProblem):
    """Raises after ``limit`` evaluations: a run killed inside an inner minimization."""

    def __init__(self, limit):
        super().__init__()
        self.limit = limit

    def objective_and_constraints(self, x, gradients=True):
        if self.num_evaluations >= self.limit:
            raise Crash
        return super().objective_and_constraints(x, gradients)


@pytest.mark.parametrize("start", [(0.1, 0.9, 0.1), (0.5, 0.0, 1.0), (1.0, 1.0, 1.0)])
def test_auglag_finds_the_closed_form_kkt_point(start):
    prob = QuadraticProblem()
    res = pj.optimize(prob, pj.AugmentedLagrangian(), x0=np.asarray(start), progress=False)
    assert res.success, res.message
    np.testing.assert_allclose(res.x, [1.0, 0.3, 0.3], atol=1e-6)
    assert res.kkt["feasibility"] <= 1e-8
    assert set(res.active_constraints) == {"sum", "order"}
    np.testing.assert_allclose(res.kkt["multipliers"], [0.2, 0.2], atol=1e-5)


def test_auglag_resumes_inside_an_outer_iteration(tmp_path):
    """Killed in the middle of the first inner minimization (before any history record), the
    resumed run starts from the inner checkpoint, not from x0, and reaches the same point."""
    reference = pj.optimize(QuadraticProblem(), method="auglag", progress=False)
    history = tmp_path / "history.jsonl"
    crashing = CrashingProblem(limit=6)
    with pytest.raises(Crash):
        pj.optimize(crashing, method="auglag", history_path=history, progress=False)
    assert history.read_text() == ""  # nothing recorded yet: only the checkpoint can help
    saved = pj.optimizers.InnerCheckpoint(tmp_path / "history.inner.json").read()
    assert saved is not None and saved["outer"] == 0
    assert not np.allclose(saved["x"], QuadraticProblem().initial_point())
    resumed_problem = QuadraticProblem()
    resumed = pj.optimize(resumed_problem, method="auglag", history_path=history, resume=True,
                          progress=False)
    assert resumed.success
    np.testing.assert_allclose(resumed.x, reference.x, atol=1e-6)
    # the evaluations before the crash are counted in the run's total
    assert resumed.function_evaluations == resumed_problem.num_evaluations + saved["function_evaluations"]
    # a fresh (not resumed) run discards a stale checkpoint at once, so a crash before its
    # first inner step cannot leave a later --resume starting from another run's state
    stale = tmp_path / "h2.inner.json"
    stale.write_text(json.dumps(dict(saved, outer=99)))
    with pytest.raises(Crash):
        pj.optimize(CrashingProblem(limit=1), method="auglag", history_path=tmp_path / "h2.jsonl",
                    progress=False)
    assert not stale.exists()


def test_reduced_lbfgs_direction_is_newton_on_the_free_variables():
    """On a diagonal quadratic, exact secant pairs along the axes make L-BFGS's inverse exact:
    the direction restricted to the free variables is H_FF^-1 g_F, zero on the held one. A
    pair along the held variable must drop out (restricted, it carries no free curvature)."""
    from proprotor_jax.optimizers.auglag import _reduced_lbfgs_direction

    d = np.array([2.0, 5.0, 0.5, 8.0])  # Hessian diagonal
    pairs = [(e, d * e) for e in np.eye(4)[[2, 0, 3, 1]]]  # (s, y = H s), axis 2 first
    g = np.array([1.0, -2.0, 3.0, 0.4])
    free = np.array([True, True, False, True])
    direction, used = _reduced_lbfgs_direction(np.where(free, g, 0.0), free, pairs)
    assert used == 3
    np.testing.assert_allclose(direction, np.where(free, g / d, 0.0), rtol=1e-12, atol=1e-15)
    # no pairs: the first-step rule of optax (gradient scaled to a step of at most 1)
    direction, used = _reduced_lbfgs_direction(np.where(free, g, 0.0), free, [])
    gf = np.where(free, g, 0.0)
    assert used == 0
    np.testing.assert_allclose(direction, gf * min(1.0, 1.0 / np.linalg.norm(gf)), rtol=1e-12)


def _spd(n, seed):
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return q @ np.diag(np.geomspace(0.3, 30.0, n)) @ q.T, rng


def test_two_loop_is_the_exact_inverse_after_n_conjugate_pairs():
    """On a quadratic with Hessian A, n exact secant pairs (s, A s) along A-conjugate
    directions make the BFGS inverse update exact (Nocedal & Wright, Theorem 6.4 / the
    hereditary property): H g = A^-1 g, from numpy's solve."""
    from proprotor_jax.optimizers.auglag import two_loop_direction

    n = 6
    a, rng = _spd(n, 0)
    directions = []
    for v in rng.normal(size=(n, n)):  # Gram-Schmidt in the A inner product
        for d in directions:
            v = v - (d @ a @ v) / (d @ a @ d) * d
        directions.append(v)
    pairs = [(d, a @ d) for d in directions]
    g = rng.normal(size=n)
    np.testing.assert_allclose(two_loop_direction(g, pairs), np.linalg.solve(a, g), rtol=1e-10)


def test_two_loop_matches_optax_and_the_dense_bfgs_update():
    """Along a path with non-conjugate pairs: optax.scale_by_lbfgs through its public
    init/update (the previous implementation's library) and the dense BFGS inverse update
    H+ = V^T H V + rho s s^T from gamma I give the same direction."""
    import jax.numpy as jnp
    import optax

    from proprotor_jax.optimizers.auglag import two_loop_direction

    n, memory = 5, 3
    a, rng = _spd(n, 1)
    path = rng.normal(size=(7, n))
    grads = path @ a.T + rng.normal(size=n)  # gradients of a quadratic: y = A s exactly
    lbfgs = optax.scale_by_lbfgs(memory_size=memory)
    state = lbfgs.init(jnp.asarray(path[0]))
    for k in range(len(path)):
        reference, state = lbfgs.update(jnp.asarray(grads[k]), state, jnp.asarray(path[k]))
        pairs = [(path[j + 1] - path[j], grads[j + 1] - grads[j]) for j in range(max(0, k - memory), k)]
        mine = two_loop_direction(grads[k], pairs)
        np.testing.assert_allclose(mine, np.asarray(reference), rtol=1e-9, atol=1e-12)
        if pairs:
            s_new, y_new = pairs[-1]
            h = (s_new @ y_new) / (y_new @ y_new) * np.eye(n)
            for s, y in pairs:
                rho = 1.0 / (s @ y)
                v = np.eye(n) - rho * np.outer(y, s)
                h = v.T @ h @ v + rho * np.outer(s, s)
            np.testing.assert_allclose(mine, h @ grads[k], rtol=1e-9)
