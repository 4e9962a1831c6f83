"""Rotor broadband (BPM) noise, total noise and noise maps: source-frame geometry against the
section model's own frame, invariances and scaling laws, bad input, the tonal + broadband
combination, maps and figures, and the total dBA gradient through BEMT vs central finite
differences (omega, chord and twist control points)."""

from __future__ import annotations

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import assert_gradient_matches, central_difference_study

import proprotor_jax as pj
from proprotor_jax.acoustics import noise_maps as nm
from proprotor_jax.acoustics import rotor_broadband as rb
from proprotor_jax.acoustics import total_noise as tn

# budget: ~40 s on 2 cores (the BEMT gradient compile is most of it)

AIR = pj.Atmosphere()
V_INF = 37.432
MIC = np.array([4.3456, 2.2735, 2.7095])  # the study's microphone, rotor frame [m]
DESIGN = pj.baseline_design()
OMEGA = float(DESIGN.omega)
ROTOR = pj.rotor_from_design(DESIGN, num_stations=20)
SOL = pj.bemt.solve(ROTOR, v_inf=V_INF, omega=OMEGA, air=AIR)
SECTIONS = rb.bemt_sections(ROTOR, SOL)
OPTIONS = rb.RotorBroadbandOptions(num_azimuths=24)


def run(
    observers=MIC,
    omega=OMEGA,
    v_inf=V_INF,
    num_blades=3,
    moves=True,
    sections=SECTIONS,
    options=OPTIONS,
):
    return rb.rotor_broadband_noise(
        sections, omega, v_inf, num_blades, observers, moves, AIR, options
    )


def db(x):
    return 10.0 * np.log10(np.asarray(x))


# --- geometry -------------------------------------------------------------------------------


def test_source_frame_angles_distance_and_doppler_against_hand_built_geometry():
    """Blade 1 at tau = 0 sits along +y and moves toward -z (rotation about -x); put an
    observer at (Theta_e, Phi_e, r_e) in the RP-1218 section frame built by hand."""
    i, phi_in = 12, float(SOL.phi[12])
    r = float(ROTOR.radii[i])
    y0 = np.array([0.0, r, 0.0])
    x_e = np.array([np.sin(phi_in), 0.0, np.cos(phi_in)])  # flow past the section, LE -> wake
    y_e, z_e = np.array([0.0, 1.0, 0.0]), np.array([-np.cos(phi_in), 0.0, np.sin(phi_in)])
    v_src = OMEGA * r * np.array([0.0, 0.0, -1.0])  # hover
    kin = rb.source_kinematics(ROTOR.radii, SOL.phi, OMEGA, 0.0, jnp.zeros(1), jnp.zeros(1))
    for name, got, want in zip(("y", "v", "x_e", "y_e", "z_e"), kin, (y0, v_src, x_e, y_e, z_e)):
        np.testing.assert_allclose(got[0, 0, i], want, atol=1e-12, err_msg=name)
    for theta, phi, dist in ((1.1, 1.3, 2.0), (2.5, 0.4, 7.0), (0.3, 2.2, 1.5)):
        r_hat = np.cos(theta) * x_e + np.sin(theta) * (np.cos(phi) * y_e + np.sin(phi) * z_e)
        obs = pj.acoustics.StationaryObserver(y0 + dist * r_hat)
        rh, d, dop = rb.observer_geometry(
            obs, kin[0][0, 0, i], kin[1][0, 0, i], 0.0, AIR.speed_of_sound
        )
        cos_t, sin2_p = rb.section_angles(rh, *(k[0, 0, i] for k in kin[2:]))
        np.testing.assert_allclose(
            [float(d), float(cos_t), float(sin2_p)],
            [dist, np.cos(theta), np.sin(phi) ** 2],
            rtol=1e-12,
        )
        # a source approaching a fixed observer: f_obs = f_src / (1 - v . r_hat / c0)
        np.testing.assert_allclose(
            float(dop), 1.0 / (1.0 - v_src @ r_hat / AIR.speed_of_sound), rtol=1e-12
        )


# --- invariances and scaling ------------------------------------------------------------------


