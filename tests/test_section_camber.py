"""Section camber for the vortex lattice: the NACA 4-digit mean line
(:func:`proprotor_jax.airfoil.naca4_mean_line`), the ``[rotor] camber`` key of a config, and the
design problem passing it to ``pj.uvlm.simulate`` (experiments/apc10x5_uvlm.toml's NACA 4412).
Budget: ~1 min (two coarse lattice runs of the APC 10x5 baseline).
"""

from __future__ import annotations

import dataclasses
import pathlib
import re

import numpy as np
import pytest

import proprotor_jax as pj
from proprotor_jax.airfoil import CAMBER_POINTS, naca4_mean_line
from proprotor_jax.settings import RotorConfig

REPO = pathlib.Path(__file__).resolve().parents[1]
EXPERIMENTS = REPO / "experiments"


def test_naca4_mean_line_is_the_analytic_formula():
    z = naca4_mean_line("naca4412")
    assert z.shape == (CAMBER_POINTS,)
    x = np.linspace(0.0, 1.0, CAMBER_POINTS)
    # by hand, m = 0.04, p = 0.4: z = 0.25 (0.8 x - x^2) ahead of p, (0.04 / 0.36)(0.2 + 0.8 x - x^2) behind
    assert z[0] == 0.0 and z[-1] == pytest.approx(0.0, abs=1e-17)  # zero at both ends
    assert z[8] == pytest.approx(0.04, rel=1e-14) and x[8] == pytest.approx(0.4)  # max camber m at x = p
    assert np.argmax(z) == 8
    assert z[4] == pytest.approx(0.25 * (0.8 * 0.2 - 0.04), rel=1e-14)  # x = 0.2: 0.03
    assert z[14] == pytest.approx(0.04 / 0.36 * (0.2 + 0.8 * 0.7 - 0.49), rel=1e-14)  # x = 0.7: 0.03
    # NACA 2412 at x = 0.1 (m = 0.02, p = 0.4): 0.02 / 0.16 (0.08 - 0.01) = 0.00875
    assert naca4_mean_line("NACA2412", 11)[1] == pytest.approx(0.00875, rel=1e-14)
    np.testing.assert_array_equal(naca4_mean_line("naca0012"), np.zeros(CAMBER_POINTS))  # symmetric
    for bad in ("naca44", "naca4012", "clarky", "naca 4412x"):
        with pytest.raises(ValueError, match="NACA 4-digit|camber position"):
            naca4_mean_line(bad)


def test_naca4412_zero_lift_angle_is_the_textbook_value():
    """The lattice's thin-airfoil zero-lift angle of the tabulated NACA 4412 mean line against
    thin-airfoil theory's exact value for the analytic line, -4.15 deg: Anderson, Fundamentals of
    Aerodynamics (6th ed., Example 4.6) gives -2.077 deg for the NACA 2412, and alpha_L0 is
    linear in m at a fixed p (twice that for the 4412: -4.154 deg; measured 2 to 4 deg less
    negative in wind tunnels, Abbott & von Doenhoff App. IV, a viscous effect the theory omits).
    21 points: -4.139 deg, 0.016 deg short of the exact integral (the midpoint rule over the
    leading edge's steep slope)."""
    from proprotor_jax.uvlm.lattice import thin_airfoil_zero_lift_angle

    alpha0 = np.rad2deg(float(thin_airfoil_zero_lift_angle(naca4_mean_line("naca4412"))))
    assert alpha0 == pytest.approx(-4.154, abs=0.03)
    alpha0_2412 = np.rad2deg(float(thin_airfoil_zero_lift_angle(naca4_mean_line("naca2412"))))
    assert alpha0_2412 == pytest.approx(-2.077, abs=0.015)


def _config_with(tmp_path, line: str) -> pathlib.Path:
    text = (EXPERIMENTS / "apc10x5_uvlm.toml").read_text()
    assert 'camber = "naca4412"\n' in text
    (tmp_path / "data").mkdir(exist_ok=True)
    (tmp_path / "data" / "naca4412_ccbladejl.csv").write_text(
        (EXPERIMENTS / "data" / "naca4412_ccbladejl.csv").read_text())
    path = tmp_path / "camber.toml"
    path.write_text(text.replace('camber = "naca4412"\n', line))
    return path


