"""The value-only path of DesignProblem: the optimizer's value requests run a program without a
reverse pass, and return what the full program returns.

Two problems of the same case share their compiled programs but not their caches, so one can
take the value-only path at a point while the other takes the full path there.
"""

import numpy as np
import pytest
from conftest import assert_gradient_matches, central_difference_study

from proprotor_jax.problem import DesignProblem


@pytest.fixture(scope="module")
def problems():
    """name -> two problems of that case (case1: OASPL reported only; case1_noise: OASPL
    constrained), built on first use."""
    built = {}

    def get(case):
        if case not in built:
            built[case] = (DesignProblem.from_case(case), DesignProblem.from_case(case))
        return built[case]

    return get


def _fresh_point(prob, seed):
    rng = np.random.default_rng(seed)
    return np.clip(prob.initial_point() + 0.03 * rng.standard_normal(prob.num_variables), 0.0, 1.0)


@pytest.mark.parametrize("case", ["case1", "case1_noise"])
def test_value_only_equals_full_path(problems, case):
    values_first, full_first = problems(case)
    x = _fresh_point(values_first, 1)
    grads = values_first.num_gradient_evaluations
    f, g, df, dg = values_first.objective_and_constraints(x, gradients=False)
    assert df is None and dg is None
    assert values_first.num_gradient_evaluations == grads  # no Jacobian was computed
    f_full, g_full, _, _ = full_first.objective_and_constraints(x, gradients=True)
    assert abs(f - f_full) <= 1e-12
    np.testing.assert_allclose(g, g_full, rtol=0, atol=1e-12)
    assert g.shape == (len(values_first.constraint_names),)


@pytest.mark.parametrize("case", ["case1", "case1_noise"])
def test_jacobian_after_a_value_request_equals_a_fresh_full_call(problems, case):
    values_first, full_first = problems(case)
    x = _fresh_point(values_first, 2)
    runs, grads = values_first.num_evaluations, values_first.num_gradient_evaluations
    f, g, _, _ = values_first.objective_and_constraints(x, gradients=False)
    f2, g2, df, dg = values_first.objective_and_constraints(x, gradients=True)
    assert (f2, g2.tolist()) == (f, g.tolist())  # the values first computed at x are kept
    assert values_first.num_evaluations == runs + 1  # one point
    assert values_first.num_gradient_evaluations == grads + 1  # one Jacobian
    _, _, df_full, dg_full = full_first.objective_and_constraints(x, gradients=True)
    np.testing.assert_allclose(df, df_full, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(dg, dg_full, rtol=1e-12, atol=1e-15)
    # and the evaluation reports the same physics whichever path filled the cache
    for key in ("efficiency", "thrust", "torque", "oaspl"):
        assert values_first.evaluate(x)[key] == pytest.approx(full_first.evaluate(x)[key], rel=1e-12)


def test_noise_constraint_gradient_matches_central_differences(problems):
    """case1_noise: the tonal OASPL row of the Jacobian (the acoustics reversed once, then
    chained through the BEMT) against a central-difference step study of the value path."""
    prob = problems("case1_noise")[0]
    assert prob.constraint_names[-1] == "oaspl"
    x = _fresh_point(prob, 3)
    _, _, _, dg = prob.objective_and_constraints(x, gradients=True)
    rng = np.random.default_rng(4)
    for name, d in {"rpm": np.eye(13)[0], "chord cp 3": np.eye(13)[3],
                    "random": rng.standard_normal(13) / np.sqrt(13)}.items():
        study = central_difference_study(
            lambda z: prob.objective_and_constraints(z, gradients=False)[1][-1], x, d,
            steps=(1e-3, 1e-4, 1e-5, 1e-6))
        assert_gradient_matches(dg[-1] @ d, study, 1e-6, label=f"case1_noise oaspl along {name}")
