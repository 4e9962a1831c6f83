"""Exact reverse-mode gradients of UVLM thrust and torque vs central finite differences.

Coarse configuration (6 stations, 1 revolution of 8 steps, free wake, all corrections): one
forward and one reverse compilation each, thrust/torque about 20 s and the last-revolution
OASPL through the unsteady F1A path (proprotor_jax.acoustics.unsteady_rotor_oaspl, as
problem.analyze uses it for the UVLM model) about 30 s on 2 cores. The paper-size checks are
slow. Chord control points are perturbed away from ties (PCHIP is one-sided at equal values).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import assert_gradient_matches, central_difference_study

import proprotor_jax as pj
from proprotor_jax.settings import STUDY_MICROPHONE

BASE = pj.baseline_design()
CHORD = np.asarray(BASE.chord_cp) * np.array([0.8, 0.95, 1.05, 1.1, 1.0, 0.85])


def _case6_wing(num_span=6, num_chord=2):
    """The study's case-6 wing (docs/theory.md §1: span 2 R, chord 0.919 R, 5 deg, on the -y side),
    coarsely paneled."""
    rt = float(BASE.cp_radii[-1])
    return pj.uvlm.Wing.rectangle(span=2 * rt, chord=0.919 * rt, incidence=np.deg2rad(5.0),
                                  tip_leading_edge=(rt / 4, 0.0, 0.0), side=-1, num_span=num_span,
                                  num_chord=num_chord)


def _make(num_stations, revs, spr, wing=None, **numerics):
    numerics = pj.uvlm.LatticeNumerics(num_revolutions=revs, steps_per_revolution=spr, **numerics)

    def f(x):
        d = pj.Design(omega=x[0], chord_cp=x[1:7], twist_cp=x[7:13], cp_radii=BASE.cp_radii)
        rotor = pj.rotor_from_design(d, num_stations=num_stations)
        sim = pj.uvlm.simulate(rotor=rotor, wing=wing, v_inf=37.432, omega=d.omega, numerics=numerics)
        return jnp.stack([sim.mean_thrust_last_revolution, sim.mean_torque_last_revolution])
    return f


#: directions of the FD step studies (scaled by |x0|): every variable at once along a seeded
#: random direction, and single variables of each kind
DIRECTIONS = {"rpm": np.eye(13)[0], "chord_cp[2]": np.eye(13)[3], "twist_cp[4]": np.eye(13)[11],
              "all 13": np.random.default_rng(7).normal(size=13)}
#: the variants of the base path (wing, strip spacing, smoothed convection) check the rpm and the
#: random direction through all 13 variables: the single chord and twist entries add nothing the
#: base test does not check, at 6 more forward runs each
VARIANT_DIRECTIONS = ("rpm", "all 13")


def _check(f, rtol, steps, directions=tuple(DIRECTIONS)):
    x0 = np.concatenate([[float(BASE.omega)], CHORD, np.asarray(BASE.twist_cp)])
    fj = jax.jit(f)
    vjp = jax.jit(lambda x, ct: jax.vjp(f, x)[1](ct)[0])
    grads = [np.asarray(vjp(jnp.asarray(x0), jnp.asarray(ct))) for ct in ([1.0, 0.0], [0.0, 1.0])]
    scale = np.abs(x0)
    for name in directions:
        d = DIRECTIONS[name] * scale
        exact = np.array([g @ d for g in grads])
        study = central_difference_study(fj, x0, d, steps=steps)
        assert_gradient_matches(exact, study, rtol=rtol, label=f"thrust/torque along {name}")


def test_gradients_coarse_free_wake():
    _check(_make(6, 1, 8, wake_chunks=1, initial_wake_revolutions=0.5), 1e-5, (1e-4, 1e-5, 1e-6))


@pytest.mark.slow
def test_gradients_paper_size():
    _check(_make(20, 3, 20), 1e-5, (1e-5, 1e-6))


def test_gradients_coarse_free_wake_with_wing():
    """Case 6's path: rotor and wing solved together (no blade symmetry, wing wake, coupling
    blocks per step)."""
    _check(_make(6, 1, 8, wake_chunks=1, initial_wake_revolutions=0.5, wing=_case6_wing()), 1e-5,
           (1e-4, 1e-5, 1e-6), VARIANT_DIRECTIONS)


@pytest.mark.slow  # two forward and two reverse compilations per variant, for an option that is off by default
@pytest.mark.parametrize("wing", [None, True], ids=["rotor", "wing"])
def test_checkpointed_steps_give_the_values_and_gradients_of_stored_steps(wing):
    """LatticeNumerics(checkpoint_steps=True) (the reverse pass recomputes each time step from
    its carry), on a coarse rotor and on case 6's path: the same values to the bit and the same reverse-mode gradients to
    rounding as the stored steps, whose gradients the FD studies above check."""
    x0 = jnp.asarray(np.concatenate([[float(BASE.omega)], CHORD, np.asarray(BASE.twist_cp)]))
    out = {}
    for checkpoint in (False, True):
        f = _make(4, 1, 6, wake_chunks=1, initial_wake_revolutions=0.5,
                  wing=_case6_wing(4, 1) if wing else None, checkpoint_steps=checkpoint)
        value, vjp = jax.vjp(f, x0)
        out[checkpoint] = (np.asarray(value), np.stack([np.asarray(vjp(jnp.asarray(ct))[0])
                                                        for ct in ([1.0, 0.0], [0.0, 1.0])]))
    np.testing.assert_array_equal(out[True][0], out[False][0])
    np.testing.assert_allclose(out[True][1], out[False][1], rtol=1e-11, atol=0.0)
    with pytest.raises(ValueError, match="checkpoint_steps"):
        pj.uvlm.LatticeNumerics(checkpoint_steps="yes")


def _make_oaspl(num_stations, revs, spr, wing=None, **numerics):
    from proprotor_jax.acoustics import unsteady_rotor_oaspl

    air = pj.Atmosphere()
    numerics = pj.uvlm.LatticeNumerics(num_revolutions=revs, steps_per_revolution=spr, **numerics)

    def f(x):
        d = pj.Design(omega=x[0], chord_cp=x[1:7], twist_cp=x[7:13], cp_radii=BASE.cp_radii)
        rotor = pj.rotor_from_design(d, num_stations=num_stations)
        sim = pj.uvlm.simulate(rotor=rotor, wing=wing, v_inf=37.432, omega=d.omega, air=air, numerics=numerics)
        np_t, tp_t = sim.last_revolution_loads()
        return unsteady_rotor_oaspl(rotor, np_t, tp_t, d.omega, 37.432, jnp.asarray(STUDY_MICROPHONE),
                                    air=air, observer_moves_with_rotor=True)
    return f


def _check_oaspl(f, rtol, steps, directions=("rpm", "chord_cp[2]", "twist_cp[4]")):
    x0 = np.concatenate([[float(BASE.omega)], CHORD, np.asarray(BASE.twist_cp)])
    fj = jax.jit(f)
    grad = np.asarray(jax.jit(jax.grad(f))(jnp.asarray(x0)))
    scale = np.abs(x0)
    for name in directions:
        d = DIRECTIONS[name] * scale
        study = central_difference_study(fj, x0, d, steps=steps)
        assert_gradient_matches(grad @ d, study, rtol=rtol, label=f"last-revolution OASPL along {name}")


def test_oaspl_gradient_coarse_free_wake():
    _check_oaspl(_make_oaspl(6, 1, 8, wake_chunks=1, initial_wake_revolutions=0.5), 1e-5, (1e-4, 1e-5, 1e-6))


@pytest.mark.parametrize("wake_velocity", [pytest.param("full", marks=pytest.mark.slow), "axial"])
def test_oaspl_gradient_coarse_free_wake_with_wing(wake_velocity):
    """Case 6's acoustic path, with the axial wake convection that experiments/case6.toml uses
    and (slow: the acoustic chain after the loads is the same, and the full convection's
    gradients with the wing are checked on thrust and torque above) the full convection."""
    _check_oaspl(_make_oaspl(6, 1, 8, wake_chunks=1, initial_wake_revolutions=0.5, wing=_case6_wing(),
                             wake_velocity=wake_velocity), 1e-5, (1e-4, 1e-5, 1e-6), VARIANT_DIRECTIONS)


@pytest.mark.slow
def test_oaspl_gradient_paper_size():
    _check_oaspl(_make_oaspl(20, 3, 20), 1e-5, (1e-5, 1e-6))


def test_gradients_coarse_free_wake_tip_clustered_strips():
    # strips clustered at the tip, one per station: chord and twist reach the strips by linear
    # interpolation between stations and the loads return to the stations by overlap
    _check(_make(6, 1, 8, wake_chunks=1, initial_wake_revolutions=0.5, span_spacing="tip_cosine",
                 span_strips=6), 1e-5, (1e-4, 1e-5, 1e-6), VARIANT_DIRECTIONS)


def test_gradients_coarse_free_wake_smoothed_convection():
    # the free wake convected in a smoothed field (convection_core_radius), loads with the own cores
    _check(_make(6, 1, 8, wake_chunks=1, initial_wake_revolutions=0.5, span_spacing="tip_cosine",
                 span_strips=6, convection_core_radius=0.003), 1e-5, (1e-4, 1e-5, 1e-6), VARIANT_DIRECTIONS)


@pytest.mark.slow
def test_derivatives_smooth_on_fine_tip_strips():
    """40 tip-clustered strips at paper size (3 revolutions of 20 steps, 8 chordwise panels):
    with the wake's convection smoothed at 0.03 R_tip the exact rpm and tip-twist derivatives of
    thrust and torque match central differences (docs/studies.md, "The lattice mesh"; without
    the smoothing they differ by about 1 % at the case-2 optimum, smoothed at 0.01 R_tip the
    tip twist's still by 1-6 %)."""
    f = _make(40, 3, 20, num_chord=8, span_spacing="tip_cosine", span_strips=40,
              convection_core_radius=0.03 * float(BASE.cp_radii[-1]))
    x0 = np.concatenate([[float(BASE.omega)], CHORD, np.asarray(BASE.twist_cp)])
    fj = jax.jit(f)
    vjp = jax.jit(lambda x, ct: jax.vjp(f, x)[1](ct)[0])
    grads = [np.asarray(vjp(jnp.asarray(x0), jnp.asarray(ct))) for ct in ([1.0, 0.0], [0.0, 1.0])]
    for name, k in (("rpm", 0), ("twist_cp[5]", 12)):
        d = np.eye(13)[k] * abs(x0[k])
        study = central_difference_study(fj, x0, d, steps=(1e-4, 1e-5))
        assert_gradient_matches(np.array([g @ d for g in grads]), study, rtol=1e-5,
                                label=f"thrust/torque along {name}")