def test_blades_add_in_energy_and_rotation_by_a_sample_spacing_is_exact():
    one, three = run(num_blades=1), run(num_blades=3)
    gap = float(db(three.total.sum()) - db(one.total.sum()))
    print(f"3 blades vs 1: +{gap:.12f} dB (10 log10 3 = {10 * np.log10(3):.12f})")
    np.testing.assert_allclose(three.total, 3.0 * one.total, rtol=1e-12)
    c, s = np.cos(2 * np.pi / 24), np.sin(2 * np.pi / 24)
    turned = run(observers=np.array([[1, 0, 0], [0, c, -s], [0, s, c]]) @ MIC)
    np.testing.assert_allclose(turned.total, three.total, rtol=1e-11)


def test_hover_fixed_and_moving_observers_agree_and_far_field_falls_6_db_per_doubling():
    fixed, moving = run(v_inf=0.0, moves=False), run(v_inf=0.0, moves=True)
    np.testing.assert_allclose(fixed.total, moving.total, rtol=1e-12)
    unit = MIC / np.linalg.norm(MIC)
    near, far = run(observers=100.0 * unit), run(observers=200.0 * unit)
    drop = float(db(near.total.sum()) - db(far.total.sum()))
    print(f"far field, 100 m -> 200 m: {drop:.4f} dB (1/r^2: 6.0206 dB)")
    assert abs(drop - 20 * np.log10(2)) < 0.01


@pytest.mark.slow  # five compiles
def test_revolution_average_converges_and_azimuth_independent_for_axial_flight():
    near = np.array([0.1, 0.45, 0.0])  # 1.5 R from the axis, close to the rotor plane
    counts = (12, 24, 48, 96, 192)
    levels = [
        float(run(observers=near, options=rb.RotorBroadbandOptions(num_azimuths=n)).oaspl)
        for n in counts
    ]
    errors = [abs(v - levels[-1]) for v in levels[:-1]]
    print(
        "OASPL near the tip path, |L(N) - L(192)|: "
        + ", ".join(f"N={n}: {e:.1e} dB" for n, e in zip(counts, errors))
    )
    assert all(b < a for a, b in itertools.pairwise(errors)) and errors[-1] < 1e-4
    c, s = np.cos(0.37), np.sin(0.37)  # any rotation about the axis: the same, converged
    turned = run(observers=np.array([[1, 0, 0], [0, c, -s], [0, s, c]]) @ MIC)
    assert abs(float(turned.oaspl) - float(run().oaspl)) < 1e-4


def test_time_varying_sections_with_constant_values_equal_steady_ones():
    shape = (OPTIONS.num_azimuths, 3, 20)
    unsteady = rb.BladeSections(
        SECTIONS.radii,
        SECTIONS.chord,
        SECTIONS.span,
        *(
            jnp.broadcast_to(a, shape)
            for a in (SECTIONS.speed, SECTIONS.alpha, SECTIONS.inflow_angle)
        ),
    )
    np.testing.assert_allclose(run(sections=unsteady).total, run().total, rtol=1e-13)
    via_bemt = rb.bemt_rotor_broadband(ROTOR, SOL, OMEGA, V_INF, MIC, AIR, options=OPTIONS)
    np.testing.assert_allclose(via_bemt.total, run().total, rtol=1e-14)


def test_mechanisms_present_where_they_apply():
    base = run().levels()
    assert np.all(np.asarray(base.lbl_vs) == -100.0)  # tripped
    assert np.all(np.asarray(base.bluntness) == -100.0)  # h = 0
    assert np.max(np.asarray(base.tip)) > -100.0 and np.max(np.asarray(base.tbl_te_suction)) > 40
    opts = rb.RotorBroadbandOptions(num_azimuths=24, tripped=False, te_thickness=3e-4, tip=None)
    other = run(options=opts).levels()
    assert np.max(np.asarray(other.lbl_vs)) > 0.0 and np.max(np.asarray(other.bluntness)) > 0.0
    assert np.all(np.asarray(other.tip) == -100.0)


# --- bad input ------------------------------------------------------------------------------


def _sections(**change):
    fields = {
        k: getattr(SECTIONS, k)
        for k in ("radii", "chord", "span", "speed", "alpha", "inflow_angle")
    }
    return rb.BladeSections(**{**fields, **change})


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"omega": -5.0}, "omega"),
        ({"v_inf": np.nan}, "v_inf"),
        ({"num_blades": 0}, "num_blades"),
        ({"observers": np.array([1.0, 2.0])}, "observers"),
        ({"observers": np.array([0.0, 0.2, 0.0])}, "annulus"),
        ({"omega": 3000.0}, "supersonic"),
        ({"sections": _sections(chord=-SECTIONS.chord)}, "sections.chord"),
        ({"sections": _sections(speed=SECTIONS.speed.at[3].set(jnp.nan))}, "sections.speed"),
        ({"sections": _sections(speed=SECTIONS.speed.at[3].set(400.0))}, "subsonic"),
        ({"sections": _sections(alpha=jnp.ones(19))}, "sections.alpha"),
        ({"sections": "blade"}, "sections"),
        ({"options": "fast"}, "options"),
    ],
)
def test_bad_input_raises_value_error(kw, match):
    with pytest.raises(ValueError, match=match):
        run(**kw)


