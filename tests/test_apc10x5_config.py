"""The APC 10x5 example configs (experiments/apc10x5.toml, apc10x5_uvlm.toml): they load, their
polar is CCBlade.jl's NACA 4412 table converted to degrees without loss, and the BEMT config's
baseline reproduces experiments/validate_apc10x5.py's rotor (built directly from
../shared/reference/bemt/apc10x5/geometry.csv) at the config's advance ratio.

The committed optimum (experiments/results/apc10x5/) re-evaluates in
tests/test_committed_results.py, which takes every committed result.json. Budget: ~10 s.
"""

from __future__ import annotations

import importlib.util
import pathlib

import numpy as np
import pytest

import proprotor_jax as pj
from proprotor_jax.problem import case_rotor
from proprotor_jax.spline import pchip

REPO = pathlib.Path(__file__).resolve().parents[1]
CONFIG = REPO / "experiments" / "apc10x5.toml"
LATTICE_CONFIG = REPO / "experiments" / "apc10x5_uvlm.toml"


def _validation_script():
    spec = importlib.util.spec_from_file_location("validate_apc10x5", REPO / "experiments/validate_apc10x5.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_configs_load():
    bemt = pj.CaseSettings.from_toml(CONFIG)
    lattice = pj.CaseSettings.from_toml(LATTICE_CONFIG)
    assert (bemt.name, bemt.model, lattice.name, lattice.model) == ("apc10x5", "bemt", "apc10x5_uvlm", "uvlm")
    r = bemt.rotor
    assert (r.num_blades, r.tip_radius, r.hub_radius) == (2, 0.127, 0.0127)
    # every station between two control points: the first point at the hub, the last at the tip
    assert r.control_point_fractions[0] == pytest.approx(r.hub_radius / r.tip_radius)
    assert r.control_point_fractions[-1] == 1.0
    # J = V / (n D) = 0.4 at the initial 5400 rpm
    assert bemt.v_inf / (bemt.initial_rpm / 60 * 2 * r.tip_radius) == pytest.approx(0.4, rel=1e-12)
    # the two configs pose the same problem apart from the model and the lattice's numerics
    same = {"name", "description", "model", "num_revolutions", "steps_per_revolution", "num_chordwise_panels"}
    a, b = bemt.to_json(), lattice.to_json()
    assert {k for k in a if a[k] != b[k]} <= same
    assert (lattice.num_revolutions, lattice.steps_per_revolution, lattice.num_chordwise_panels) == (3, 20, 8)


def test_polar_is_the_reference_table_in_degrees(reference_dir):
    source = pj.Polar.from_file(reference_dir / "bemt/airfoils/naca4412_ccbladejl.dat", angle_unit="rad")
    converted = pj.CaseSettings.from_toml(CONFIG).rotor.polar_table()
    # printed to 17 digits: the round trip rad -> deg -> rad is exact to a few ulp
    np.testing.assert_allclose(np.asarray(converted.alpha), np.asarray(source.alpha), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(np.ravel(converted.cl_table), np.ravel(source.cl_table))
    np.testing.assert_array_equal(np.ravel(converted.cd_table), np.ravel(source.cd_table))


def test_baseline_reproduces_the_validation_rotor(reference_dir):
    """The config's baseline (six PCHIP control points, 20 stations from the hub) against
    validate_apc10x5.py's rotor (the 17 tabulated rows below the tip as stations) at J = 0.4.

    Expected agreement, measured when the config was written: the PCHIP blade on the table's
    own stations is 0.21 % (thrust) and 0.24 % (torque) above the table (six points cannot
    follow the twist's root peak at 0.2 R_tip), hence 0.5 %; the config's stations add 0.9 % and
    1.2 % (they load 0.1-0.15 R_tip with the first row held to the hub, where the table's
    trapezoid ramps the load to zero at the hub), 1.1 % and 1.4 % in all, hence 2 %."""
    script = _validation_script()
    prob = pj.DesignProblem.from_config(CONFIG)
    s = prob.settings
    air = pj.Atmosphere(s.density, s.speed_of_sound, s.viscosity)
    omega = float(pj.rpm_to_omega(s.initial_rpm))
    table = script.apc_rotor(reference_dir)
    direct = pj.bemt.solve(table, s.v_inf, omega, air)

    design = prob.design_from_x(prob.initial_point())
    radii = np.asarray(table.radii)
    on_table_stations = pj.Rotor(radii, pchip(design.cp_radii, design.chord_cp, radii),
                                 pchip(design.cp_radii, design.twist_cp, radii), s.rotor.hub_radius,
                                 s.rotor.tip_radius, s.rotor.num_blades, polar=case_rotor(design, s).polar)
    same_stations = pj.bemt.solve(on_table_stations, s.v_inf, omega, air)
    config = prob.evaluate(prob.initial_point())
    for name, sol, tol in (("PCHIP blade on the table's stations", same_stations, 0.005),
                           ("config baseline", None, 0.02)):
        thrust = config["thrust"] if sol is None else float(sol.thrust)
        torque = config["torque"] if sol is None else float(sol.torque)
        print(f"{name}: thrust {thrust:.5f} N vs {float(direct.thrust):.5f} N, "
              f"torque {torque:.6f} N m vs {float(direct.torque):.6f} N m")
        assert thrust == pytest.approx(float(direct.thrust), rel=tol), name
        assert torque == pytest.approx(float(direct.torque), rel=tol), name
    assert config["efficiency"] == pytest.approx(float(direct.efficiency), abs=0.005)
    assert prob.thrust_target == pytest.approx(config["thrust"], rel=1e-12)
