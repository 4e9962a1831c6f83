"""The design problem: whole-chain gradients, scaling, validation, no retracing."""

import json

import numpy as np
import pytest
from conftest import assert_gradient_matches, central_difference_study

import proprotor_jax as pj
from proprotor_jax.problem import DesignProblem
from proprotor_jax.settings import CaseSettings


@pytest.fixture(scope="module")
def case1(case1_problem):
    return case1_problem


def test_initial_point_is_the_baseline(case1):
    x0 = case1.initial_point()
    assert x0.shape == (13,)
    lo, hi = case1.bounds
    assert np.all(lo <= x0) and np.all(x0 <= hi)
    d = case1.design_from_x(x0)
    base = pj.baseline_design()
    assert float(d.rpm) == pytest.approx(7000.0, rel=1e-12)
    np.testing.assert_allclose(np.asarray(d.chord_cp), np.asarray(base.chord_cp), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(d.twist_cp), np.asarray(base.twist_cp), rtol=1e-12)
    np.testing.assert_allclose(case1.x_from_design(d), x0, atol=1e-14)
    # at the initial design the thrust equality holds exactly (target = same model's thrust)
    f, g, _, _ = case1.objective_and_constraints(x0, gradients=False)
    assert case1.constraint_names == ("thrust",)
    assert abs(g[0]) < 1e-14
    out = case1.evaluate(x0)
    assert f == pytest.approx(-out["efficiency"])
    assert 0.5 < out["efficiency"] < 0.95 and out["thrust"] > 0


def _fd_check(prob, x, rtol):
    f, g, df, dg = prob.objective_and_constraints(x, gradients=True)
    exact = np.vstack([df, dg])  # (1 + m, 13)

    def vector(z):
        ff, gg, _, _ = prob.objective_and_constraints(np.clip(z, -0.5, 1.5), gradients=False)
        return np.concatenate([[ff], gg])

    for i in range(prob.num_variables):
        e = np.zeros(prob.num_variables)
        e[i] = 1.0
        assert_gradient_matches(exact[:, i], central_difference_study(vector, x, e, steps=(1e-3, 1e-4, 1e-5, 1e-6)),
                                rtol, label=f"d/dx[{i}]")


def test_whole_chain_gradient_fd_initial_and_perturbed(case1):
    """Objective and every constraint w.r.t. all 13 variables, 1e-6 relative (BEMT chain)."""
    x0 = case1.initial_point()
    _fd_check(case1, x0, 1e-6)
    rng = np.random.default_rng(3)
    x1 = np.clip(x0 + 0.05 * rng.normal(size=13), 0.02, 0.98)
    _fd_check(case1, x1, 1e-6)


def test_concavity_constraints_and_their_gradients():
    prob = DesignProblem(CaseSettings(name="conc", concavity=True, track_oaspl=False))
    assert prob.constraint_names == ("thrust", "chord_concavity", "twist_concavity")
    assert prob.constraint_kinds == ("eq", "ineq", "ineq")
    x0 = prob.initial_point()
    _, g, _, _ = prob.objective_and_constraints(x0, gradients=False)
    # constant chord: curvature 0 everywhere, so KS_max = ln(20)/rho exactly (slightly infeasible)
    assert g[1] == pytest.approx(np.log(20) / 100.0, rel=1e-10)
    # the baseline twist atan(P/2 pi r) is convex: the twist constraint holds
    assert g[2] < 0
    rng = np.random.default_rng(11)
    _fd_check(prob, np.clip(x0 + 0.05 * rng.normal(size=13), 0.02, 0.98), 1e-6)


def test_permissive_ks_admits_a_chord_plateau_on_the_bound():
    """The chord the lattice prefers in cases 4-6: control points 1-3 on the 5 in bound, then a
    concave fall. Its true maximum curvature is 0 (the plateau), so the conservative KS calls it
    infeasible by about ln(k)/rho and the permissive one feasible; both agree with the true
    extremes to within ln(20)/rho."""
    from proprotor_jax.io.results import curvature_extremes

    x = np.array([0.3, 1.0, 1.0, 1.0, 0.85, 0.5, 0.0, 0.6, 0.5, 0.4, 0.35, 0.3, 0.28])
    g = {}
    for side in ("conservative", "permissive"):
        prob = DesignProblem(CaseSettings(name="plateau", concavity=True, track_oaspl=False, ks_side=side))
        _, gv, _, _ = prob.objective_and_constraints(x, gradients=False)
        g[side] = dict(zip(prob.constraint_names, gv))
        ext = curvature_extremes(prob, x)
        assert ext["chord_max"] == pytest.approx(0.0, abs=1e-9)
        assert ext["ks_side"] == side
    tol = np.log(20) / 100.0
    assert 0.0 < g["conservative"]["chord_concavity"] <= tol + 1e-12
    assert -tol - 1e-12 <= g["permissive"]["chord_concavity"] < 0.0
    # the twist measure moves by exactly ln(20)/rho between the two sides
    assert g["conservative"]["twist_concavity"] - g["permissive"]["twist_concavity"] == pytest.approx(tol, rel=1e-9)
    with pytest.raises(ValueError, match="ks_side"):
        CaseSettings(ks_side="exact")


