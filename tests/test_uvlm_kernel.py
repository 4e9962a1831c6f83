"""UVLM kernel: analytic Biot-Savart cases, smooth core, exact gradients, for both implementations
(the native C++ FFI kernel and the pure-JAX one; quick: < 20 s)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import assert_gradient_matches, central_difference_study

import proprotor_jax as pj  # noqa: F401
from proprotor_jax.uvlm import native
from proprotor_jax.uvlm.kernel import Segments, induced_velocity, resolve_backend

BACKENDS = ["jax", pytest.param("native", marks=pytest.mark.skipif(
    not native.available(), reason=f"native kernel unavailable: {native.unavailable_reason()}"))]


def _ring(radius, n=2000):
    th = np.linspace(0.0, 2.0 * np.pi, n + 1)
    pts = np.stack([0.0 * th, radius * np.cos(th), radius * np.sin(th)], -1)
    return Segments(jnp.asarray(pts[:-1]), jnp.asarray(pts[1:]), jnp.ones(n), jnp.full(n, 1e-14))


@pytest.mark.parametrize("backend", BACKENDS)
def test_straight_vortex_and_ring_match_analytic(backend):
    seg = Segments(jnp.array([[0.0, 0.0, -1e5]]), jnp.array([[0.0, 0.0, 1e5]]), jnp.array([2.0]),
                   jnp.array([1e-14]))
    v = induced_velocity(jnp.array([[0.5, 0.0, 0.0]]), seg, backend=backend)
    np.testing.assert_allclose(np.asarray(v[0]), [0.0, 2.0 / (2 * np.pi * 0.5), 0.0], rtol=1e-9, atol=1e-12)
    # ring of radius 0.3 about +x: centre velocity Gamma / (2 R) along +x
    v = induced_velocity(jnp.array([[0.0, 0.0, 0.0]]), _ring(0.3), backend=backend)
    np.testing.assert_allclose(np.asarray(v[0]), [1.0 / 0.6, 0.0, 0.0], rtol=1e-5, atol=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_finite_segment_formula_and_blocking(backend):
    # a finite segment: |v| = Gamma/(4 pi h) (cos b1 - cos b2) at distance h
    rng = np.random.default_rng(0)
    a, b = np.array([0.0, -1.0, 0.0]), np.array([0.0, 2.0, 0.0])
    seg = Segments(jnp.asarray(a[None]), jnp.asarray(b[None]), jnp.array([1.0]), jnp.array([1e-14]))
    pts = rng.normal(size=(300, 3))
    v = np.asarray(induced_velocity(jnp.asarray(pts), seg, block=64, backend=backend))
    for p, vv in zip(pts, v):
        r1, r2, r0 = p - a, p - b, b - a
        h = np.linalg.norm(np.cross(r1, r0)) / np.linalg.norm(r0)
        mag = (np.dot(r0, r1) / np.linalg.norm(r1) - np.dot(r0, r2) / np.linalg.norm(r2)) / np.linalg.norm(r0)
        np.testing.assert_allclose(np.linalg.norm(vv), abs(mag) / (4 * np.pi * h), rtol=1e-9)
    # the blocked map gives the same sums as one block
    many = Segments(jnp.asarray(rng.normal(size=(50, 3))), jnp.asarray(rng.normal(size=(50, 3))),
                    jnp.asarray(rng.normal(size=50)), jnp.full(50, 1e-3))
    v1 = induced_velocity(jnp.asarray(pts), many, block=1000, backend="jax")
    v2 = induced_velocity(jnp.asarray(pts), many, block=7, backend=backend)
    np.testing.assert_allclose(np.asarray(v1), np.asarray(v2), rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("backend", BACKENDS)
def test_core_is_smooth_and_zero_on_the_line(backend):
    seg = Segments(jnp.array([[0.0, 0.0, -1.0]]), jnp.array([[0.0, 0.0, 1.0]]), jnp.array([1.0]),
                   jnp.array([0.01**2]))
    h = jnp.linspace(0.0, 0.05, 101)
    pts = jnp.stack([h, 0 * h, 0 * h], -1)
    v = np.asarray(induced_velocity(pts, seg, backend=backend)[:, 1])
    assert v[0] == 0.0 and np.all(np.isfinite(v))
    # core of radius rc: h / (h^2 + rc^2) profile, peak at h = rc
    assert abs(float(h[np.argmax(v)]) - 0.01) < 1e-3
    # a point on the segment's own endpoint gets zero and a finite gradient
    g = jax.grad(lambda p: induced_velocity(p[None], seg, backend=backend)[0, 1])(jnp.array([0.0, 0.0, 1.0]))
    assert np.all(np.isfinite(np.asarray(g)))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("which", ["targets", "starts", "ends", "gamma", "core"])
def test_kernel_gradient_matches_central_differences(which, backend):
    rng = np.random.default_rng(3)
    pts = jnp.asarray(rng.normal(size=(20, 3)))
    a = jnp.asarray(rng.normal(size=(30, 3)))
    b = a + jnp.asarray(0.3 * rng.normal(size=(30, 3)))
    gam = jnp.asarray(rng.normal(size=30))
    core2 = jnp.full(30, 0.05**2)

    def f(x):
        if which == "targets":
            v = induced_velocity(x.reshape(20, 3), Segments(a, b, gam, core2), block=8, backend=backend)
        elif which == "starts":
            v = induced_velocity(pts, Segments(x.reshape(30, 3), b, gam, core2), block=8, backend=backend)
        elif which == "ends":
            v = induced_velocity(pts, Segments(a, x.reshape(30, 3), gam, core2), block=8, backend=backend)
        elif which == "gamma":
            v = induced_velocity(pts, Segments(a, b, x, core2), block=8, backend=backend)
        else:
            v = induced_velocity(pts, Segments(a, b, gam, x), block=8, backend=backend)
        return jnp.sum(v * jnp.arange(v.size).reshape(v.shape) / v.size)

    x0 = {"targets": pts.reshape(-1), "starts": a.reshape(-1), "ends": b.reshape(-1), "gamma": gam,
          "core": core2}[which]
    d = rng.normal(size=x0.shape) * (0.05**2 if which == "core" else 1.0)
    exact = float(jax.grad(f)(x0) @ d)
    study = central_difference_study(jax.jit(f), np.asarray(x0), d, steps=(1e-3, 1e-4, 1e-5, 1e-6))
    assert_gradient_matches(exact, study, rtol=1e-8, label=f"kernel {which}")


@pytest.mark.skipif(not native.available(), reason="native kernel unavailable")
def test_native_kernel_equals_jax_kernel_with_coincident_points():
    """Values and all reverse-mode cotangents of the two implementations agree to round-off,
    including targets on segment nodes and midpoints (every wake node is one). A zero-length
    segment induces exactly zero in both (its derivative is direction-dependent there, so only
    the value is compared)."""
    rng = np.random.default_rng(11)
    a = rng.normal(size=(41, 3))
    b = a + 0.3 * rng.normal(size=(41, 3))
    pts = rng.normal(size=(33, 3))
    pts[0], pts[1], pts[2] = a[3], b[5], 0.5 * (a[7] + b[7])
    args = [jnp.asarray(x) for x in (pts, a, b, rng.normal(size=41), rng.uniform(1e-4, 1e-2, 41))]
    w = jnp.asarray(rng.normal(size=(33, 3)))

    def run(backend):
        def f(p, a, b, g, c):
            return induced_velocity(p, Segments(a, b, g, c), block=8, backend=backend)
        v, vjp = jax.vjp(jax.jit(f), *args)
        return v, vjp(w)

    (v_j, g_j), (v_n, g_n) = run("jax"), run("native")
    np.testing.assert_allclose(np.asarray(v_n), np.asarray(v_j), rtol=1e-12, atol=1e-14)
    for name, x, y in zip(("targets", "starts", "ends", "gamma", "core2"), g_n, g_j):
        np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-10, atol=1e-12 * float(jnp.max(jnp.abs(y))),
                                   err_msg=name)
    zero = Segments(args[1][:1], args[1][:1], jnp.ones(1), jnp.full(1, 1e-4))
    for backend in ("jax", "native"):
        assert np.all(np.asarray(induced_velocity(args[0], zero, backend=backend)) == 0.0)


def test_backend_argument_is_checked():
    with pytest.raises(ValueError, match="backend"):
        resolve_backend("fortran")
    assert resolve_backend("jax") == "jax"


@pytest.mark.parametrize("backend", BACKENDS)
def test_target_and_segment_ranges(backend):
    """Only the named targets and segments take part (the live prefix of a preallocated wake):
    equal to the kernel on the sliced arrays, 0 elsewhere; with the native kernel the skipped
    segments' cotangents are 0 and the others equal those of the sliced call."""
    rng = np.random.default_rng(5)
    pts = jnp.asarray(rng.normal(size=(30, 3)))
    a = jnp.asarray(rng.normal(size=(40, 3)))
    b = a + jnp.asarray(0.3 * rng.normal(size=(40, 3)))
    live = np.r_[0:7, 20:31]
    gam = jnp.asarray(np.where(np.isin(np.arange(40), live), rng.normal(size=40), 0.0))  # skipped: zero
    core2 = jnp.full(40, 1e-3)
    tr = jnp.array([[2, 10], [25, 3]])
    sr = jnp.array([[0, 7], [20, 11]])
    tsel = np.r_[2:12, 25:28]
    w = jnp.asarray(rng.normal(size=(30, 3)))

    def ranged(p, a, b, g):
        return induced_velocity(p, Segments(a, b, g, core2), block=8, backend=backend, target_ranges=tr,
                                segment_ranges=sr)

    v, vjp = jax.vjp(ranged, pts, a, b, gam)
    ref, vjp_ref = jax.vjp(lambda p, a, b, g: induced_velocity(p, Segments(a, b, g, core2[live]), backend="jax"),
                           pts[tsel], a[live], b[live], gam[live])
    np.testing.assert_allclose(np.asarray(v[tsel]), np.asarray(ref), rtol=1e-12, atol=1e-14)
    assert np.all(np.asarray(np.delete(np.asarray(v), tsel, axis=0)) == 0.0)
    g, g_ref = vjp(w), vjp_ref(w[tsel])
    np.testing.assert_allclose(np.asarray(g[0][tsel]), np.asarray(g_ref[0]), rtol=1e-10, atol=1e-13)
    for k in (1, 2, 3):
        np.testing.assert_allclose(np.asarray(g[k][live]), np.asarray(g_ref[k]), rtol=1e-10, atol=1e-13)
    if backend == "native":
        for k in (1, 2, 3):
            assert np.all(np.delete(np.asarray(g[k]), live, axis=0) == 0.0)


