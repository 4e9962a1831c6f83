"""UVLM kernel: analytic Biot-Savart cases, smooth core, exact gradients (quick: < 10 s)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import assert_gradient_matches, central_difference_study

import proprotor_jax as pj  # noqa: F401
from proprotor_jax.uvlm.kernel import Segments, induced_velocity


def _ring(radius, n=2000):
    th = np.linspace(0.0, 2.0 * np.pi, n + 1)
    pts = np.stack([0.0 * th, radius * np.cos(th), radius * np.sin(th)], -1)
    return Segments(jnp.asarray(pts[:-1]), jnp.asarray(pts[1:]), jnp.ones(n), jnp.full(n, 1e-14))


def test_straight_vortex_and_ring_match_analytic():
    seg = Segments(jnp.array([[0.0, 0.0, -1e5]]), jnp.array([[0.0, 0.0, 1e5]]), jnp.array([2.0]),
                   jnp.array([1e-14]))
    v = induced_velocity(jnp.array([[0.5, 0.0, 0.0]]), seg)
    np.testing.assert_allclose(np.asarray(v[0]), [0.0, 2.0 / (2 * np.pi * 0.5), 0.0], rtol=1e-9, atol=1e-12)
    # ring of radius 0.3 about +x: centre velocity Gamma / (2 R) along +x
    v = induced_velocity(jnp.array([[0.0, 0.0, 0.0]]), _ring(0.3))
    np.testing.assert_allclose(np.asarray(v[0]), [1.0 / 0.6, 0.0, 0.0], rtol=1e-5, atol=1e-9)


def test_finite_segment_formula_and_blocking():
    # a finite segment: |v| = Gamma/(4 pi h) (cos b1 - cos b2) at distance h
    rng = np.random.default_rng(0)
    a, b = np.array([0.0, -1.0, 0.0]), np.array([0.0, 2.0, 0.0])
    seg = Segments(jnp.asarray(a[None]), jnp.asarray(b[None]), jnp.array([1.0]), jnp.array([1e-14]))
    pts = rng.normal(size=(300, 3))
    v = np.asarray(induced_velocity(jnp.asarray(pts), seg, block=64))
    for p, vv in zip(pts, v):
        r1, r2, r0 = p - a, p - b, b - a
        h = np.linalg.norm(np.cross(r1, r0)) / np.linalg.norm(r0)
        mag = (np.dot(r0, r1) / np.linalg.norm(r1) - np.dot(r0, r2) / np.linalg.norm(r2)) / np.linalg.norm(r0)
        np.testing.assert_allclose(np.linalg.norm(vv), abs(mag) / (4 * np.pi * h), rtol=1e-9)
    # the blocked map gives the same sums as one block
    many = Segments(jnp.asarray(rng.normal(size=(50, 3))), jnp.asarray(rng.normal(size=(50, 3))),
                    jnp.asarray(rng.normal(size=50)), jnp.full(50, 1e-3))
    v1 = induced_velocity(jnp.asarray(pts), many, block=1000)
    v2 = induced_velocity(jnp.asarray(pts), many, block=7)
    np.testing.assert_allclose(np.asarray(v1), np.asarray(v2), rtol=1e-12, atol=1e-14)


def test_core_is_smooth_and_zero_on_the_line():
    seg = Segments(jnp.array([[0.0, 0.0, -1.0]]), jnp.array([[0.0, 0.0, 1.0]]), jnp.array([1.0]),
                   jnp.array([0.01**2]))
    h = jnp.linspace(0.0, 0.05, 101)
    pts = jnp.stack([h, 0 * h, 0 * h], -1)
    v = np.asarray(induced_velocity(pts, seg)[:, 1])
    assert v[0] == 0.0 and np.all(np.isfinite(v))
    # core of radius rc: h / (h^2 + rc^2) profile, peak at h = rc
    assert abs(float(h[np.argmax(v)]) - 0.01) < 1e-3
    # a point on the segment's own endpoint gets zero and a finite gradient
    g = jax.grad(lambda p: induced_velocity(p[None], seg)[0, 1])(jnp.array([0.0, 0.0, 1.0]))
    assert np.all(np.isfinite(np.asarray(g)))


@pytest.mark.parametrize("which", ["targets", "starts", "ends", "gamma", "core"])
def test_kernel_gradient_matches_central_differences(which):
    rng = np.random.default_rng(3)
    pts = jnp.asarray(rng.normal(size=(20, 3)))
    a = jnp.asarray(rng.normal(size=(30, 3)))
    b = a + jnp.asarray(0.3 * rng.normal(size=(30, 3)))
    gam = jnp.asarray(rng.normal(size=30))
    core2 = jnp.full(30, 0.05**2)

    def f(x):
        if which == "targets":
            v = induced_velocity(x.reshape(20, 3), Segments(a, b, gam, core2), block=8)
        elif which == "starts":
            v = induced_velocity(pts, Segments(x.reshape(30, 3), b, gam, core2), block=8)
        elif which == "ends":
            v = induced_velocity(pts, Segments(a, x.reshape(30, 3), gam, core2), block=8)
        elif which == "gamma":
            v = induced_velocity(pts, Segments(a, b, x, core2), block=8)
        else:
            v = induced_velocity(pts, Segments(a, b, gam, x), block=8)
        return jnp.sum(v * jnp.arange(v.size).reshape(v.shape) / v.size)

    x0 = {"targets": pts.reshape(-1), "starts": a.reshape(-1), "ends": b.reshape(-1), "gamma": gam,
          "core": core2}[which]
    d = rng.normal(size=x0.shape) * (0.05**2 if which == "core" else 1.0)
    exact = float(jax.grad(f)(x0) @ d)
    study = central_difference_study(jax.jit(f), np.asarray(x0), d, steps=(1e-3, 1e-4, 1e-5, 1e-6))
    assert_gradient_matches(exact, study, rtol=1e-8, label=f"kernel {which}")
