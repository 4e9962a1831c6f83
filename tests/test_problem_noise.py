"""Total-noise (tonal + broadband) limits in the design problem (proprotor_jax.design_noise).

The case's "oaspl" output becomes the noise metric of ``noise_metric`` / ``noise_observers``:
checked against the public acoustics API at the same design, against the default (tonal)
path where the two coincide, the KS bounds over several observers, and exact gradients of
the constraint row against central differences with a step-size study (BEMT; the lattice in
a slow test). Bad config input raises ValueError naming the file and the key.

Budget: ~2.5 min on 2 cores (three BEMT + F1A + BPM compilations); the lattice test is slow.
"""

from __future__ import annotations

import dataclasses
import json
import types

import numpy as np
import pytest
from conftest import REPO_ROOT, assert_gradient_matches, central_difference_study

import proprotor_jax as pj
from proprotor_jax import acoustics as ac
from proprotor_jax import design_noise
from proprotor_jax.problem import DesignProblem
from proprotor_jax.settings import STUDY_MICROPHONE, CaseSettings

#: A design with no tied PCHIP control points (the derivative is two-sided everywhere).
X_UNTIED = np.array([0.3, 0.7, 0.9, 0.95, 0.85, 0.5, 0.1, 0.6, 0.5, 0.4, 0.35, 0.3, 0.28])
#: Observers of the KS test: the study microphone, one upstream, one near the rotor plane [m].
OBSERVERS = (STUDY_MICROPHONE, (-3.0, 2.0, 1.0), (0.3, 3.5, 0.0))


@pytest.fixture(scope="module")
def total_dba():
    return DesignProblem.from_case("case1_noise", noise_metric="total_dba")


@pytest.fixture(scope="module")
def ks_oaspl():
    return DesignProblem.from_case(
        "case1_noise", noise_metric="total_oaspl", noise_observers=OBSERVERS
    )


#: Steps of the FD studies. RP-1218's curve fits do not join exactly at their break points (e.g.
#: A_min at a = 0.204: -2.6830 vs -2.6827 dB), so the BPM level of a section band jumps by
#: ~1e-4 dB where its Strouhal number crosses one; summed over 20 stations x 3 blades x 32
#: emission samples x 31 bands the total jumps by ~1e-7 dB every few 1e-6 in x. A central
#: difference straddling one errs by jump / (2 h): 1e-4 at h = 1e-5. The study therefore goes
#: down to h = 1e-8 (round-off there: ~1e-16 x 80 dB / 1e-8 relative to O(1-100) dB slopes).
STEPS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)


def _constraint_study(prob, x, directions, rtol, steps=STEPS):
    """FD step study of the noise constraint row (the last one) along scaled-x directions."""
    _, _, _, dg = prob.objective_and_constraints(x)
    for name, d in directions.items():
        study = central_difference_study(
            lambda z: prob.objective_and_constraints(z, gradients=False)[1][-1], x, d, steps
        )
        errors = assert_gradient_matches(
            dg[-1] @ d, study, rtol, label=f"{prob.settings.name} {name}"
        )
        print(
            f"{prob.settings.name}: d noise / d x along {name} = {dg[-1] @ d:.6e} dB "
            f"(best FD rel err {min(e for _, e in errors):.1e})"
        )


def test_default_and_single_observer_list_keep_the_committed_tonal_oaspl(case1_problem):
    """Default settings never call design_noise; the committed case-1 OASPL is reproduced to
    1e-12, and design_noise's tonal metric at a noise_observers list holding only the study
    microphone gives the same value (eager, from the same BEMT solution)."""
    assert not design_noise.uses_design_noise(CaseSettings())
    committed = json.loads((REPO_ROOT / "experiments/results/case1/result.json").read_text())
    x0 = case1_problem.initial_point()
    got = case1_problem.evaluate(x0)["oaspl"]
    print(f"case 1 initial OASPL {got!r} dB, committed {committed['initial']['oaspl']!r}")
    assert got == pytest.approx(committed["initial"]["oaspl"], rel=1e-12)
    s = case1_problem.settings.replace(noise_observers=(STUDY_MICROPHONE,))
    assert design_noise.uses_design_noise(s)
    design = case1_problem.design_from_x(x0)
    rotor = pj.rotor_from_design(design, num_stations=s.num_stations)
    air = pj.Atmosphere(s.density, s.speed_of_sound, s.viscosity)
    sol = pj.bemt.solve(rotor, v_inf=s.v_inf, omega=design.omega, air=air, iterations=40)
    assert float(design_noise.noise_metric(rotor, design.omega, s, air, sol)) == pytest.approx(
        got, rel=1e-12
    )


