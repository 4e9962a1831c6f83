"""Rotor-level acoustics in the problem's frame: invariances, gradients, bad input, batches of
observers, unsteady loads, metrics and the directivity plot."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import assert_gradient_matches, central_difference_study

import proprotor_jax as pj
from proprotor_jax import acoustics as ac
from proprotor_jax.geometry import HUB_RADIUS, TIP_RADIUS

# budget: ~45 s on 2 cores (about five compiles of the rotor pipeline)

MIC = np.array([4.3456, 2.2735, 2.7095])  # the study's microphone, rotor frame [m]
V_INF = 37.432
AIR = pj.Atmosphere()


def _setup():
    design = pj.baseline_design()
    rotor = pj.rotor_from_design(design, num_stations=20)
    s = (np.asarray(rotor.radii) - HUB_RADIUS) / (TIP_RADIUS - HUB_RADIUS)
    # smooth loads shaped like the baseline's BEMT loads (N/m): zero-ish at hub and tip
    Np = 600.0 * s * np.sqrt(1.0 - s**2 + 0.02) + 40.0
    Tp = 90.0 * np.sqrt(s + 0.05) * np.sqrt(1.0 - s**2 + 0.02)
    return rotor, jnp.asarray(Np), jnp.asarray(Tp), float(design.omega)


ROTOR, NP, TP, OMEGA = _setup()


def _hist(observer=MIC, moves=True, **kw):
    return ac.steady_rotor_noise(ROTOR, NP, TP, OMEGA, V_INF, observer, moves, AIR, **kw)


# --- invariances ---------------------------------------------------------------------------

def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def test_frame_invariance_rotation_about_axis_and_start_azimuth():
    base = _hist()
    level = float(ac.oaspl(base))
    az0 = 2 * np.pi * np.arange(3) / 3
    diffs = {}
    for alpha in (0.3, 1.7, -2.4):
        # rotating the observer by alpha about +x equals turning every blade start back by alpha
        # (azimuths are measured in the sense of rotation, about -x)
        h = _hist(observer=_rot_x(alpha) @ MIC, blade_azimuths=az0 - alpha)
        diffs[f"rotate {alpha:+.1f} rad"] = abs(float(ac.oaspl(h)) - level)
        np.testing.assert_allclose(h.p, base.p, rtol=0, atol=1e-10 * float(jnp.ptp(base.p)))
    for k in (1, 2):  # relabelling the blades
        h = _hist(blade_azimuths=az0 + 2 * np.pi * k / 3)
        diffs[f"relabel +{k}"] = abs(float(ac.oaspl(h)) - level)
    # a start-azimuth change alone only shifts the signal in time: equal up to discretization
    shift = abs(float(ac.oaspl(_hist(blade_azimuths=az0 + 0.4))) - level)
    print("frame invariance |dOASPL| [dB]: " + ", ".join(f"{k}: {v:.1e}" for k, v in diffs.items())
          + f"; start azimuth +0.4 rad alone (time shift): {shift:.1e}")
    assert max(diffs.values()) < 1e-10
    assert shift < 1e-3


def test_invariance_under_a_rigid_rotation_of_everything():
    """Rotate the rotor axis, the flight velocity and the observer by one 3-D rotation."""
    a, b = 0.7, -1.1
    q = _rot_x(a) @ np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])

    @jax.jit
    def level(axis_map, velocity, x0):
        tau = jnp.arange(128) * (2.0 * 2 * np.pi / OMEGA / 127)
        loads = ac.fluid_loads_from_blade_loads(NP, TP, thrust_direction_x=-1.0)
        se = ac.rotor_source_elements(ROTOR.radii, ROTOR.segment_lengths(), 0.08217849 * ROTOR.chord**2,
                                      loads, OMEGA, tau, jnp.asarray(2 * np.pi * np.arange(3) / 3),
                                      sense=-1, hub_velocity=velocity, axis_map=axis_map)
        obs = ac.ConstantVelocityObserver(x0, velocity)
        t, pt, pl, _ = ac.f1a(se, obs, AIR.density, AIR.speed_of_sound)
        _, ptc, plc, _ = ac.combine(t, pt, pl, 2 * np.pi / OMEGA, 128)
        return ac.oaspl(ptc + plc)

    v = np.array([-V_INF, 0.0, 0.0])
    l0 = float(level(jnp.eye(3), jnp.asarray(v), jnp.asarray(MIC)))
    l1 = float(level(jnp.asarray(q), jnp.asarray(q @ v), jnp.asarray(q @ MIC)))
    l_api = float(ac.oaspl(_hist()))
    print(f"rigid 3-D rotation: |dOASPL| = {abs(l1 - l0):.1e} dB; generic pipeline vs API {abs(l0 - l_api):.1e} dB")
    assert abs(l1 - l0) < 1e-10
    assert abs(l0 - l_api) < 1e-10


# --- gradients -----------------------------------------------------------------------------

def _oaspl_of(p):
    rotor = pj.Rotor(p["radii"], p["chord"], ROTOR.twist, HUB_RADIUS, TIP_RADIUS, 3)
    return ac.rotor_oaspl(rotor, p["Np"], p["Tp"], p["omega"], p["v_inf"], p["observer"], AIR)


_VALUE = jax.jit(eqx.debug.assert_max_traces(lambda p: _oaspl_of(p), max_traces=1))


def _p0():
    p0 = {"Np": NP, "Tp": TP, "radii": ROTOR.radii, "chord": ROTOR.chord, "omega": jnp.asarray(OMEGA),
          "v_inf": jnp.asarray(V_INF), "observer": jnp.asarray(MIC)}
    return {k: jnp.asarray(np.asarray(v, dtype=np.float64)) for k, v in p0.items()}  # strong dtypes


def test_gradients_match_central_differences():
    p0 = _p0()
    value = _VALUE  # FD calls (and the jit error test) never retrace it
    grad = jax.jit(jax.grad(_oaspl_of))(p0)
    rng = np.random.default_rng(3)
    results = {}
    for name in p0:
        x = np.asarray(p0[name])
        # relative perturbation direction (radii: uniform-ish so they stay ordered)
        direction = x * (1.0 + 0.3 * rng.uniform(-1, 1, size=x.shape)) if x.ndim else np.asarray(x)
        exact = float(np.sum(np.asarray(grad[name]) * direction))
        fun = lambda s, name=name, d=direction: float(value({**p0, name: jnp.asarray(np.asarray(p0[name]) + s * d)}))  # noqa: E731
        study = central_difference_study(fun, 0.0, 1.0, steps=(1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6))
        errs = assert_gradient_matches(exact, study, rtol=1e-6, label=f"dOASPL/d{name}")
        results[name] = (exact, min(e for _, e in errs))
    print("gradient check (directional, relative direction): "
          + ", ".join(f"{k}: {v[0]:.4e} dB (FD rel err {v[1]:.1e})" for k, v in results.items()))


# --- bad input -------------------------------------------------------------------------------

BAD = [
    ("observer on a blade", dict(observer=(0.0, 0.2, 0.0)), "observer"),
    ("observer in the disk plane inside the annulus", dict(observer=(0.0, 0.0, -0.15)), "observer"),
    ("fixed observer in the rotor's path", dict(observer=(-0.3, 0.0, 0.2), moves=False), "observer"),
    ("supersonic tip", dict(omega=2000.0), "supersonic"),
    ("NaN load", dict(Np=np.where(np.arange(20) == 4, np.nan, 1.0)), "Np"),
    ("wrong load shape", dict(Tp=np.ones(19)), "Tp"),
    ("observer shape", dict(observer=(1.0, 2.0)), "observer"),
    ("NaN observer", dict(observer=(1.0, np.nan, 2.0)), "observer"),
    ("negative omega", dict(omega=-10.0), "omega"),
    ("supersonic flight", dict(v_inf=400.0), "v_inf"),
    ("too few source times", dict(num_src_times=2), "num_src_times"),
    ("window longer than the sources", dict(obs_revolutions=2.0), "src_revolutions"),
    ("bad azimuths", dict(blade_azimuths=np.zeros(2)), "blade_azimuths"),
    ("bad interpolation", dict(interpolation="cubic"), "interpolation"),
]


@pytest.mark.parametrize("label,kw,match", BAD, ids=[b[0] for b in BAD])
def test_bad_input_raises_value_error(label, kw, match):
    kw = dict(kw)
    args = dict(Np=NP, Tp=TP, omega=OMEGA, v_inf=V_INF, observer=MIC)
    for k in list(args):
        if k in kw:
            args[k] = kw.pop(k)
    moves = kw.pop("moves", True)
    with pytest.raises(ValueError, match=match):
        ac.steady_rotor_noise(ROTOR, args["Np"], args["Tp"], args["omega"], args["v_inf"], args["observer"],
                              moves, AIR, **kw)


def test_unsteady_bad_shapes_and_precone():
    with pytest.raises(ValueError, match="Np_t"):
        ac.unsteady_rotor_noise(ROTOR, np.ones((20, 2, 20)), np.ones((20, 3, 20)), OMEGA, V_INF, MIC)
    with pytest.raises(ValueError, match="load_interpolation"):
        ac.unsteady_rotor_noise(ROTOR, np.ones((20, 3, 20)), np.ones((20, 3, 20)), OMEGA, V_INF, MIC,
                                load_interpolation="spline")
    coned = pj.Rotor(ROTOR.radii, ROTOR.chord, ROTOR.twist, HUB_RADIUS, TIP_RADIUS, 3, precone=0.05)
    with pytest.raises(ValueError, match="precone"):
        ac.steady_rotor_noise(coned, NP, TP, OMEGA, V_INF, MIC)


def test_supersonic_source_under_jit_is_an_error_not_a_nan():
    p = {**_p0(), "omega": jnp.asarray(np.float64(2500.0))}  # Mr ~ 1.4 toward the mic
    with pytest.raises(Exception, match="supersonic"):
        jax.block_until_ready(_VALUE(p))
    h = _hist()  # the valid baseline carries its own flags
    assert bool(h.valid) and float(h.max_mach_r) < 1


# --- many observers, directivity plot --------------------------------------------------------

def test_observer_batch_matches_single_and_directivity_plot(artifacts_dir):
    angles = np.linspace(np.deg2rad(10), np.deg2rad(170), 9)
    obs = ac.observer_arc(float(np.linalg.norm(MIC)), angles, plane="xy")
    levels = np.asarray(ac.directivity(ROTOR, NP, TP, OMEGA, V_INF, obs, AIR))
    single = float(ac.oaspl(_hist(observer=np.asarray(obs[3]))))
    print("directivity OASPL [dB] at 10..170 deg: " + ", ".join(f"{v:.2f}" for v in levels))
    assert abs(levels[3] - single) < 1e-10
    hb = _hist(observer=np.asarray(obs))
    assert hb.p.shape == (9, 128) and bool(jnp.all(hb.valid))
    from proprotor_jax.plotting.acoustics import plot_directivity, plot_history, plot_spectrum
    for path in (plot_directivity(angles, levels, artifacts_dir / "acoustics_directivity.png"),
                 plot_history(_hist(), artifacts_dir / "acoustics_history.png"),
                 plot_spectrum(_hist(), artifacts_dir / "acoustics_spectrum.png", num_blades=3)):
        assert path.exists() and path.stat().st_size > 1000


# --- unsteady loads --------------------------------------------------------------------------

def test_unsteady_with_steady_loads_equals_steady():
    npt = jnp.broadcast_to(NP, (20, 3, 20))
    tpt = jnp.broadcast_to(TP, (20, 3, 20))
    h_u = ac.unsteady_rotor_noise(ROTOR, npt, tpt, OMEGA, V_INF, MIC)
    h_s = _hist()
    err = float(jnp.max(jnp.abs(h_u.p - h_s.p)) / jnp.ptp(h_s.p))
    print(f"unsteady(constant loads) vs steady: max |dp|/p2p = {err:.1e}")
    assert err < 1e-12


def _unsteady_loads(num_steps):
    """1/rev and 3/rev modulation, different per blade (as a wing would cause)."""
    ph = 2 * np.pi * np.arange(num_steps) / num_steps
    bp = 2 * np.pi * np.arange(3) / 3
    m = 1.0 + 0.2 * np.cos(ph[:, None] + bp[None, :]) + 0.05 * np.sin(3 * ph[:, None] + 0.3)
    return m[:, :, None] * np.asarray(NP)[None, None, :], m[:, :, None] * np.asarray(TP)[None, None, :]


def test_unsteady_fourier_resampling_is_exact_for_band_limited_loads():
    npt, tpt = _unsteady_loads(20)
    npf, tpf = _unsteady_loads(64)
    h20 = ac.unsteady_rotor_noise(ROTOR, npt, tpt, OMEGA, V_INF, MIC)
    h64 = ac.unsteady_rotor_noise(ROTOR, npf, tpf, OMEGA, V_INF, MIC)
    d_f = float(jnp.max(jnp.abs(h20.p - h64.p)) / jnp.ptp(h64.p))
    l20, l64 = float(ac.oaspl(h20)), float(ac.oaspl(h64))
    print(f"unsteady loads: Fourier(20) vs Fourier(64) max|dp|/p2p {d_f:.1e}, OASPL {l20:.6f} vs {l64:.6f} dB")
    assert d_f < 1e-10
    assert abs(float(ac.oaspl(_hist())) - l20) > 1e-3  # the unsteadiness is audible




def _loads_fixed_in_space(disturbance_azimuth, num_steps=40, amplitude=0.2, width=0.4):
    """Loads of blades that pass a disturbance fixed in the rotor frame (as a wing behind the
    rotor): blade k at sample i is at azimuth 2 pi i / steps + 2 pi k / B (the lattice's
    convention, from +y in the sense of rotation) and its load rises by ``amplitude`` in a
    Gaussian of ``width`` [rad] around ``disturbance_azimuth``."""
    psi = 2 * np.pi * np.arange(num_steps)[:, None] / num_steps + 2 * np.pi * np.arange(3)[None, :] / 3
    offset = np.angle(np.exp(1j * (psi - disturbance_azimuth)))
    m = 1.0 + amplitude * np.exp(-((offset / width) ** 2))
    return m[:, :, None] * np.asarray(NP)[None, None, :], m[:, :, None] * np.asarray(TP)[None, None, :]


def _observer_at_azimuth(beta, axial=1.0, radius=2.0):
    """Observer at azimuth beta from +y in the sense of rotation (rotation about -x: +y turns
    toward -z)."""
    return np.array([axial, radius * np.cos(beta), -radius * np.sin(beta)])


def test_unsteady_loads_and_observer_rotated_together_about_the_axis():
    # The sample -> blade azimuth mapping must follow the rotation: turning the disturbance and
    # the observer by the same angle about the axis is a symmetry (same OASPL); turning the
    # observer the other way is not (it would be if the mapping ran against the rotation).
    def level(disturbance, beta):
        npt, tpt = _loads_fixed_in_space(disturbance)
        return float(ac.unsteady_rotor_oaspl(ROTOR, npt, tpt, OMEGA, V_INF, _observer_at_azimuth(beta)))

    turn = 0.7
    reference = level(np.pi, 0.3)
    together = level(np.pi + turn, 0.3 + turn)
    against = level(np.pi + turn, 0.3 - turn)
    print(f"OASPL {reference:.4f} dB, rotated together {together:.4f}, observer against {against:.4f}")
    assert abs(together - reference) < 0.01
    assert abs(against - reference) > 0.3
# --- metrics ---------------------------------------------------------------------------------

def test_metrics_on_synthetic_tones():
    n, f0 = 256, 350.0  # 1 period of f0/3 -> harmonics of the "blade passing" 3 f0/3
    dt = 1.0 / (f0 / 3) / n
    t = np.arange(n) * dt
    a1, a2 = 0.8, 0.3
    p = jnp.asarray(0.2 + a1 * np.sin(2 * np.pi * f0 * t) + a2 * np.cos(2 * np.pi * 2 * f0 * t + 0.4))
    tone = jnp.asarray(np.sin(2 * np.pi * 1000.0 * np.arange(1000) / 100000.0))  # 10 periods, 1 kHz
    f_band = (1.0 / (n * dt), 0.5 / dt)

    @jax.jit  # one compile for all metrics (eager dispatch of many small ops is slow)
    def metrics(p, tone):
        _, msp = ac.spectrum(p, dt=dt)
        return dict(
            oaspl=ac.oaspl(p), oaspl_msp=10 * jnp.log10(jnp.sum(msp[1:]) / ac.P_REF**2),
            harmonics=ac.harmonic_spl(p, num_blades=3, revolutions_in_window=1.0, num_harmonics=2),
            aw=ac.a_weighting(1000.0 * 10.0 ** (jnp.array([-15, -10, 0, 6, 10]) / 10)),  # exact mid-band
            tone_dba=ac.oaspl_a_weighted(tone, dt=1e-5), tone_db=ac.oaspl(tone),
            bands=ac.third_octave_bands(p, dt=dt, f_min=f_band[0], f_max=f_band[1])[1])

    m = {k: np.asarray(v) for k, v in metrics(p, tone).items()}
    assert abs(m["oaspl"] - m["oaspl_msp"]) < 1e-10
    np.testing.assert_allclose(m["harmonics"], 10 * np.log10(np.array([a1, a2]) ** 2 / 2 / ac.P_REF**2), atol=1e-10)
    # IEC 61672-1 nominal A-weighting values at 31.6 Hz, 100 Hz, 1 kHz, 4 kHz, 10 kHz
    np.testing.assert_allclose(m["aw"], [-39.4, -19.1, 0.0, 1.0, -2.5], atol=0.06)
    assert abs(m["tone_dba"] - m["tone_db"]) < 0.01
    total = 10 * np.log10(np.sum(10 ** (m["bands"] / 10)))
    assert abs(total - m["oaspl"]) < 1e-9
    centres = ac.third_octave_centres(*f_band)
    ib = np.argmax(m["bands"])
    assert centres[ib] * 2 ** (-1 / 6) <= f0 <= centres[ib] * 2 ** (1 / 6)
    print(f"metrics: OASPL {m['oaspl']:.6f} dB = spectrum {m['oaspl_msp']:.6f}; harmonics {m['harmonics']}; "
          f"A-weights {np.round(m['aw'], 3)}; 1/3-octave sum {total:.6f} dB")


@pytest.mark.slow
def test_unsteady_akima_resampling_vs_fourier():
    """The reference study's Akima re-sampling of 20 steps/rev vs the exact spectral one."""
    npt, tpt = _unsteady_loads(20)
    npf, tpf = _unsteady_loads(64)
    h64 = ac.unsteady_rotor_noise(ROTOR, npf, tpf, OMEGA, V_INF, MIC)
    h_ak = ac.unsteady_rotor_noise(ROTOR, npt, tpt, OMEGA, V_INF, MIC, load_interpolation="akima")
    d_a = float(jnp.max(jnp.abs(h_ak.p - h64.p)) / jnp.ptp(h64.p))
    print(f"Akima(20 steps) vs exact: max|dp|/p2p {d_a:.2e}, OASPL {float(ac.oaspl(h_ak)):.4f} vs "
          f"{float(ac.oaspl(h64)):.4f} dB")
    # Akima's derivative of 20 samples/rev is only first-order accurate between knots: measured
    # ~10 % of peak-to-peak and ~0.04 dB here, which is why Fourier re-sampling is the default
    assert d_a < 0.2
    assert abs(float(ac.oaspl(h_ak)) - float(ac.oaspl(h64))) < 0.1