def test_camber_key(tmp_path):
    s = pj.CaseSettings.from_toml(EXPERIMENTS / "apc10x5_uvlm.toml")
    assert s.rotor.camber == "naca4412"
    lines = s.rotor.camber_lines(5)
    assert lines.shape == (5, CAMBER_POINTS)
    np.testing.assert_array_equal(lines[3], naca4_mean_line("naca4412"))
    assert s.to_json()["rotor"]["camber"] == "naca4412"
    hash(s.compile_key())  # still hashable: part of the compile key
    # omitted, or a symmetric section: flat, the default (None), the settings of a flat case unchanged
    for line in ("", 'camber = "naca0012"\n', 'camber = "NACA0009"\n'):
        flat = pj.CaseSettings.from_toml(_config_with(tmp_path, line))
        assert flat.rotor.camber is None and flat.rotor.camber_lines(5) is None
        assert dataclasses.replace(flat.rotor, polar=s.rotor.polar) == dataclasses.replace(s.rotor, camber=None)
    upper = pj.CaseSettings.from_toml(_config_with(tmp_path, 'camber = "NACA4412"\n')).rotor
    assert dataclasses.replace(upper, polar=s.rotor.polar) == s.rotor
    for line in ('camber = "clarky"\n', 'camber = "naca4012"\n', "camber = 4412\n"):
        path = _config_with(tmp_path, line)
        with pytest.raises(ValueError, match=rf"{re.escape(str(path))}.*rotor\.camber"):
            pj.CaseSettings.from_toml(path)
    with pytest.raises(ValueError, match="camber"):
        RotorConfig(camber="NACA4412")  # the field holds the canonical lower-case name


def test_resume_accepts_settings_without_the_camber_key(tmp_path):
    """A settings.json written before the key existed compares equal at its default (flat)
    and is refused for a cambered rotor."""
    import json

    from proprotor_jax.resume_guard import record_case_settings

    s = pj.CaseSettings.from_toml(EXPERIMENTS / "apc10x5_uvlm.toml")
    flat = s.replace(rotor=dataclasses.replace(s.rotor, camber=None))
    stored = tmp_path / "settings.json"
    record_case_settings(flat, stored, resume=False)
    old = json.loads(stored.read_text())
    del old["rotor"]["camber"]
    stored.write_text(json.dumps(old))
    record_case_settings(flat, stored, resume=True)
    stored.write_text(json.dumps(old))
    with pytest.raises(ValueError, match="rotor"):
        record_case_settings(s, stored, resume=True)


def test_problem_passes_the_camber_to_the_lattice():
    """The APC 10x5 baseline (NACA 4412) on a coarse lattice (10 stations, 4 chordwise panels,
    2 revolutions x 12 steps, wake convected axially): with the config's camber its thrust is
    within 10 % of the BEMT's (measured 2.10 N vs 2.01 N on the config's full lattice; docs/
    studies.md), flat sections make about half of it (1.04 N on the full lattice)."""
    from proprotor_jax.problem import case_rotor, rotor_aerodynamics

    coarse = dict(num_stations=10, num_revolutions=2, steps_per_revolution=12, num_chordwise_panels=4,
                  wake_velocity="axial")
    s = pj.CaseSettings.from_toml(EXPERIMENTS / "apc10x5_uvlm.toml").replace(**coarse)
    flat = s.replace(rotor=dataclasses.replace(s.rotor, camber=None))
    bemt = s.replace(model="bemt")
    omega = float(pj.rpm_to_omega(s.initial_rpm))
    rotor = case_rotor(s.rotor.baseline_design(s.initial_rpm), s)
    thrust = {name: float(rotor_aerodynamics(rotor, omega, case)["thrust"])
              for name, case in (("bemt", bemt), ("cambered", s), ("flat", flat))}
    print(thrust)
    assert thrust["cambered"] == pytest.approx(thrust["bemt"], rel=0.10)
    assert thrust["flat"] < 0.7 * thrust["bemt"]
