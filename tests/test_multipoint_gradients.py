"""Exact gradients of the multi-point BEMT problem (proprotor_jax.multipoint) vs central finite
differences with a step-size study (steps 1e-2 .. 1e-9, float64), on a coarse blade (10
stations): every output row (per point thrust, torque, power, efficiency, figure of merit,
helical tip Mach, the differentiated OASPL, the stall-margin KS of alpha, the curvature
measures) along each point's rpm, the
hover collective and a blade direction; and the assembled objective and constraints along a
mixed direction. A hover point (v_inf = 0, with collective, OASPL at one observer) and a
cruise point (two observers: KS max). Budget: ~2 min (two compilations)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_gradient_matches, central_difference_study

from proprotor_jax.multipoint import MultipointProblem
from proprotor_jax.multipoint_config import (
    MultipointSettings,
    Objective,
    ObjectiveTerm,
    OperatingPoint,
)
from proprotor_jax.settings import RotorConfig

# to 1e-9, not 1e-7: the chord-curvature KS (rho = 100 on O(1) curvatures) is so sharp that its
# truncation error still falls at 1e-7; its round-off rise shows at 1e-8..1e-9
STEPS = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
MIC = (4.3456, 2.2735, 2.7095)


def coarse_settings():
    hover = OperatingPoint(name="hover", v_inf=0.0, rpm_bounds=(3000.0, 9000.0), initial_rpm=5200.0,
                           collective_bounds_deg=(-20.0, 20.0), initial_collective_deg=-3.0,
                           thrust_kind="at_least", thrust_N=120.0, tip_mach_limit=0.6, alpha_limit_deg=10.0,
                           observers=(MIC,), oaspl_limit_db=80.0)
    cruise = OperatingPoint(name="cruise", v_inf=37.43234, rpm_bounds=(3000.0, 9000.0), initial_rpm=7000.0,
                            thrust_kind="equal", thrust_N="baseline", tip_mach_limit=0.7,
                            observers=(MIC, (-4.0, 3.0, 1.0)), oaspl_limit_db=85.0)
    terms = (ObjectiveTerm("figure_of_merit", "hover", 0.4, 0.7), ObjectiveTerm("efficiency", "cruise", 0.4, 0.8),
             ObjectiveTerm("power", "hover", 0.2, 3000.0))
    return MultipointSettings(rotor=RotorConfig(), points=(hover, cruise), objective=Objective("weighted", terms),
                              num_stations=10, concavity=True, concavity_form="ks")


@pytest.fixture(scope="module")
def problem():
    return MultipointProblem(coarse_settings())


def start(prob):
    """A smooth point off every PCHIP kink: the baseline's tied chord points given a curved,
    monotone taper (curved, so that the chord curvature is not identically zero)."""
    x = prob.initial_point().copy()
    chord, _ = prob.control_point_groups()
    # not 0.01 k^2: its end secants make PCHIP's three-point end slope exactly 0, a kink
    x[chord] = x[chord] + np.array([0.30, 0.22, 0.15, 0.09, 0.04, 0.0])
    return x


def check_study(exact, study, label):
    """The best step agrees to 1e-6, and the error falls from the largest step (truncation)
    to its minimum at an interior step, then rises toward the smallest (round-off): the
    comparison resolves the derivative. (An error already at 1e-9 at the largest step, or at
    1e-10 at the smallest, is at the noise floor and exempt from the shape check.)"""
    errs = assert_gradient_matches(exact, study, rtol=1e-6, label=label)
    best = int(np.argmin([e for _, e in errs]))
    assert errs[best][1] < errs[0][1] or errs[0][1] < 1e-9, label  # falls
    assert best < len(errs) - 1 or errs[best][1] < 1e-10, label  # then rises
    return errs


def test_output_rows_against_central_differences(problem):
    prob = problem
    x = start(prob)
    names = prob.output_names
    _, jac = prob.outputs(x, gradients=True)
    n = prob.num_variables
    chord, twist = prob.control_point_groups()
    blade = np.zeros(n)
    blade[chord] = np.array([0.05, -0.02, 0.03, 0.0, -0.04, 0.01])
    blade[twist] = np.linspace(-0.03, 0.04, len(twist))
    directions = {name: np.eye(n)[prob.variable_names.index(name)] for name in
                  ("hover.rpm", "hover.collective", "cruise.rpm")}
    directions["blade"] = blade
    worst = 0.0
    for label, d in directions.items():
        exact = jac @ d
        study = central_difference_study(lambda xx: prob.outputs(xx)[0], x, d, steps=STEPS)
        for i, name in enumerate(names):
            if name.startswith(("chord_d2", "twist_d2")):
                continue  # linear in the blade variables; the KS rows stand for them
            column = [(h, df[i:i + 1]) for h, df in study]
            if abs(exact[i]) <= 1e-14:  # no dependence (e.g. cruise outputs on the hover rpm)
                assert all(abs(df[0]) < 1e-8 for _, df in column), f"d{name}/d{label}"
                continue
            errs = check_study(exact[i:i + 1], column, f"d{name}/d{label}")
            worst = max(worst, min(e for _, e in errs))
    print(f"worst best-step relative error over all output rows: {worst:.2e}")
    for name in ("hover.figure_of_merit", "hover.power", "cruise.efficiency", "hover.tip_mach",
                 "hover.thrust", "cruise.thrust", "hover.oaspl", "cruise.oaspl", "hover.alpha_max"):
        assert np.any(jac[names.index(name)] != 0.0), name  # each was exercised above


def test_objective_and_constraints_against_central_differences(problem):
    prob = problem
    x = start(prob)
    f, g, df, dg = prob.objective_and_constraints(x)
    assert set(prob.constraint_names) == {"hover.thrust", "hover.tip_mach", "hover.oaspl", "hover.alpha_max",
                                          "cruise.thrust",
                                          "cruise.tip_mach", "cruise.oaspl", "chord_concavity", "twist_concavity"}
    d = np.random.default_rng(7).uniform(-1.0, 1.0, x.size) * 0.05

    def fg(xx):
        ff, gg, _, _ = prob.objective_and_constraints(xx, gradients=False)
        return np.concatenate([[ff], gg])

    exact = np.concatenate([[df @ d], dg @ d])
    study = central_difference_study(fg, x, d, steps=STEPS)
    for i, name in enumerate(("objective",) + tuple(prob.constraint_names)):
        check_study(exact[i:i + 1], [(h, v[i:i + 1]) for h, v in study], f"d{name}/dx")


def test_one_sided_gradients_match_on_a_smooth_piece(problem):
    """Off a kink the one-sided derivatives equal the two-sided ones to O(eps): the gap falls
    100-fold from eps = 1e-8 to 1e-10 (the sharp chord-curvature KS, rho = 100, has second
    derivatives ~1e4, so the gap at 1e-8 is ~1e-4)."""
    prob = problem
    x = start(prob)
    _, _, df, dg = prob.objective_and_constraints(x)
    gaps = []
    for eps in (1e-8, 1e-10):
        df1, dg1 = prob.one_sided_gradients(x, 3, 1.0, eps=eps)
        gaps.append(max(np.max(np.abs(df1 - df)), np.max(np.abs(dg1 - dg))))
    print(f"one-sided vs two-sided gradient gap: eps 1e-8: {gaps[0]:.2e}, eps 1e-10: {gaps[1]:.2e}")
    assert gaps[1] < 1e-5
    assert gaps[1] <= 0.02 * gaps[0] + 1e-9