def test_per_station_concavity_constraints_and_their_gradients():
    """concavity_form = "stations": one row per interior station (the ends would duplicate
    their neighbours), equal to the unaggregated curvatures, feasible on a plateau, and exact
    gradients against central differences (step-size study), for SLSQP and for the traced
    (auglag) path alike."""
    from proprotor_jax.constraints import second_derivative
    from proprotor_jax.geometry import BASELINE_CHORD, TIP_RADIUS, rotor_from_design

    settings = CaseSettings(name="stations", concavity=True, concavity_form="stations", track_oaspl=False)
    prob = DesignProblem(settings)
    n = settings.num_stations
    assert prob.constraint_names[0] == "thrust" and len(prob.constraint_names) == 1 + 2 * (n - 2)
    assert prob.constraint_names[1] == "chord_concavity[1]" and prob.constraint_names[-1] == f"twist_concavity[{n - 2}]"
    assert set(prob.constraint_kinds[1:]) == {"ineq"}
    x = np.array([0.3, 0.7, 0.9, 0.95, 0.85, 0.5, 0.1, 0.6, 0.5, 0.4, 0.35, 0.3, 0.28])  # no ties
    _, g, _, _ = prob.objective_and_constraints(x, gradients=False)
    # independent recomputation from the rotor's stations (numpy second differences)
    rotor = rotor_from_design(prob.design_from_x(x), num_stations=n)
    r, c, t = (np.asarray(a) for a in (rotor.radii, rotor.chord, rotor.twist))
    h0, h1 = r[1:-1] - r[:-2], r[2:] - r[1:-1]
    d2 = lambda f: 2 * (f[:-2] / (h0 * (h0 + h1)) - f[1:-1] / (h0 * h1) + f[2:] / (h1 * (h0 + h1)))  # noqa: E731
    np.testing.assert_allclose(g[1:n - 1], d2(c) * TIP_RADIUS**2 / BASELINE_CHORD, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(g[n - 1:], -d2(t) * TIP_RADIUS**2, rtol=1e-10, atol=1e-10)
    assert np.asarray(second_derivative(c, r)).shape == (n,)
    _, g_traced = prob.traced_objective_and_constraints(x)
    np.testing.assert_allclose(np.asarray(g_traced), g, rtol=1e-12, atol=1e-12)
    _fd_check(prob, x, 1e-6)
    # the lattice's chord plateau on the 5 in bound: every chord row <= 0 (zero on the plateau)
    plateau = np.array([0.3, 1.0, 1.0, 1.0, 0.85, 0.5, 0.0, 0.6, 0.5, 0.4, 0.35, 0.3, 0.28])
    _, g, _, _ = prob.objective_and_constraints(plateau, gradients=False)
    assert np.max(g[1:n - 1]) <= 1e-12 and np.min(np.abs(g[1:n - 1])) <= 1e-12
    with pytest.raises(ValueError, match="concavity_form"):
        CaseSettings(concavity_form="max")


def test_one_compilation_serves_many_points(case1):
    before = case1._outputs_and_jacobian._cache_size()  # shared by every case-1 problem
    for s in np.linspace(0.1, 0.3, 4):
        case1.objective_and_constraints(np.full(13, s))
    assert case1._outputs_and_jacobian._cache_size() == max(before, 1)


def test_reported_oaspl_is_the_acoustics_of_the_design(case1):
    """Case 1 does not constrain OASPL; its reports compute it on demand (the optimizer's
    value and Jacobian calls never do). It must be the compact-F1A OASPL of the BEMT loads of
    the design, computed here through the public API, and the Jacobian must not change by
    tracking it."""
    x = np.full(13, 0.45)
    n0 = case1.num_evaluations
    reported = case1.evaluate(x)["oaspl"]
    assert case1.num_evaluations == n0 + 1
    s = case1.settings
    rotor = pj.rotor_from_design(case1.design_from_x(x), num_stations=s.num_stations)
    air = pj.Atmosphere(s.density, s.speed_of_sound, s.viscosity)
    omega = case1.design_from_x(x).omega
    sol = pj.bemt.solve(rotor, v_inf=s.v_inf, omega=omega, air=air)
    direct = pj.acoustics.rotor_oaspl(rotor, sol.Np, sol.Tp, omega, s.v_inf, s.observer, air=air,
                                      observer_moves_with_rotor=s.observer_moves_with_rotor)
    assert 60.0 < reported < 120.0
    assert abs(reported - float(direct)) < 1e-9
    quiet = DesignProblem(CaseSettings(name="quiet", track_oaspl=False))
    assert quiet.evaluate(x)["oaspl"] is None
    np.testing.assert_allclose(quiet.objective_and_constraints(x)[2], case1.objective_and_constraints(x)[2],
                               rtol=1e-13, atol=1e-15)


def test_cache_by_x(case1):
    x = np.full(13, 0.4)
    n0 = case1.num_evaluations
    case1.objective_and_constraints(x)
    case1.objective_and_constraints(x, gradients=False)
    case1.evaluate(x)
    assert case1.num_evaluations == n0 + 1


def test_bad_input(case1, tmp_path):
    with pytest.raises(ValueError, match="x"):
        case1.objective_and_constraints(np.zeros(12))
    with pytest.raises(ValueError, match="x"):
        case1.objective_and_constraints(np.full(13, np.nan))
    cfg = tmp_path / "bad.toml"
    cfg.write_text('[case]\nname = "x"\nmodle = "bemt"\n')
    with pytest.raises(ValueError, match="unknown keys"):
        DesignProblem.from_case(str(cfg))
    cfg.write_text('[case]\nmodel = "cfd"\n')
    with pytest.raises(ValueError, match="model"):
        DesignProblem.from_case(str(cfg))
    with pytest.raises(ValueError, match="config"):
        DesignProblem.from_case(str(tmp_path / "missing.toml"))
    with pytest.raises(ValueError, match="initial_rpm"):
        CaseSettings(initial_rpm=12000.0)
    with pytest.raises(ValueError, match="wake_velocity"):
        CaseSettings(wake_velocity="radial")
    with pytest.raises(ValueError, match="span_spacing"):
        CaseSettings(span_spacing="cosine")  # hub-clustered strips break the energy balance
    for bad in (0.0, -1e-3, float("nan"), "3 mm", True):
        with pytest.raises(ValueError, match="wake_core_radius"):
            CaseSettings(wake_core_radius=bad)
        with pytest.raises(ValueError, match="convection_core_radius"):
            CaseSettings(convection_core_radius=bad)


def test_result_file_roundtrip_as_initial_design(case1, tmp_path):
    """A result.json's final design can start another case (as case 3 starts from case 1)."""
    from proprotor_jax.problem import load_initial_design

    x = np.clip(case1.initial_point() + 0.03, 0, 1)
    d = case1.design_from_x(x)
    path = tmp_path / "result.json"
    path.write_text(json.dumps({"final": {"rpm": float(d.rpm), "chord_cp": np.asarray(d.chord_cp).tolist(),
                                          "twist_cp": np.asarray(d.twist_cp).tolist()}}))
    start = load_initial_design(CaseSettings(initial_design=str(path)))
    np.testing.assert_allclose(case1.x_from_design(start), x, atol=1e-12)
    with pytest.raises(ValueError, match="initial_design"):
        load_initial_design(CaseSettings(initial_design=str(tmp_path / "none.json")))


def test_reference_design_sets_targets_of_a_warm_start(case1, tmp_path):
    """A warm start (initial_design elsewhere, reference_design = "baseline") keeps the
    baseline's thrust target: the start moves, the problem does not."""
    x = np.clip(case1.initial_point() + 0.05, 0, 1)
    d = case1.design_from_x(x)
    path = tmp_path / "result.json"
    path.write_text(json.dumps({"final": {"rpm": float(d.rpm), "chord_cp": np.asarray(d.chord_cp).tolist(),
                                          "twist_cp": np.asarray(d.twist_cp).tolist()}}))
    warm = DesignProblem(case1.settings.replace(initial_design=str(path), reference_design="baseline"))
    np.testing.assert_allclose(warm.initial_point(), x, atol=1e-12)
    np.testing.assert_allclose(warm.reference_point(), case1.initial_point(), atol=1e-12)
    assert warm.thrust_target == pytest.approx(case1.thrust_target, rel=1e-12)
    # the start's own thrust differs, so a target taken from it would have shown
    assert abs(warm.initial_outputs["thrust"] - case1.thrust_target) > 1.0
    assert case1.reference_point() is None
    with pytest.raises(ValueError, match="reference_design"):
        DesignProblem(case1.settings.replace(reference_design=str(tmp_path / "none.json")))
    with pytest.raises(ValueError, match="reference_design"):
        CaseSettings(reference_design="")
