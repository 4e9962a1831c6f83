"""KS aggregation bounds and curvature finite differences (docs/theory.md §6)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import assert_gradient_matches, central_difference_study

from proprotor_jax.constraints import ks_max, ks_min, second_derivative

RNG = np.random.default_rng(7)


@pytest.mark.parametrize("rho", [1.0, 10.0, 50.0, 300.0])
def test_ks_bounds(rho):
    for _ in range(20):
        g = RNG.normal(size=int(RNG.integers(2, 40))) * RNG.uniform(0.1, 10.0)
        n = g.size
        k = float(ks_max(g, rho))
        assert np.max(g) <= k <= np.max(g) + np.log(n) / rho + 1e-12
        km = float(ks_min(g, rho))
        assert np.min(g) - np.log(n) / rho - 1e-12 <= km <= np.min(g)


@pytest.mark.parametrize("rho", [1.0, 50.0, 300.0])
def test_ks_permissive_side_bounds_and_exact_on_equal_values(rho):
    """bound="lower" for KS_max (and "upper" for KS_min) is the other side of the extreme:
    max - ln(n)/rho <= KS <= max, and exact when every value is equal (a curvature plateau)."""
    for _ in range(20):
        g = RNG.normal(size=int(RNG.integers(2, 40))) * RNG.uniform(0.1, 10.0)
        n = g.size
        k = float(ks_max(g, rho, bound="lower"))
        assert np.max(g) - np.log(n) / rho - 1e-12 <= k <= np.max(g) + 1e-12
        km = float(ks_min(g, rho, bound="upper"))
        assert np.min(g) - 1e-12 <= km <= np.min(g) + np.log(n) / rho + 1e-12
    for value in (0.0, -2.5, 7.0):
        flat = np.full(20, value)
        assert float(ks_max(flat, rho, bound="lower")) == pytest.approx(value, abs=1e-12)
        assert float(ks_min(flat, rho, bound="upper")) == pytest.approx(value, abs=1e-12)
        # the conservative side is off by exactly ln(n)/rho there
        assert float(ks_max(flat, rho)) == pytest.approx(value + np.log(20) / rho, abs=1e-12)


@pytest.mark.parametrize("axis", [0, 1, -1])
def test_ks_along_an_axis(axis):
    """KS over one axis: each slice against log(sum(exp(rho g)))/rho written out in NumPy (the
    plain, unshifted definition, fine at these magnitudes); ln(n) of the lower side is the
    length of that axis, not the size of the array."""
    rho = 7.0
    g = RNG.normal(size=(5, 9))
    n = g.shape[axis]
    plain = np.log(np.sum(np.exp(rho * g), axis=axis)) / rho
    np.testing.assert_allclose(np.asarray(ks_max(g, rho, axis=axis)), plain, rtol=1e-13)
    np.testing.assert_allclose(np.asarray(ks_max(g, rho, bound="lower", axis=axis)),
                               plain - np.log(n) / rho, rtol=1e-13, atol=1e-14)
    flat = np.full((5, 9), 2.0)
    np.testing.assert_allclose(np.asarray(ks_max(flat, rho, bound="lower", axis=axis)), 2.0,
                               rtol=1e-14)


def test_acoustic_grid_start_is_the_same_ks():
    """The observer grid starts at the package's one KS of the first reception times."""
    from proprotor_jax.acoustics.combine import common_observer_times

    t_first = RNG.uniform(0.01, 0.02, 12)
    period, hardness_times_period = 0.004, 30.0
    rho = hardness_times_period / period
    start = float(common_observer_times(t_first, period, 8, hardness_times_period)[0])
    shift = np.max(t_first)
    assert start == pytest.approx(shift + np.log(np.sum(np.exp(rho * (t_first - shift)))) / rho,
                                  rel=1e-14)
    assert np.max(t_first) <= start <= np.max(t_first) + np.log(12) / rho


def test_ks_rejects_unknown_bound():
    with pytest.raises(ValueError, match="bound"):
        ks_max(np.zeros(3), 10.0, bound="middle")
    with pytest.raises(ValueError, match="bound"):
        ks_min(np.zeros(3), 10.0, bound="")


def test_ks_no_overflow_and_finite_gradient_at_ties():
    g = jnp.array([1e4, 1e4, -3e4])
    assert np.isfinite(float(ks_max(g, 100.0)))
    grad = jax.grad(lambda v: ks_max(v, 50.0))(g)
    assert np.all(np.isfinite(np.asarray(grad)))
    np.testing.assert_allclose(np.asarray(grad), [0.5, 0.5, 0.0], atol=1e-12)  # symmetry of a tie


def test_ks_gradient_fd():
    g = RNG.normal(size=15)
    d = RNG.normal(size=15)
    for fn in (lambda v: ks_max(v, 20.0), lambda v: ks_min(v, 20.0),
               lambda v: ks_max(v, 20.0, bound="lower"), lambda v: ks_min(v, 20.0, bound="upper")):
        exact = jnp.dot(jax.grad(fn)(jnp.asarray(g)), d)
        assert_gradient_matches(exact, central_difference_study(fn, g, d), 1e-8, label="KS")


@pytest.mark.parametrize("uniform", [True, False])
def test_curvature_exact_on_quadratics(uniform):
    r = np.linspace(0.06, 0.30, 20) if uniform else np.sort(RNG.uniform(0.06, 0.30, 20))
    a, b, c = 3.7, -1.2, 0.4
    f = a * r**2 + b * r + c
    np.testing.assert_allclose(np.asarray(second_derivative(f, r)), 2 * a, rtol=1e-9)


def test_curvature_uniform_formula_and_ends():
    """Interior (f[i+1]-2f[i]+f[i-1])/h^2; ends copy their neighbour's stencil (first order)."""
    r = np.linspace(0.0, 1.0, 9)
    h = r[1] - r[0]
    f = np.sin(3 * r) + r**3
    d2 = np.asarray(second_derivative(f, r))
    ref_inner = (f[2:] - 2 * f[1:-1] + f[:-2]) / h**2
    np.testing.assert_allclose(d2[1:-1], ref_inner, rtol=1e-12)
    np.testing.assert_allclose(d2[0], (f[2] - 2 * f[1] + f[0]) / h**2, rtol=1e-12)
    np.testing.assert_allclose(d2[-1], (f[-1] - 2 * f[-2] + f[-3]) / h**2, rtol=1e-12)


def test_curvature_convergence_order():
    """Interior error falls at second order, end error at first order (log-log slopes)."""
    errs_in, errs_end, hs = [], [], []
    for n in (11, 21, 41, 81):
        r = np.linspace(0.0, 1.0, n)
        d2 = np.asarray(second_derivative(np.sin(2 * r), r))
        exact = -4 * np.sin(2 * r)
        hs.append(r[1] - r[0])
        errs_in.append(abs(d2[n // 2] - exact[n // 2]))
        errs_end.append(abs(d2[0] - exact[0]))
    slope_in = np.polyfit(np.log(hs), np.log(errs_in), 1)[0]
    slope_end = np.polyfit(np.log(hs), np.log(errs_end), 1)[0]
    print(f"curvature convergence slopes: interior {slope_in:.3f}, end {slope_end:.3f}")
    assert abs(slope_in - 2.0) < 0.1
    assert abs(slope_end - 1.0) < 0.1


def test_curvature_rejects_too_few_stations():
    with pytest.raises(ValueError, match="values"):
        second_derivative(np.ones(2), np.arange(2.0))
