"""Every committed optimization result re-evaluates at its final design.

For each experiments/results/<case>/result.json (and each timing rerun,
experiments/results/timing_reruns/<case>/result.json, and each study the docs cite,
experiments/results/lattice_convergence/<study>/result.json with its config in
experiments/studies/): rebuild the case's problem from its config,
evaluate the committed final design, and check that

- the model gives the committed efficiency, thrust and torque (and OASPL when reported);
- the constraints hold (violation <= 1e-6, the issue's acceptance level) and the committed
  active constraints are the ones active now;
- the KKT measures, recomputed here from fresh gradients, meet the acceptance levels
  (stationarity <= 1e-5 on the scaled problem), so "converged" is not just a flag in a file;
- where control points tie on bounds (PCHIP's non-differentiable points), the one-sided tie
  check recomputed here passes and matches the committed one.

BEMT results run in the default suite (about 10 s each); vortex-lattice results (one
paper-size UVLM evaluation and its gradient each, about a minute) are marked slow.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

import proprotor_jax as pj
from proprotor_jax.optimizers.common import kkt_at
from proprotor_jax.optimizers.ties import one_sided_tie_check, tied_points_on_bounds

RESULTS = pathlib.Path(__file__).resolve().parents[1] / "experiments" / "results"
STATIONARITY_ACCEPT = 1e-5
FEASIBILITY_ACCEPT = 1e-6


def _committed():
    params = []
    # the committed runs, and the fresh timing reruns of experiments/results/timing_reruns/
    # and the studies the docs cite (their configs in experiments/studies/)
    for path in (sorted(RESULTS.glob("*/result.json")) + sorted(RESULTS.glob("timing_reruns/*/result.json"))
                 + sorted(RESULTS.glob("lattice_convergence/*/result.json"))):
        result = json.loads(path.read_text())
        marks = [pytest.mark.slow] if result["model"] != "bemt" else []
        params.append(pytest.param(path, id=str(path.parent.relative_to(RESULTS)), marks=marks))
    return params


def _config_of(case: str) -> str:
    """A case's config: experiments/<case>.toml, else a study's experiments/studies/<case>.toml."""
    study = RESULTS.parent / "studies" / f"{case}.toml"
    return str(study) if not (RESULTS.parent / f"{case}.toml").is_file() and study.is_file() else case


def test_results_exist():
    # the BEMT case at least is committed; an empty parametrization would pass silently
    assert (RESULTS / "case1" / "result.json").is_file()


@pytest.mark.parametrize("path", _committed())
def test_committed_result_reevaluates(path):
    result = json.loads(path.read_text())
    # "case" is the config's name (an auglag run of case 2 records "case2")
    prob = pj.DesignProblem.from_case(_config_of(result["case"]))
    assert result["success"], result["message"]
    x = np.asarray(result["x"], dtype=float)
    final = result["final"]
    now = prob.evaluate(x)
    for key in ("efficiency", "thrust", "torque"):
        assert now[key] == pytest.approx(final[key], rel=1e-8, abs=1e-10), key
    if final.get("oaspl") is not None and now.get("oaspl") is not None:
        assert now["oaspl"] == pytest.approx(final["oaspl"], abs=1e-6)
    assert prob.thrust_target == pytest.approx(result["thrust_target"], rel=1e-10)

    _, g, kkt = kkt_at(prob, x)
    print(f"{path.parent.name}: eta {now['efficiency']:.6f}, T {now['thrust']:.4f} N, "
          f"stationarity {kkt['stationarity']:.2e}, feasibility {kkt['feasibility']:.2e}, "
          f"active {kkt['active_constraints']}")
    assert kkt["feasibility"] <= FEASIBILITY_ACCEPT
    assert kkt["stationarity"] <= STATIONARITY_ACCEPT
    recorded_lam = np.asarray(result["kkt"]["multipliers"], dtype=float)
    if sorted(kkt["active_constraints"]) != sorted(result["active_constraints"]):
        # A degenerate active set (e.g. curvature rows at a plateau on a bound, whose
        # gradients are linearly dependent with the bounds'): the multipliers are not unique
        # and the fit's choice moves with round-off (timing_reruns/case5: chord_concavity[10]
        # carries 4e-5 in the recorded fit, 0 in today's). Accept that only where the names
        # that differ are geometrically active and the recorded multipliers still certify x
        # with today's gradients.
        differ = set(kkt["active_constraints"]) ^ set(result["active_constraints"])
        gap = {n: float(g[prob.constraint_names.index(n)]) for n in differ}
        assert all(v >= -1e-6 for v in gap.values()), f"active sets differ off the boundary: {gap}"
        _, _, df, dg = prob.objective_and_constraints(x, gradients=True)
        residual = df + np.asarray(dg).T @ recorded_lam + np.asarray(result["kkt"]["bound_multipliers"])
        print(f"  active sets differ in {sorted(differ)}; recorded multipliers: stationarity "
              f"{np.max(np.abs(residual)):.2e}")
        assert np.max(np.abs(residual)) <= STATIONARITY_ACCEPT
    # control points tied on bounds: the one-sided check, recomputed (it must have been run)
    tied, on_bounds = tied_points_on_bounds(prob, x)
    if tied:
        assert on_bounds, f"ties off the bounds at {tied}: not verifiable by the one-sided check"
        assert result["kkt"].get("tie_check") is not None, "a tied result without its tie check"
        d = one_sided_tie_check(prob, x, kkt["multipliers"])
        print(f"  one-sided tie check: {({i: round(v, 6) for i, v in d.items()})}")
        assert min(d.values()) >= -STATIONARITY_ACCEPT
        # the recorded check, recomputed with the recorded multipliers. Results before
        # 2026-12-17 took the derivatives from a model run at each probe x + 1e-8 inward; the
        # check now chains the model's derivatives at x with the spline's at the probe (no
        # model run). The two differ by up to 1.2e-4 relative on the isolated-rotor cases
        # (case2_auglag, chord point 3; 2e-10 on case 6): the model's gradient changes that
        # much over the probe's 1e-8 step there. Hence rtol 1e-3, not round-off.
        d_recorded = one_sided_tie_check(prob, x, recorded_lam)
        np.testing.assert_allclose(list(d_recorded.values()),
                                   result["kkt"]["tie_check"]["one_sided_lagrangian_derivatives"],
                                   rtol=1e-3, atol=1e-9)
    # the concavity the constraints stand for, checked on the unaggregated curvatures: exact
    # per station or with the conservative KS; within ln(n)/rho of the wrong sign with the
    # permissive KS
    s = prob.settings
    if s.concavity:
        from proprotor_jax.io.results import curvature_extremes

        ext = curvature_extremes(prob, x)
        exact = s.concavity_form == "stations" or s.ks_side == "conservative"
        slack = 0.0 if exact else np.log(s.num_stations) / s.ks_rho
        print(f"  true curvature extremes: chord max {ext['chord_max']:.3e}, twist min {ext['twist_min']:.3e}")
        assert ext["chord_max"] <= slack + FEASIBILITY_ACCEPT
        assert ext["twist_min"] >= -slack - FEASIBILITY_ACCEPT
        for key in ("chord_max", "twist_min"):
            assert ext[key] == pytest.approx(result["curvature_extremes"][key], abs=1e-10), key
