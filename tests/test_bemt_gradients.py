"""Reverse-mode BEMT gradients vs central finite differences (step-size study), on the study's
baseline rotor (20 stations, NACA 0012 Re-dependent polar) at V = 37.432 m/s, omega = 733.04
rad/s, computed through vmap over a batch of operating points that includes that point.
Budget: ~30 s (one gradient compile; the finite differences call the solver eagerly and reuse
its compiled core)."""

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
SPEEDS = np.array([V_INF, 20.0, 50.0])  # the baseline point first
OMEGAS = np.array([OMEGA, 900.0, 600.0])
NAMES = ("chord", "twist", "radii", "omega", "v_inf")
GROUPS = {"thrust": slice(0, 1), "torque": slice(1, 2), "efficiency": slice(2, 3),
          "Np": slice(3, 23), "Tp": slice(23, 43)}


def _outputs(chord, twist, radii, omega, v_inf):
    rotor = pj.Rotor(radii, chord, twist, BASE.hub_radius, BASE.tip_radius, BASE.num_blades,
                     polar=BASE.polar)
    sol = bemt.solve(rotor, v_inf, omega)
    return jnp.concatenate([jnp.stack([sol.thrust, sol.torque, sol.efficiency]), sol.Np, sol.Tp])


def test_gradients_vs_finite_differences():
    batched_jac = jax.jit(jax.vmap(jax.jacrev(_outputs, argnums=(0, 1, 2, 3, 4)),
                                   in_axes=(None, None, None, 0, 0)))
    jacs = batched_jac(BASE.chord, BASE.twist, BASE.radii, jnp.asarray(OMEGAS),
                       jnp.asarray(SPEEDS))
    rng = np.random.default_rng(3)
    spacing = float(BASE.radii[1] - BASE.radii[0])
    directions = [np.asarray(BASE.chord) * rng.uniform(-1, 1, 20),  # relative chord changes
                  np.deg2rad(1.0) * rng.uniform(-1, 1, 20),
                  0.2 * spacing * rng.uniform(-1, 1, 20)]  # radii keep their order
    worst = {}
    for k, (v, om) in enumerate(zip(SPEEDS, OMEGAS)):
        x0 = [np.asarray(BASE.chord), np.asarray(BASE.twist), np.asarray(BASE.radii), om, v]
        assert bool(np.all(bemt.solve(BASE, v, om).converged))
        for i, name in enumerate(NAMES):
            if k > 0 and i < 3:
                groups = {"thrust": GROUPS["thrust"], "efficiency": GROUPS["efficiency"]}
            else:
                groups = GROUPS  # every output on the baseline point; thrust, eta elsewhere
            d = directions[i] if i < 3 else np.asarray(x0[i])
            jac = np.asarray(jacs[i][k])
            exact = jac @ d if i < 3 else jac * d

            def along(x, i=i, x0=x0):
                args = list(x0)
                args[i] = x
                return np.asarray(_outputs(*[jnp.asarray(a) for a in args]))

            study = central_difference_study(along, np.asarray(x0[i]), d, steps=STEPS)
            for group, sl in groups.items():
                errs = assert_gradient_matches(exact[sl], [(h, df[sl]) for h, df in study],
                                               rtol=1e-6, label=f"point {k}: d{group}/d{name}")
                best = min(e for _, e in errs)
                worst[(k, group, name)] = best
                # the comparison is meaningful: the error falls from the largest step before
                # round-off takes over, or it is already at the FD noise floor at the largest
                # step (1e-8: a twist derivative of eta is nearly linear, and 1e-15 noise in eta
                # over h = 1e-3 is ~1e-9..1e-8 relative, which then sets the level)
                assert min(e for _, e in errs[1:4]) < errs[0][1] or errs[0][1] < 1e-8
    key = max(worst, key=worst.get)
    print(f"max best-step relative gradient error: {worst[key]:.2e} (point {key[0]}, "
          f"d{key[1]}/d{key[2]}); {len(worst)} pairs")
