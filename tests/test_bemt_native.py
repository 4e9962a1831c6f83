"""The native BEMT root finder (bemt/_bemt_root.cc) against the JAX root finder (root.py).

Both solve the same residual: the roots must agree to round-off in every operating regime
the solver handles (propeller, high pitch with roots outside the first quadrant, hover,
reverse flow, turbine, parked, each tip-loss model, skin-friction and Mach corrections,
single- and few-row polars, stations without a bracket), under vmap too, and the implicit
derivatives (always from the JAX residual) must be unchanged."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import proprotor_jax as pj
from proprotor_jax import bemt
from proprotor_jax.bemt import native

pytestmark = pytest.mark.skipif(not native.available(), reason=f"native root finder: {native.unavailable_reason()}")

BASE = pj.rotor_from_design(pj.baseline_design())


def with_polar(polar, rotor=BASE, twist=None):
    return pj.Rotor(rotor.radii, rotor.chord, rotor.twist if twist is None else twist, rotor.hub_radius,
                    rotor.tip_radius, rotor.num_blades, polar=polar)


def tensor_polar(polar):
    """The same table under the "tensor" rule between Reynolds rows."""
    return pj.Polar(polar.alpha, polar.cl_table, polar.cd_table, reynolds=10 ** np.asarray(polar.log10_reynolds),
                    name="tensor", reynolds_interpolation="tensor")


def rows(idx):
    p = BASE.polar
    re = 10 ** np.asarray(p.log10_reynolds)
    if len(idx) == 1:
        return pj.Polar(p.alpha, np.asarray(p.cl_table)[idx[0]], np.asarray(p.cd_table)[idx[0]], name="one row")
    idx = list(idx)
    return pj.Polar(p.alpha, np.asarray(p.cl_table)[idx], np.asarray(p.cd_table)[idx], reynolds=re[idx],
                    name="rows")


def both(call):
    """(jax solution, native solution) of ``call(root_finder)``."""
    return call("jax"), call("native")


CASES = {
    "cruise": lambda rf: bemt.solve(BASE, 37.43, 733.0, root_finder=rf),
    "high advance ratio": lambda rf: bemt.solve(BASE, 90.0, 400.0, root_finder=rf),
    "hover": lambda rf: bemt.solve(BASE, 0.0, 733.0, root_finder=rf),
    "reverse flow": lambda rf: bemt.solve(BASE, -8.0, 733.0, root_finder=rf),
    "windmill (negative thrust)": lambda rf: bemt.solve(BASE, 60.0, 150.0, root_finder=rf),
    "turbine": lambda rf: bemt.solve(with_polar(BASE.polar, twist=jnp.full(20, 0.05)), 10.0, 300.0,
                                     turbine=True, root_finder=rf),
    "parked": lambda rf: bemt.solve_inflow(BASE, jnp.full(20, 20.0), jnp.zeros(20), omega=1.0, v_inf=20.0,
                                           root_finder=rf),
    "tip loss only": lambda rf: bemt.solve(BASE, 37.43, 733.0, tip_loss="prandtl_tip", root_finder=rf),
    "no loss": lambda rf: bemt.solve(BASE, 37.43, 733.0, tip_loss=False, root_finder=rf),
    "skin friction and Mach": lambda rf: bemt.solve(BASE, 37.43, 733.0, mach_correction=True,
                                                    reynolds_correction=bemt.turbulent_skin_friction(2e5),
                                                    root_finder=rf),
    "pitch 25 deg": lambda rf: bemt.solve(BASE, 37.43, 733.0, pitch=np.deg2rad(25.0), root_finder=rf),
    "one-row polar": lambda rf: bemt.solve(with_polar(rows([3])), 37.43, 733.0, root_finder=rf),
    "two-row polar": lambda rf: bemt.solve(with_polar(rows([2, 5])), 37.43, 733.0, root_finder=rf),
    "three-row polar": lambda rf: bemt.solve(with_polar(rows([1, 3, 6])), 37.43, 733.0, root_finder=rf),
    "tensor rule, cruise": lambda rf: bemt.solve(with_polar(tensor_polar(BASE.polar)), 37.43, 733.0, root_finder=rf),
    "tensor rule, hover": lambda rf: bemt.solve(with_polar(tensor_polar(BASE.polar)), 0.0, 500.0, root_finder=rf),
    "tensor rule, two rows": lambda rf: bemt.solve(with_polar(tensor_polar(rows([2, 5]))), 37.43, 733.0,
                                                   root_finder=rf),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_native_roots_equal_the_jax_roots(name):
    a, b = both(CASES[name])
    dphi = float(jnp.max(jnp.abs(a.phi - b.phi)))
    print(f"{name}: max |phi_native - phi_jax| = {dphi:.1e}, converged {int(jnp.sum(a.converged))}/20, "
          f"T {float(a.thrust):.6f} vs {float(b.thrust):.6f}")
    np.testing.assert_array_equal(np.asarray(a.converged), np.asarray(b.converged))
    assert dphi <= 1e-12
    assert abs(float(a.thrust - b.thrust)) <= 1e-10 * max(1.0, abs(float(a.thrust)))
    assert abs(float(a.torque - b.torque)) <= 1e-10 * max(1.0, abs(float(a.torque)))


def test_station_without_a_bracket_falls_back_alike():
    """A lift-free section in hover has no root away from phi = 0 (R = sign(phi) in every
    sampled quadrant): both paths flag every station and return the same sampled angle of
    least |R|."""
    p = BASE.polar
    shape = p.cl_table.shape
    polar = pj.Polar(p.alpha, np.zeros(shape), np.full(shape, 0.01), reynolds=10 ** np.asarray(p.log10_reynolds))
    a, b = both(lambda rf: bemt.solve(with_polar(polar), 0.0, 733.0, root_finder=rf))
    assert not bool(jnp.any(a.converged)) and not bool(jnp.any(b.converged))
    np.testing.assert_allclose(np.asarray(b.phi), np.asarray(a.phi), atol=1e-12)


def test_vmap_and_gradients_are_those_of_the_jax_path():
    rng = np.random.default_rng(1)
    chords = jnp.asarray(np.asarray(BASE.chord) * (1 + 0.2 * rng.uniform(-1, 1, (5, 20))))
    twists = jnp.asarray(np.asarray(BASE.twist) + np.deg2rad(3) * rng.uniform(-1, 1, (5, 20)))

    def metrics(rf):
        def f(c, t, omega):
            rotor = pj.Rotor(BASE.radii, c, t, BASE.hub_radius, BASE.tip_radius, 3, polar=BASE.polar)
            sol = bemt.solve(rotor, 37.43, omega, root_finder=rf)
            return jnp.stack([sol.efficiency, sol.thrust])
        return f

    omegas = jnp.linspace(650.0, 800.0, 5)
    va = jax.jit(jax.vmap(metrics("jax")))(chords, twists, omegas)
    vb = jax.jit(jax.vmap(metrics("native")))(chords, twists, omegas)
    single = jnp.stack([jax.jit(metrics("native"))(c, t, o) for c, t, o in zip(chords, twists, omegas)])
    np.testing.assert_allclose(np.asarray(vb), np.asarray(va), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(vb), np.asarray(single), rtol=1e-13)
    jac = lambda rf: jax.jit(jax.vmap(jax.jacrev(metrics(rf), argnums=(0, 1, 2))))(chords, twists, omegas)  # noqa: E731
    for ga, gb in zip(jac("jax"), jac("native")):
        scale = float(jnp.max(jnp.abs(ga)))
        assert float(jnp.max(jnp.abs(ga - gb))) <= 1e-10 * scale


def test_root_finder_argument_is_checked():
    with pytest.raises(ValueError, match="root_finder"):
        bemt.solve(BASE, 37.43, 733.0, root_finder="brent")
    per_station = pj.Rotor(BASE.radii, BASE.chord, BASE.twist, BASE.hub_radius, BASE.tip_radius, 3,
                           polar=tuple([BASE.polar] * 20))
    with pytest.raises(ValueError, match="root_finder"):
        bemt.solve(per_station, 37.43, 733.0, root_finder="native")
    # "auto" falls back to the JAX path for per-station polars
    auto = bemt.solve(per_station, 37.43, 733.0)
    ref = bemt.solve(BASE, 37.43, 733.0, root_finder="jax")
    assert abs(float(auto.thrust - ref.thrust)) < 1e-10
