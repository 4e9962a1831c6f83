"""Reverse-mode BEMT gradients vs central finite differences (step-size study), on the study's
baseline rotor (20 stations, NACA 0012 Re-dependent polar) at V = 37.432 m/s, omega = 733.04
rad/s; and the same through vmap over operating points. Budget: ~40 s (two gradient compiles;
finite differences reuse the eagerly called, already compiled solver core)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from conftest import assert_gradient_matches, central_difference_study

import proprotor_jax as pj
from proprotor_jax import bemt

V_INF, OMEGA = 37.432, 733.04
BASE = pj.rotor_from_design(pj.baseline_design())
STEPS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)


def _rotor(chord, twist, radii):
    return pj.Rotor(radii, chord, twist, BASE.hub_radius, BASE.tip_radius, BASE.num_blades,
                    polar=BASE.polar)


def _outputs(chord, twist, radii, omega, v_inf):
    sol = bemt.solve(_rotor(chord, twist, radii), v_inf, omega)
    return jnp.concatenate([jnp.stack([sol.thrust, sol.torque, sol.efficiency]), sol.Np, sol.Tp])


GROUPS = {"thrust": slice(0, 1), "torque": slice(1, 2), "efficiency": slice(2, 3),
          "Np": slice(3, 23), "Tp": slice(23, 43)}


def test_gradients_vs_finite_differences():
    x0 = [BASE.chord, BASE.twist, BASE.radii, jnp.asarray(OMEGA), jnp.asarray(V_INF)]
    names = ["chord", "twist", "radii", "omega", "v_inf"]
    value = _outputs  # eager: reuses the solver core compiled for the default options
    jac = jax.jit(jax.jacrev(_outputs, argnums=(0, 1, 2, 3, 4)))(*x0)
    sol = bemt.solve(BASE, V_INF, OMEGA)
    assert bool(np.all(sol.converged))
    rng = np.random.default_rng(3)
    # directions scaled to each input (relative perturbations); radii keep their order
    spacing = float(BASE.radii[1] - BASE.radii[0])
    directions = [np.asarray(BASE.chord) * rng.uniform(-1, 1, 20),
                  np.deg2rad(1.0) * rng.uniform(-1, 1, 20),
                  0.2 * spacing * rng.uniform(-1, 1, 20), np.asarray(OMEGA), np.asarray(V_INF)]
    worst = 0.0
    for i, (name, d) in enumerate(zip(names, directions)):
        exact = np.tensordot(np.asarray(jac[i]), d, axes=d.ndim) if d.ndim else np.asarray(jac[i]) * d

        def along(x, i=i):
            args = list(x0)
            args[i] = jnp.asarray(x)
            return value(*args)

        study = central_difference_study(along, np.asarray(x0[i]), d, steps=STEPS)
        for group, sl in GROUPS.items():
            errs = assert_gradient_matches(exact[sl], [(h, df[sl]) for h, df in study], rtol=1e-6,
                                           label=f"d{group}/d{name}")
            best = min(e for _, e in errs)
            worst = max(worst, best)
            # the comparison is meaningful: the error falls from the largest step before
            # round-off takes over
            assert min(e for _, e in errs[1:4]) < errs[0][1] or errs[0][1] < 1e-9
    print(f"max best-step relative gradient error over all pairs: {worst:.2e}")


def test_gradients_through_vmap():
    speeds = jnp.asarray([20.0, 37.432, 50.0])
    omegas = jnp.asarray([900.0, 733.04, 600.0])

    def thrust_eff(chord, v, om):
        sol = bemt.solve(_rotor(chord, BASE.twist, BASE.radii), v, om)
        return jnp.stack([sol.thrust, sol.efficiency])

    batched_jac = jax.jit(jax.vmap(jax.jacrev(thrust_eff, argnums=(0, 1, 2)), in_axes=(None, 0, 0)))
    jc, jv, jo = batched_jac(BASE.chord, speeds, omegas)
    def batched_value(chord, vs, oms):  # eager per point: reuses the compiled solver core
        return np.stack([np.asarray(thrust_eff(chord, v, o)) for v, o in zip(vs, oms)])

    d = np.asarray(BASE.chord) * np.random.default_rng(5).uniform(-1, 1, 20)
    study = central_difference_study(lambda c: batched_value(jnp.asarray(c), speeds, omegas),
                                     np.asarray(BASE.chord), d, steps=STEPS)
    exact = np.asarray(jc) @ d  # (3, 2)
    for k in range(3):
        for j, name in enumerate(("thrust", "efficiency")):
            assert_gradient_matches(exact[k, j], [(h, df[k, j]) for h, df in study], rtol=1e-6,
                                    label=f"vmap point {k}: d{name}/dchord")
    # omega and v_inf derivatives per point
    for arg, jd, name in ((omegas, jo, "omega"), (speeds, jv, "v_inf")):
        def f(x, name=name):
            x = jnp.asarray(x)
            return batched_value(BASE.chord, x if name == "v_inf" else speeds,
                                 x if name == "omega" else omegas)
        study = central_difference_study(f, np.asarray(arg), np.asarray(arg) * 1e-2, steps=STEPS)
        exact = np.asarray(jd) * np.asarray(arg)[:, None] * 1e-2
        for k in range(3):
            assert_gradient_matches(exact[k], [(h, df[k]) for h, df in study], rtol=1e-6,
                                    label=f"vmap point {k}: d(thrust, eta)/d{name}")
