"""Bitwise reproducibility: the same evaluation twice in one process gives the same bits.

An optimizer's path follows its gradients to the last bit (two case-5 runs once differed by
3e-15 at iteration 1 and by 1e-6 from iteration 35, issue 24 item 7), so every reduction in
the model must run in an order fixed by the shapes, not by thread scheduling:

- the native Biot-Savart kernel (``_biot_savart.cc``) sums in an order fixed by the shapes,
  whatever worker claims which work item, so its results are also the same for any thread
  count (checked here with 1, 2 and 3 threads);
- the native BEMT root finder (``_bemt_root.cc``) solves each station on its own, a batch
  split statically across threads (checked with 1 and 2 threads);
- the pure-JAX kernel path leaves the threading to XLA: its CPU reductions, its Eigen
  matrix products and the LAPACK factorization of the lattice's influence matrix. Those split
  work by size and thread count, not by timing, as far as they are documented; the lattice
  test below runs that path twice to catch it if they do not.

Not covered (and not promised): a different thread count for XLA or OpenBLAS
(``XLA_FLAGS``, ``OPENBLAS_NUM_THREADS``), another machine or instruction set (the native code
is built with ``-march=native``), another jaxlib, float32. The native kernel's thread count
(``PROPROTOR_JAX_THREADS``, read by ``native_build.num_threads``) is fixed when a function is
traced, as an attribute of the compiled call; the tests set it before tracing and check the
attribute in the lowered program.

Quick: two lattice evaluations (value and gradient, 6 stations, 2 revolutions of 8 steps),
one per kernel path, about a minute on the 2-core machine, most of it compilation.
"""

import re

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import proprotor_jax as pj
from proprotor_jax.bemt import native as bemt_native
from proprotor_jax.uvlm import native
from proprotor_jax.uvlm.kernel import Segments, induced_velocity

NATIVE = pytest.mark.skipif(not native.available(),
                            reason=f"native kernel unavailable: {native.unavailable_reason()}")


def _threads_in(lowered_text):
    """The ``threads`` attributes of the native kernel calls in a lowered program."""
    return {int(t) for t in re.findall(r"threads = (\d+) : i64", lowered_text)}


def _bits_equal(a, b):
    leaves_a, leaves_b = jax.tree.leaves(a), jax.tree.leaves(b)
    return len(leaves_a) == len(leaves_b) and all(
        np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(leaves_a, leaves_b))


@NATIVE
def test_native_kernel_bits_do_not_depend_on_runs_or_thread_count(monkeypatch):
    """Forward and reverse (1 and 3 stacked cotangents) of a kernel call large enough for
    every work split the kernel makes (10 target chunks, 3 segment blocks): bitwise equal
    over repeated calls and over 1, 2 and 3 threads. The earlier kernel (segment cotangents
    in one array per worker, workers claiming targets dynamically) differed in the last bits
    in 10 of 10 repeated calls with 2 threads on the loaded 2-core machine."""
    rng = np.random.default_rng(0)
    n, m = 300, 1500
    points = jnp.asarray(rng.uniform(-0.3, 0.3, (n, 3)))
    a = rng.uniform(-0.3, 0.3, (m, 3))
    segs = Segments(jnp.asarray(a), jnp.asarray(a + rng.normal(0.0, 0.02, (m, 3))),
                    jnp.asarray(rng.normal(0.0, 0.1, m)), jnp.full(m, 1e-6))
    cts = jnp.asarray(rng.normal(size=(3, n, 3)))

    def run(p, s, w):
        v, vjp = jax.vjp(lambda p_, s_: induced_velocity(p_, s_, backend="native"), p, s)
        return v, vjp(w[0]), jax.vmap(vjp)(w)

    reference = None
    for threads in (1, 2, 3):
        monkeypatch.setenv("PROPROTOR_JAX_THREADS", str(threads))
        fn = jax.jit(lambda p, s, w: run(p, s, w))  # a new function: traced with this count
        assert _threads_in(fn.lower(points, segs, cts).as_text()) == {threads}
        first = fn(points, segs, cts)
        reference = first if reference is None else reference
        for _ in range(3):
            assert _bits_equal(fn(points, segs, cts), first), f"{threads} threads: runs differ"
        assert _bits_equal(first, reference), f"{threads} threads differ from 1 thread"


