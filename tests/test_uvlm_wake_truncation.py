"""A truncated wake (``max_wake_rows``): exact reverse-mode gradients of the last-revolution
thrust and torque vs central finite differences, in cruise and in hover.

Coarse configuration (6 stations, 2 chordwise panels, 2 revolutions of 8 steps, half a
revolution of initial wake, all corrections): the wake would grow to 20 ring rows, and is held
at its 6 newest from the third step on, so most of the run sheds and drops a row per step. One
forward and one reverse compilation per condition (about a minute each on the loaded 2-core
machine). Step study h = 1e-3 .. 1e-7 of a direction scaled by |x|.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import assert_gradient_matches, central_difference_study

import proprotor_jax as pj

BASE = pj.baseline_design()
CHORD = np.asarray(BASE.chord_cp) * np.array([0.8, 0.95, 1.05, 1.1, 1.0, 0.85])
X0 = np.concatenate([[float(BASE.omega)], CHORD, np.asarray(BASE.twist_cp)])
KEEP = 6
STEPS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)


def _loads(v_inf, max_wake_rows):
    def f(x):
        d = pj.Design(omega=x[0], chord_cp=x[1:7], twist_cp=x[7:13], cp_radii=BASE.cp_radii)
        rotor = pj.rotor_from_design(d, num_stations=6)
        numerics = pj.uvlm.LatticeNumerics(num_revolutions=2, steps_per_revolution=8, num_chord=2,
                                           initial_wake_revolutions=0.5, wake_chunks=1,
                                           max_wake_rows=max_wake_rows)
        sim = pj.uvlm.simulate(rotor=rotor, v_inf=v_inf, omega=d.omega, numerics=numerics)
        return jnp.stack([sim.mean_thrust_last_revolution, sim.mean_torque_last_revolution])
    return f


@pytest.mark.parametrize("v_inf", [37.432, 0.0], ids=["cruise", "hover"])
def test_truncated_wake_gradients_match_central_differences(v_inf):
    f = _loads(v_inf, KEEP)
    fj = jax.jit(f)
    # the truncation is active: the loads differ from those of the full 20-row wake
    full = np.asarray(jax.jit(_loads(v_inf, None))(jnp.asarray(X0)))
    trunc = np.asarray(fj(jnp.asarray(X0)))
    assert np.all(np.abs(trunc / full - 1.0) > 1e-4), (trunc, full)
    vjp = jax.jit(lambda x, ct: jax.vjp(f, x)[1](ct)[0])
    grads = [np.asarray(vjp(jnp.asarray(X0), jnp.asarray(ct))) for ct in ([1.0, 0.0], [0.0, 1.0])]
    dirs = {"rpm": np.eye(13)[0], "chord_cp[2]": np.eye(13)[3], "twist_cp[4]": np.eye(13)[11],
            "all 13": np.random.default_rng(11).normal(size=13)}
    for name, d in dirs.items():
        d = d * np.abs(X0)
        exact = np.array([g @ d for g in grads])
        errors = assert_gradient_matches(exact, central_difference_study(fj, X0, d, steps=STEPS), rtol=1e-6,
                                         label=f"{v_inf} m/s, thrust/torque along {name}")
        # the comparison means something: the error falls from the largest step (truncation
        # error of the difference) to the best one before round-off takes over
        best = min(e for _, e in errors)
        assert errors[0][1] > 10.0 * best, errors