def test_total_dba_is_the_acoustics_api_value_and_its_limit(total_dba):
    """At an untied design the constraint value is the total dBA that
    ac.bemt_total_noise gives for the same BEMT solution, and the limit sits 4 dB below the
    initial design's total dBA."""
    s = total_dba.settings
    design = total_dba.design_from_x(X_UNTIED)
    rotor = pj.rotor_from_design(design, num_stations=s.num_stations)
    air = pj.Atmosphere(s.density, s.speed_of_sound, s.viscosity)
    sol = pj.bemt.solve(rotor, v_inf=s.v_inf, omega=design.omega, air=air, iterations=40)
    options = ac.RotorBroadbandOptions(  # the settings' defaults, spelled out
        num_azimuths=32,
        tripped=True,
        tip=ac.TipVortex("round"),
        bpm=ac.BPMOptions(transition_width=np.deg2rad(0.2)),
    )
    tot = ac.bemt_total_noise(
        rotor,
        sol,
        design.omega,
        s.v_inf,
        np.asarray(STUDY_MICROPHONE),
        air,
        broadband_options=options,
    )
    got = total_dba.evaluate(X_UNTIED)["oaspl"]
    parts = {k: (float(a), float(b)) for k, (a, b) in tot.components().items()}
    print(f"total dBA {got:.6f} (API {float(tot.oaspl_a_weighted):.6f}); parts {parts}")
    assert got == pytest.approx(float(tot.oaspl_a_weighted), rel=1e-12)
    assert total_dba.oaspl_limit == pytest.approx(
        total_dba.initial_outputs["oaspl"] - 4.0, rel=1e-14
    )
    _, g, _, _ = total_dba.objective_and_constraints(X_UNTIED, gradients=False)
    assert g[-1] == pytest.approx(got - total_dba.oaspl_limit, rel=1e-12)


def test_total_dba_gradient_matches_central_differences(total_dba):
    """d(total dBA)/dx: rpm, one chord and one twist control point, random directions;
    best-step relative error <= 1e-6 (today 3e-9 .. 2e-8; see STEPS for the steps that straddle
    RP-1218's break points)."""
    rng = np.random.default_rng(23)
    directions = {
        "rpm": np.eye(13)[0],
        "chord_cp[2]": np.eye(13)[3],
        "twist_cp[4]": np.eye(13)[11],
        "chord cps (random)": np.r_[0.0, rng.uniform(-1, 1, 6), np.zeros(6)],
        "twist cps (random)": np.r_[0.0, np.zeros(6), rng.uniform(-1, 1, 6)],
    }
    _constraint_study(total_dba, X_UNTIED, directions, rtol=1e-6)


def test_ks_over_observers_bounds_and_gradient(ks_oaspl):
    """Three observers, total OASPL: max <= KS <= max + ln(3) / rho over the per-observer
    levels of design_noise.observer_levels, and the KS row's gradient vs central differences."""
    s = ks_oaspl.settings
    design = ks_oaspl.design_from_x(X_UNTIED)
    rotor = pj.rotor_from_design(design, num_stations=s.num_stations)
    air = pj.Atmosphere(s.density, s.speed_of_sound, s.viscosity)
    sol = pj.bemt.solve(rotor, v_inf=s.v_inf, omega=design.omega, air=air, iterations=40)
    levels = np.asarray(design_noise.observer_levels(rotor, design.omega, s, air, sol))
    ks = ks_oaspl.evaluate(X_UNTIED)["oaspl"]
    print(f"total OASPL per observer {levels.round(3)} dB, KS {ks:.4f} dB (rho {s.noise_ks_rho})")
    assert levels.shape == (3,) and np.ptp(levels) > 1.0  # the observers differ: KS picks
    assert levels.max() <= ks <= levels.max() + np.log(3) / s.noise_ks_rho + 1e-12
    rng = np.random.default_rng(29)
    directions = {"rpm": np.eye(13)[0], "all (random)": rng.uniform(-1, 1, 13)}
    _constraint_study(ks_oaspl, X_UNTIED, directions, rtol=1e-6)


@pytest.mark.parametrize(
    "line, key",
    [
        ('noise_metric = "loud"', "noise_metric"),
        ("noise_observers = [[1.0, 2.0]]", "noise_observers"),
        ("noise_observers = []", "noise_observers"),
        ("noise_ks_rho = -1.0", "noise_ks_rho"),
        ('broadband_tip = "pointy"', "broadband_tip"),
        ('broadband_tripped = "yes"', "broadband_tripped"),
        ("broadband_azimuths = 2", "broadband_azimuths"),
        ("broadband_transition_width_deg = -0.1", "broadband_transition_width_deg"),
    ],
)
def test_bad_noise_settings_name_the_file_and_key(tmp_path, line, key):
    path = tmp_path / "bad.toml"
    path.write_text(f'[case]\nname = "bad"\n[acoustics]\n{line}\n')
    with pytest.raises(ValueError, match=rf"bad\.toml.*{key}"):
        CaseSettings.from_toml(path)