def test_bad_options_raise_value_error():
    for kw, match in (
        ({"num_azimuths": 2}, "num_azimuths"),
        ({"tip": "round"}, "tip"),
        ({"te_thickness": -1e-3}, "te_thickness"),
        ({"frequencies": [-1.0]}, "frequencies"),
    ):
        with pytest.raises(ValueError, match=match):
            rb.RotorBroadbandOptions(**kw)


# --- total noise, maps, figures -------------------------------------------------------------


def test_total_noise_bands_hold_the_tonal_energy_and_add_incoherently():
    tot = tn.bemt_total_noise(ROTOR, SOL, OMEGA, V_INF, MIC, AIR, broadband_options=OPTIONS)
    hist = pj.acoustics.steady_rotor_noise(ROTOR, SOL.Np, SOL.Tp, OMEGA, V_INF, MIC, True, AIR)
    comp = {k: (float(a), float(b)) for k, (a, b) in tot.components().items()}
    print(
        "at the study microphone: "
        + ", ".join(f"{k} {a:.3f} dB / {b:.3f} dBA" for k, (a, b) in comp.items())
    )
    # all the tonal energy (bins 117 Hz .. 7.4 kHz) lies inside the bands
    assert abs(comp["tonal"][0] - float(pj.acoustics.oaspl(hist))) < 1e-9
    total_ms = 10 ** (comp["tonal"][0] / 10) + 10 ** (comp["broadband"][0] / 10)
    assert abs(comp["total"][0] - 10 * np.log10(total_ms)) < 1e-9
    assert abs(comp["broadband"][1] - float(tot.broadband.oaspl_a_weighted)) < 1e-12
    with pytest.raises(ValueError, match="observers"):
        tn.combine_tonal_broadband(hist, run(observers=np.stack([MIC, 2 * MIC])))


def test_maps_match_single_observers_and_figures_are_written(artifacts_dir):
    from proprotor_jax.plotting.noise import plot_band_levels, plot_ground_map, plot_hemisphere_map

    pts, polar, azimuth = nm.hemisphere_observers(3.0, num_polar=4, num_azimuthal=5)
    hemi = nm.noise_map(ROTOR, SOL, OMEGA, V_INF, pts, AIR, broadband_options=OPTIONS)
    assert hemi.oaspl_a_weighted.shape == (4, 5)
    one = tn.bemt_total_noise(ROTOR, SOL, OMEGA, V_INF, pts[2, 3], AIR, broadband_options=OPTIONS)
    np.testing.assert_allclose(hemi.oaspl_a_weighted[2, 3], one.oaspl_a_weighted, rtol=1e-12)
    # axial flight, observers moving with the hub: the map is symmetric about the axis
    assert float(jnp.max(jnp.ptp(hemi.oaspl, axis=1))) < 0.05
    # the same number of observers (20): the compiled map is reused for the ground
    ground, x, lat = nm.ground_grid_observers(15.0, (-30.0, 30.0), (-20.0, 20.0), 5, 4)
    gmap = nm.noise_map(
        ROTOR,
        SOL,
        OMEGA,
        V_INF,
        ground,
        AIR,
        observer_moves_with_rotor=False,
        broadband_options=OPTIONS,
    )
    assert gmap.oaspl.shape == (4, 5) and bool(jnp.all(gmap.oaspl >= gmap.oaspl_broadband))
    paths = [
        plot_band_levels(
            one, artifacts_dir / "noise_bands.png", title="baseline, hemisphere point"
        ),
        plot_hemisphere_map(hemi, polar, azimuth, artifacts_dir / "noise_hemisphere.png"),
        plot_ground_map(gmap, x, lat, artifacts_dir / "noise_ground.png"),
    ]
    for p in paths:
        assert p.is_file() and p.stat().st_size > 10_000, p


# --- gradients ----------------------------------------------------------------------------