BASE = pj.baseline_design()


@pytest.mark.skipif(not bemt_native.available(), reason="native BEMT root finder unavailable")
def test_native_bemt_batch_bits_do_not_depend_on_runs_or_thread_count(monkeypatch):
    """The native BEMT root finder splits a batch of >= 256 stations statically across its
    threads and solves every station on its own (no sum across stations): a vmap over 24
    designs (480 stations, 2 workers) gives the same bits twice and with 1 or 2 threads,
    thrust and its chord gradient (implicit differentiation through the JAX residual)."""
    rotor = pj.rotor_from_design(BASE, num_stations=20)
    scales = jnp.linspace(0.8, 1.2, 24)

    def thrust(scale):
        scaled = eqx.tree_at(lambda r: r.chord, rotor, rotor.chord * scale)
        return pj.bemt.solve(scaled, v_inf=37.432, omega=BASE.omega).thrust

    reference = None
    for threads in (1, 2):
        monkeypatch.setenv("PROPROTOR_JAX_THREADS", str(threads))
        jax.clear_caches()  # pj.bemt.solve's compiled call is cached with the count it was traced with
        fn = jax.jit(jax.vmap(jax.value_and_grad(lambda s: thrust(s))))
        assert _threads_in(fn.lower(scales).as_text()) == {threads}
        first = fn(scales)
        reference = first if reference is None else reference
        assert _bits_equal(fn(scales), first), f"{threads} threads: runs differ"
        assert _bits_equal(first, reference), f"{threads} threads differ from 1 thread"


def _lattice_value_and_grad():
    """Mean last-revolution thrust of a 6-station rotor (2 revolutions of 8 steps, free wake)
    and its gradient w.r.t. the station chords, as one jitted function of the chords."""
    rotor = pj.rotor_from_design(BASE, num_stations=6)

    def thrust(chord):
        sim = pj.uvlm.simulate(rotor=eqx.tree_at(lambda r: r.chord, rotor, chord), v_inf=37.432,
                               omega=BASE.omega,
                               numerics=pj.uvlm.LatticeNumerics(num_revolutions=2, steps_per_revolution=8))
        return sim.mean_thrust_last_revolution

    return jax.jit(jax.value_and_grad(thrust)), rotor.chord


def _check_twice(expected_threads):
    # the kernel's thread count is baked in at trace time: drop any program traced before
    jax.clear_caches()
    fn, chord = _lattice_value_and_grad()
    assert _threads_in(fn.lower(chord).as_text()) == expected_threads
    first, second = fn(chord), fn(chord)
    assert np.isfinite(float(first[0])) and float(first[0]) > 0.0
    assert np.all(np.isfinite(np.asarray(first[1]))) and np.any(np.asarray(first[1]) != 0.0)
    assert _bits_equal(first, second), (
        f"value {float(first[0])!r} vs {float(second[0])!r}, "
        f"max gradient difference {float(jnp.max(jnp.abs(first[1] - second[1]))):.3e}")


@NATIVE
def test_lattice_value_and_gradient_bitwise_with_native_kernel(monkeypatch):
    monkeypatch.setenv("PROPROTOR_JAX_THREADS", "2")
    _check_twice({2})


def test_lattice_value_and_gradient_bitwise_with_jax_kernel(monkeypatch):
    """The pure-JAX kernel path (what a GPU runs), with XLA's own threaded CPU code."""
    monkeypatch.setattr(native, "available", lambda: False)
    _check_twice(set())