@pytest.mark.skipif(not native.available(), reason="native kernel unavailable")
def test_stacked_cotangents_equal_one_reverse_sweep_each():
    """jax.vmap of a vjp over K cotangents (thrust, torque, OASPL in the design problem) runs
    the native reverse sweep once on the (K, n, 3) stack, sharing the pair geometry; it must
    equal K separate sweeps, with target and segment ranges too, for K on both sides of the
    3-per-sweep split. Batched geometry (vmap over points) takes the one-call-each path."""
    rng = np.random.default_rng(3)
    n, m = 57, 83
    pts = jnp.asarray(rng.normal(size=(n, 3)))
    a = jnp.asarray(rng.normal(size=(m, 3)))
    b = a + 0.3 * jnp.asarray(rng.normal(size=(m, 3)))
    gam, core2 = jnp.asarray(rng.normal(size=m)), jnp.asarray(rng.uniform(1e-4, 1e-2, size=m))
    tr, sr = jnp.array([[3, 40], [50, 5]]), jnp.array([[0, 60], [70, 10]])

    def velocity(p, a_, b_, g_, c_):
        return induced_velocity(p, Segments(a_, b_, g_, c_), backend="native", target_ranges=tr,
                                segment_ranges=sr)

    _, vjp = jax.vjp(velocity, pts, a, b, gam, core2)
    for k in (1, 2, 3, 4, 7):
        cts = jnp.asarray(rng.normal(size=(k, n, 3)))
        stacked = jax.jit(jax.vmap(vjp))(cts)
        for i in range(k):
            one = vjp(cts[i])
            for got, want in zip(stacked, one):
                np.testing.assert_allclose(np.asarray(got[i]), np.asarray(want), rtol=1e-12, atol=1e-13)
    # geometry batched: per-element reverse sweeps
    loss = lambda p: jnp.sum(velocity(p, a, b, gam, core2) ** 2)  # noqa: E731
    batch = jnp.stack([pts, 1.1 * pts, pts[::-1]])
    got = jax.vmap(jax.grad(loss))(batch)
    for i in range(3):
        np.testing.assert_allclose(np.asarray(got[i]), np.asarray(jax.grad(loss)(batch[i])), rtol=1e-12, atol=1e-13)
