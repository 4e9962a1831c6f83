"""PCHIP and Akima against SciPy, and their gradients against central finite differences."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.interpolate as si
from conftest import assert_gradient_matches, central_difference_study

from proprotor_jax import spline
from proprotor_jax.spline import akima, pchip

RNG = np.random.default_rng(1234)


def _data(n=12, trailing=()):
    x = np.sort(RNG.uniform(0.0, 10.0, n))
    y = RNG.normal(size=(n,) + trailing)
    return x, y


@pytest.mark.parametrize("trailing", [(), (3,)])
def test_pchip_matches_scipy(trailing):
    x, y = _data(trailing=trailing)
    xq = np.linspace(x[0] - 1.0, x[-1] + 1.0, 701)  # includes extrapolation
    ref = si.PchipInterpolator(x, y)(xq)
    err = np.max(np.abs(np.asarray(pchip(x, y, xq)) - ref)) / np.max(np.abs(ref))
    print(f"PCHIP vs SciPy relative error {err:.2e}")
    assert err < 1e-12


@pytest.mark.parametrize("trailing", [(), (3,)])
def test_akima_matches_scipy(trailing):
    x, y = _data(trailing=trailing)
    xq = np.linspace(x[0], x[-1], 701)
    ref = si.Akima1DInterpolator(x, y)(xq)
    err = np.max(np.abs(np.asarray(akima(x, y, xq)) - ref)) / np.max(np.abs(ref))
    print(f"Akima vs SciPy relative error {err:.2e}")
    assert err < 1e-12


def test_flat_and_monotone_data_match_scipy():
    """Ties and plateaus exercise the limiter branches of both schemes."""
    x = np.arange(12.0) ** 1.3
    y = np.array([0, 0, 1, 1, 1, 2, 3, 3, 2, 2, 2, 0.0])
    xq = np.linspace(x[0], x[-1], 400)
    assert np.max(np.abs(np.asarray(pchip(x, y, xq)) - si.PchipInterpolator(x, y)(xq))) < 1e-12
    assert np.max(np.abs(np.asarray(akima(x, y, xq)) - si.Akima1DInterpolator(x, y)(xq))) < 1e-12
    # PCHIP never overshoots monotone data
    ym = np.cumsum(RNG.uniform(0.1, 1.0, 12))
    v = np.asarray(pchip(x, ym, xq))
    assert np.all(np.diff(v) >= -1e-14)


@pytest.mark.parametrize("interp", [pchip, akima])
def test_gradient_wrt_values_and_queries(interp):
    """d(sum w * f(xq))/dy and d/dxq vs central FD, away from ties (smooth random data)."""
    x = np.linspace(0.0, 1.0, 6)
    y = np.array([1.0, 1.3, 1.9, 2.2, 2.1, 1.5])  # one interior extremum, no ties
    xq = np.linspace(0.03, 0.97, 20)
    w = RNG.normal(size=xq.shape)
    def fy(yy):
        return jnp.sum(w * interp(x, yy, xq))
    direction = RNG.normal(size=y.shape)
    exact = jnp.dot(jax.grad(fy)(jnp.asarray(y)), direction)
    assert_gradient_matches(exact, central_difference_study(fy, y, direction), 1e-8, label="dy")
    def fq(q):
        return jnp.sum(w * interp(x, y, q))
    dq = RNG.normal(size=xq.shape)
    exact_q = jnp.dot(jax.grad(fq)(jnp.asarray(xq)), dq)
    assert_gradient_matches(exact_q, central_difference_study(fq, xq, dq), 1e-8, label="dxq")


def test_pchip_gradient_at_constant_data_matches_central_differences():
    """The baseline chord is constant: every secant is a tie. The end-slope limiter is then
    non-differentiable, and the returned derivative must be the one central differences give
    along each data value (both one-sided derivatives agree in those directions)."""
    x = np.array([0.2, 0.36, 0.52, 0.68, 0.84, 1.0])
    xq = (np.arange(20) + 0.5) / 20 * 0.8 + 0.2
    y = np.full(6, 0.0381)
    jac = np.asarray(jax.jacobian(lambda v: pchip(x, v, xq))(jnp.asarray(y)))
    for k in range(6):
        e = np.zeros(6)
        e[k] = 1.0
        study = central_difference_study(lambda v: np.asarray(pchip(x, v, xq)), y, e, steps=(1e-4, 1e-6))
        assert_gradient_matches(jac[:, k], study, 1e-8, label=f"tie dy[{k}]")


def test_bucket_interval_equals_searchsorted_on_uneven_knots():
    """The O(1) bucket search gives searchsorted(side="right") - 1, clipped to the intervals,
    for random queries inside and outside the knots and for queries exactly on knots."""
    rng = np.random.default_rng(3)
    knots = np.cumsum(rng.choice([0.5, 1.0, 2.0, 0.013], 120)) - 40.0
    origin, scale, start = spline.bucket_table(knots)
    xq = np.concatenate([rng.uniform(knots[0] - 5, knots[-1] + 5, 5000), knots,
                         np.nextafter(knots, -np.inf), np.nextafter(knots, np.inf)])
    got = jax.jit(lambda q: spline.bucket_interval(jnp.asarray(knots), origin, scale,
                                                   jnp.asarray(start), q))(xq)
    want = np.clip(np.searchsorted(knots, xq, side="right") - 1, 0, knots.size - 2)
    np.testing.assert_array_equal(np.asarray(got), want)
    # knots too uneven for a bounded table: the caller falls back to a binary search
    assert spline.bucket_table(np.array([0.0, 1e-9, 1.0])) is None