def test_configs_differ_from_their_sources_only_where_stated():
    """case5_total_noise = case5 + noise_metric + a warm start at the case-5 optimum with the
    baseline as the reference + the polar's "tensor" rule (as case 6), on case 5's mesh;
    case1_total_noise = that with model "bemt" from the baseline, on the 20 stations and the
    default polar rule of the BEMT cases; case5_total_noise_10db = case5_total_noise with the
    limit 10 dB below the baseline, warm-started at its own optimum on the former mesh."""
    from proprotor_jax.problem import case_settings

    base = case_settings("case5")
    total = case_settings("case5_total_noise")
    bemt = case_settings("case1_total_noise")
    assert total.initial_design.endswith("results/case5/result.json")
    assert total == base.replace(
        name="case5_total_noise", description=total.description, noise_metric="total_dba",
        initial_design=total.initial_design, reference_design="baseline",
        rotor=dataclasses.replace(base.rotor, reynolds_interpolation="tensor"),
    )
    assert bemt == total.replace(
        name="case1_total_noise", description=bemt.description, model="bemt",
        initial_design="baseline", reference_design=None, rotor=base.rotor,
        num_stations=20, span_spacing="stations", convection_core_radius=None,
    )
    tight = case_settings("case5_total_noise_10db")
    assert tight.initial_design.endswith("case5_total_noise_10db_20_uniform_strips.json")
    assert tight == total.replace(name="case5_total_noise_10db", description=tight.description,
                                  oaspl_reduction_db=10.0, initial_design=tight.initial_design)


def test_lattice_sections_interpolate_strips_to_the_stations():
    """Strips off the stations (tip-clustered, fewer than the stations): alpha and Gamma linear
    in r on the strips are reproduced at the stations inside the strips' span, and held beyond
    it; strips at the stations give their own values; a strip_radii that does not fit is named."""
    rotor = pj.rotor_from_design(pj.baseline_design(), num_stations=20)
    radii = np.asarray(rotor.radii)
    strips = radii[0] + (radii[-1] - radii[0]) * np.sin(np.linspace(0.05, 1.0, 12) * np.pi / 2)
    line = lambda r, a, b: a + b * r  # noqa: E731
    fake = types.SimpleNamespace(
        rotor_alpha=np.broadcast_to(line(strips, 0.02, 0.3), (4, 1, 12)),
        rotor_gamma=np.broadcast_to(line(strips, 0.5, 2.0), (4, 1, 12)),
        strip_radii=strips, omega=700.0, steps_per_revolution=4,
    )
    sections = ac.lattice_sections(rotor, fake)
    inside = (radii >= strips[0]) & (radii <= strips[-1])
    np.testing.assert_allclose(np.asarray(sections.alpha)[inside], line(radii, 0.02, 0.3)[inside], rtol=1e-12)
    np.testing.assert_allclose(np.asarray(sections.alpha)[~inside], line(strips[0], 0.02, 0.3), rtol=1e-12)
    swirl = 3 * line(radii, 0.5, 2.0) / (4 * np.pi * radii)
    phi = np.asarray(rotor.twist) - np.asarray(sections.alpha)
    np.testing.assert_allclose(np.asarray(sections.speed)[inside],
                               ((700.0 * radii - swirl) / np.cos(phi))[inside], rtol=1e-12)
    on = types.SimpleNamespace(rotor_alpha=np.broadcast_to(np.sin(radii), (4, 1, 20)),
                               rotor_gamma=np.broadcast_to(np.cos(radii), (4, 1, 20)),
                               strip_radii=radii, omega=700.0, steps_per_revolution=4)
    np.testing.assert_array_equal(np.asarray(ac.lattice_sections(rotor, on).alpha), np.sin(radii))
    fake.strip_radii = strips[:-1]
    with pytest.raises(ValueError, match="strip_radii"):
        ac.lattice_sections(rotor, fake)
    fake.rotor_alpha = np.zeros((4, 12))
    with pytest.raises(ValueError, match="rotor run"):
        ac.lattice_sections(rotor, fake)


@pytest.mark.slow  # one reverse-mode compilation of the lattice with F1A and BPM
@pytest.mark.parametrize("strips", [{}, {"span_spacing": "tip_cosine", "num_stations": 12}],
                         ids=["at stations", "tip-clustered"])
def test_lattice_total_dba_gradient_matches_central_differences(strips):
    """Model "uvlm" (1 revolution x 12 steps, 2 chordwise panels: a coarse lattice, the same
    code path as case5_total_noise), with one strip per station and with tip-clustered strips
    (the broadband sections interpolated to the stations): the total dBA row vs central
    differences in rpm and a twist control point."""
    prob = DesignProblem.from_case(
        "case5_total_noise",
        num_revolutions=1,
        steps_per_revolution=12,
        num_chordwise_panels=2,
        concavity=False,
        **strips,
    )
    directions = {"rpm": np.eye(13)[0], "twist_cp[3]": np.eye(13)[10]}
    _constraint_study(prob, X_UNTIED, directions, rtol=1e-5)
