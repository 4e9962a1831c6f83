"""The one propulsive-efficiency function: its definition, its zero branch, its gradient, and
the BEMT reporting it (the lattice, lifting line and design problem call the same function)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import assert_gradient_matches, central_difference_study

from proprotor_jax.performance import propulsive_efficiency


def test_definition_and_zero_branch():
    # eta = T V / (Q Omega): 100 N at 30 m/s over 5 N m at 800 rad/s is 3000 / 4000
    assert float(propulsive_efficiency(100.0, 5.0, 800.0, 30.0)) == pytest.approx(0.75, rel=1e-15)
    t = np.array([100.0, 0.0, -3.0, 100.0, 100.0])
    q = np.array([5.0, 5.0, 5.0, 0.0, -5.0])
    np.testing.assert_array_equal(np.asarray(propulsive_efficiency(t, q, 800.0, 30.0)),
                                  [0.75, 0.0, 0.0, 0.0, 0.0])


def test_gradient_finite_on_the_zero_branch_and_fd_on_the_other():
    grad = jax.grad(lambda z: propulsive_efficiency(z[0], z[1], 800.0, 30.0))
    assert np.all(np.isfinite(np.asarray(grad(jnp.array([100.0, 0.0])))))  # Q Omega = 0
    z = np.array([100.0, 5.0, 800.0, 30.0])
    d = np.array([3.0, -0.2, 40.0, 1.5])

    def fn(v):
        return propulsive_efficiency(v[0], v[1], v[2], v[3])

    exact = jnp.dot(jax.grad(fn)(jnp.asarray(z)), d)
    assert_gradient_matches(exact, central_difference_study(fn, z, d), 1e-8, label="eta")


def test_bemt_reports_the_same_efficiency():
    import proprotor_jax as pj

    rotor = pj.rotor_from_design(pj.baseline_design())
    sol = pj.bemt.solve(rotor, 37.432, 733.04)  # v_inf [m/s], omega [rad/s]
    assert float(sol.thrust) > 0
    assert float(sol.efficiency) == pytest.approx(
        float(sol.thrust) * 37.432 / (float(sol.torque) * 733.04), rel=1e-15)