def broadband_dba(x):
    """Broadband dBA at the microphone; x = (omega, W (20), alpha* (20), chord (20))."""
    sections = rb.BladeSections(
        SECTIONS.radii, x[41:61], SECTIONS.span, x[1:21], x[21:41], SECTIONS.inflow_angle
    )
    return rb.rotor_broadband_noise(
        sections, x[0], V_INF, 3, MIC, True, AIR, OPTIONS
    ).oaspl_a_weighted


def test_broadband_dba_gradient_matches_central_differences():
    x0 = np.concatenate(
        [
            [OMEGA],
            np.asarray(SECTIONS.speed),
            np.asarray(SECTIONS.alpha),
            np.asarray(SECTIONS.chord),
        ]
    )
    value_and_grad = jax.jit(jax.value_and_grad(broadband_dba))
    g = np.asarray(value_and_grad(jnp.asarray(x0))[1])
    rng = np.random.default_rng(5)
    def block(k, scale):
        return np.r_[np.zeros(1 + 20 * k), scale * rng.uniform(-1, 1, 20), np.zeros(40 - 20 * k)]

    directions = {
        "omega": np.eye(61)[0] * OMEGA,
        "W (relative)": block(0, 1.0) * x0,
        "alpha* (1 rad scale)": block(1, 1.0),
        "chord (relative)": block(2, 1.0) * x0,
    }
    for name, d in directions.items():
        study = central_difference_study(
            lambda s, d=d: float(value_and_grad(jnp.asarray(x0 + s * d))[0]),
            0.0,
            1.0,
            steps=(1e-3, 1e-4, 1e-5, 1e-6),
        )
        assert_gradient_matches(float(g @ d), study, rtol=1e-6, label=f"broadband dBA / {name}")


#: A design off the baseline's chord plateau: PCHIP is not differentiable where neighbouring
#: control points tie (README), and the baseline's chord control points all tie.
UNTIED_CHORD = np.asarray(DESIGN.chord_cp) * np.array([1.0, 1.15, 1.25, 1.2, 1.05, 0.9])


def total_dba(x):
    """Total (tonal + broadband) dBA at the study microphone; x = (omega, chord_cp, twist_cp)."""
    design = pj.Design(x[0], x[1:7], x[7:13], DESIGN.cp_radii)
    rotor = pj.rotor_from_design(design, num_stations=20)
    sol = pj.bemt.solve(rotor, v_inf=V_INF, omega=x[0], air=AIR)
    tot = tn.bemt_total_noise(rotor, sol, x[0], V_INF, MIC, AIR, broadband_options=OPTIONS)
    return tot.oaspl_a_weighted


@pytest.mark.slow  # ~40 s: one reverse-mode compile of BEMT + F1A + BPM
def test_total_dba_gradient_through_bemt_matches_central_differences():
    # At this design station 14 has R_delta*p = 4996, 0.1 % below Delta K_1's kink at 5000,
    # and station 4 has Re_c = 250e3, 1 % above K_1's kink at 2.47e5: the larger steps
    # straddle them (the derivative there is the one-sided one of RP-1218's piece), so the
    # error does not fall 100-fold per decade at every step before round-off.
    x0 = np.concatenate([[OMEGA], UNTIED_CHORD, np.asarray(DESIGN.twist_cp)])
    value_and_grad = jax.jit(jax.value_and_grad(total_dba))
    g = np.asarray(value_and_grad(jnp.asarray(x0))[1])
    rng = np.random.default_rng(7)
    directions = {
        "omega": np.eye(13)[0] * OMEGA,
        "chord_cp[3]": np.eye(13)[4] * x0[4],
        "twist_cp[2]": np.eye(13)[9],
        "chord cps (random, relative)": np.r_[0, x0[1:7] * rng.uniform(-1, 1, 6), np.zeros(6)],
        "twist cps (random, 1 rad scale)": np.r_[0, np.zeros(6), rng.uniform(-1, 1, 6)],
    }
    for name, d in directions.items():
        study = central_difference_study(
            lambda s, d=d: float(value_and_grad(jnp.asarray(x0 + s * d))[0]),
            0.0,
            1.0,
            steps=(1e-3, 1e-4, 1e-5, 1e-6),
        )
        errs = assert_gradient_matches(float(g @ d), study, rtol=1e-6, label=f"total dBA / {name}")
        print(
            f"total dBA directional derivative along {name}: {float(g @ d):.6e} dB "
            f"(best FD rel err {min(e for _, e in errs):.1e})"
        )
