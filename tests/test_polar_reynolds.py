"""The two rules between a polar's Reynolds rows (``Polar(reynolds_interpolation=...)``,
``[rotor] reynolds_interpolation`` in a config).

"pchip" interpolates across the rows' values at the query angle; its limiter switches where
cl(Re) at fixed alpha changes monotonicity, which leaves kinks in cl(alpha) between the table's
alpha nodes. "tensor" builds a C1 surface from the table alone (Re slopes from the table at the
alpha nodes). Checked on the study's NeuralFoil NACA 0012 table: both rules reproduce the table
at its nodes; the one-sided slopes dcl/dalpha at a kink of "pchip" differ by a large amount
there and not under "tensor"; "tensor"'s exact derivatives match central differences; the two
rules agree closely between the rows; a "tensor" rotor gives FD-verified BEMT gradients; bad
input names the argument or the config key.
Budget: ~30 s.
"""

from __future__ import annotations

import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import assert_gradient_matches, central_difference_study

import proprotor_jax as pj

STUDY_POLAR = pathlib.Path(__file__).resolve().parents[1] / "experiments" / "data" / "naca0012_neuralfoil_360.csv"


@pytest.fixture(scope="module")
def polars():
    return {rule: pj.Polar.from_csv(STUDY_POLAR, reynolds_interpolation=rule) for rule in ("pchip", "tensor")}


def lift_slope(polar, reynolds):
    return jax.jit(jax.vmap(jax.grad(lambda a: polar(a, reynolds)[0])))


def test_both_rules_reproduce_the_table_at_its_nodes(polars):
    base = polars["pchip"]
    alpha = np.asarray(base.alpha)
    inner = (alpha > np.deg2rad(-20)) & (alpha < np.deg2rad(20))
    for rule, polar in polars.items():
        for row, log_re in enumerate(np.asarray(base.log10_reynolds)):
            cl, cd = polar(jnp.asarray(alpha[inner]), 10.0**log_re)
            np.testing.assert_allclose(cl, np.asarray(base.cl_table)[row, inner], rtol=0, atol=1e-12, err_msg=rule)
            np.testing.assert_allclose(cd, np.asarray(base.cd_table)[row, inner], rtol=0, atol=1e-12, err_msg=rule)


def test_tensor_rule_removes_the_kinks_of_pchip(polars):
    """Scan dcl/dalpha at Re 6e4 over -5..14 deg on a 1e-4 deg grid: under "pchip" it jumps by
    more than 0.3 per radian between neighbouring samples away from the table's nodes; under
    "tensor" no jump exceeds 0.02 (the C1 surface's slope changes by at most its curvature
    times the grid step, plus the second-derivative steps at the nodes)."""
    alpha = jnp.linspace(np.deg2rad(-5.0), np.deg2rad(14.0), 190_001)
    nodes = np.asarray(polars["pchip"].alpha)
    jumps = {}
    for rule, polar in polars.items():
        slope = np.asarray(lift_slope(polar, 6e4)(alpha))
        jump = np.abs(np.diff(slope))
        at = np.asarray(alpha[1:])
        off_node = np.min(np.abs(at[:, None] - nodes[None, :]), axis=1) > np.deg2rad(0.01)
        jumps[rule] = float(np.max(jump[off_node]))
    print(f"largest jump of dcl/dalpha away from the nodes, Re 6e4: {jumps}")
    assert jumps["pchip"] > 0.3
    assert jumps["tensor"] < 0.02


def test_the_rules_agree_between_rows(polars):
    """Between the rows the rules differ only in the Re slopes: within 0.002 in cl and 3e-4 in
    cd over -10..10 deg and Re 6e4..9e5 (5e-4 and 8e-5 measured)."""
    alpha = jnp.deg2rad(jnp.linspace(-10.0, 10.0, 81))[:, None]
    reynolds = jnp.geomspace(6e4, 9e5, 23)[None, :]
    (cl_p, cd_p), (cl_t, cd_t) = polars["pchip"](alpha, reynolds), polars["tensor"](alpha, reynolds)
    print(f"max |dcl| {float(jnp.max(jnp.abs(cl_p - cl_t))):.4f}, max |dcd| {float(jnp.max(jnp.abs(cd_p - cd_t))):.5f}")
    assert float(jnp.max(jnp.abs(cl_p - cl_t))) < 0.002
    assert float(jnp.max(jnp.abs(cd_p - cd_t))) < 3e-4


@pytest.mark.parametrize("point", [(4.3, 1.7e5), (-2.9, 6.5e4), (11.2, 4.4e5)], ids=["4.3deg", "-2.9deg", "11.2deg"])
def test_tensor_rule_gradients_match_central_differences(polars, point):
    polar = polars["tensor"]
    x0 = np.array([np.deg2rad(point[0]), np.log10(point[1])])

    def both(x):
        cl, cd = polar(x[0], 10.0 ** x[1])
        return jnp.stack([cl, cd])

    jac = np.asarray(jax.jacfwd(both)(jnp.asarray(x0)))
    for k, direction in enumerate(np.eye(2)):
        study = central_difference_study(lambda x: np.asarray(both(jnp.asarray(x))), x0, direction,
                                         steps=(1e-2, 1e-3, 1e-4, 1e-5, 1e-6))
        assert_gradient_matches(jac[:, k], study, rtol=1e-7, label=f"tensor polar d/d{['alpha', 'log10 Re'][k]}")


def test_bemt_with_a_tensor_polar_differentiates(polars):
    """Thrust of a "tensor" rotor against chord: exact derivative vs central differences (the
    native root finder evaluates the same rule, tests/test_bemt_native.py), and the thrust
    within 0.5 % of the "pchip" rotor's."""
    design = pj.baseline_design()
    base = pj.rotor_from_design(design, num_stations=12)

    def thrust(scale):
        r = pj.rotor_from_design(design, num_stations=12, polar=polars["tensor"])
        r = pj.Rotor(radii=r.radii, chord=r.chord * scale[0], twist=r.twist, hub_radius=r.hub_radius,
                     tip_radius=r.tip_radius, num_blades=r.num_blades, polar=r.polar)
        return pj.bemt.solve(r, v_inf=37.43, omega=design.omega).thrust

    x0 = np.array([1.0])
    exact = float(jax.grad(lambda s: thrust(s))(jnp.asarray(x0))[0])
    study = central_difference_study(lambda x: float(thrust(jnp.asarray(x))), x0, np.array([1.0]),
                                     steps=(1e-2, 1e-3, 1e-4, 1e-5))
    assert_gradient_matches(exact, study, rtol=1e-6, label="BEMT thrust, tensor polar, d/d(chord scale)")
    t_pchip = float(pj.bemt.solve(base, v_inf=37.43, omega=design.omega).thrust)
    assert float(thrust(jnp.asarray(x0))) == pytest.approx(t_pchip, rel=5e-3)


def test_bad_rule_is_named(tmp_path):
    with pytest.raises(ValueError, match="reynolds_interpolation must be one of"):
        pj.Polar.from_csv(STUDY_POLAR, reynolds_interpolation="cubic")
    config = pathlib.Path(__file__).resolve().parents[1] / "experiments" / "case1.toml"
    text = config.read_text().replace("[rotor]\n", '[rotor]\nreynolds_interpolation = "akima"\n', 1)
    text = text.replace('polar = "data/', f'polar = "{config.parent}/data/')
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    with pytest.raises(ValueError, match=r"bad\.toml.*rotor\.reynolds_interpolation must be one of"):
        pj.CaseSettings.from_toml(bad)
