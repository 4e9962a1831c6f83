"""Case 1 end to end: SLSQP and the augmented Lagrangian, KKT measures, resume, history."""

import json

import numpy as np
import pytest

import proprotor_jax as pj
from proprotor_jax.optimizers import read_history
from proprotor_jax.optimizers.kkt import kkt_measures


@pytest.fixture(scope="module")
def case1_runs(tmp_path_factory, case1_problem):
    prob = case1_problem
    out = tmp_path_factory.mktemp("case1")
    slsqp = pj.optimize(prob, method="slsqp", history_path=out / "slsqp.jsonl", progress=False)
    auglag = pj.optimize(prob, method="auglag", history_path=out / "auglag.jsonl", progress=False)
    return prob, slsqp, auglag, out


def test_kkt_measures_on_an_analytic_problem():
    """min (x0-2)^2 + (x1-2)^2 s.t. x0 + x1 = 2, 0 <= x <= 3: x* = (1, 1), lambda = 2."""
    x = np.array([1.0, 1.0])
    df = 2 * (x - 2)
    k = kkt_measures(x, df, g=[x.sum() - 2], dg=[[1.0, 1.0]], kinds=["eq"], lower=[0, 0], upper=[3, 3])
    assert k["stationarity"] < 1e-14 and k["feasibility"] < 1e-14
    assert k["multipliers"][0] == pytest.approx(2.0)
    # an active bound: min (x-(-1))^2 on [0, 1]: x* = 0 with bound multiplier 2 (lower)
    k = kkt_measures([0.0], [2.0], g=[], dg=np.zeros((0, 1)), kinds=[], lower=[0.0], upper=[1.0])
    assert k["stationarity"] < 1e-14 and k["bound_multipliers"][0] == pytest.approx(-2.0)
    # a non-stationary point is detected
    k = kkt_measures([0.5], [2.0], g=[], dg=np.zeros((0, 1)), kinds=[], lower=[0.0], upper=[1.0])
    assert k["stationarity"] == pytest.approx(2.0)


def test_case1_slsqp_converges_to_a_verified_optimum(case1_runs):
    prob, res, _, _ = case1_runs
    x0 = prob.initial_point()
    e0, e1 = prob.evaluate(x0), prob.evaluate(res.x)
    print(f"case1 SLSQP: eta {e0['efficiency']:.6f} -> {e1['efficiency']:.6f}, rpm {e0['rpm']:.1f} -> "
          f"{e1['rpm']:.1f}, iterations {res.iterations}, nfev {res.function_evaluations}, "
          f"stationarity {res.kkt['stationarity']:.2e}, feasibility {res.kkt['feasibility']:.2e}, "
          f"{res.wall_time_s:.2f} s")
    assert res.success and res.optimizer_success
    assert res.kkt["stationarity"] <= 1e-6
    assert abs(e1["thrust"] - prob.thrust_target) / prob.thrust_target <= 1e-8
    assert e1["efficiency"] > e0["efficiency"]
    assert e1["rpm"] < e0["rpm"]
    # the study's qualitative result: chord at its lower bound at hub and tip
    assert res.x[1] < 1e-6 and res.x[6] < 1e-6
    assert 0 in res.kkt["active_bounds"]["lower"] or res.x[1] < 1e-6
    assert res.active_constraints == ["thrust"]


def test_auglag_reaches_the_slsqp_optimum(case1_runs):
    prob, slsqp, auglag, _ = case1_runs
    e_s, e_a = prob.evaluate(slsqp.x)["efficiency"], prob.evaluate(auglag.x)["efficiency"]
    print(f"case1: SLSQP eta {e_s:.8f} ({slsqp.iterations} it, {slsqp.wall_time_s:.2f} s) vs auglag "
          f"{e_a:.8f} ({auglag.iterations} outer, {auglag.function_evaluations} fev, {auglag.wall_time_s:.2f} s); "
          f"auglag stationarity {auglag.kkt['stationarity']:.2e}, feasibility {auglag.kkt['feasibility']:.2e}")
    assert abs(e_s - e_a) <= 1e-4
    assert auglag.kkt["feasibility"] <= 1e-6


def test_history_written_per_iteration(case1_runs):
    _, res, _, out = case1_runs
    records = read_history(out / "slsqp.jsonl")
    # iteration 0 is the start point, then one record per SLSQP iteration: the iterate its
    # line search accepted (or, for the last one, the trial point that met the KKT stop)
    assert [r["iteration"] for r in records] == list(range(0, res.iterations + 1))
    np.testing.assert_allclose(records[0]["x"], res.history[0]["x"])
    np.testing.assert_allclose(records[0]["x"], case1_runs[0].initial_point(), atol=1e-15)
    assert not any(r.get("line_search_trial") for r in records[:-1])
    for key in ("x", "objective", "constraints", "stationarity", "feasibility", "rpm", "efficiency"):
        assert key in records[-1]
    np.testing.assert_allclose(records[-1]["x"], res.x, atol=1e-10)


def test_slsqp_stops_at_the_first_verified_kkt_point(case1_runs):
    """SLSQP stops at the first iterate that meets the KKT tolerances and has no tie the
    one-sided check rejects, instead of running on to scipy's own objective-change test.
    Every earlier iterate meeting the tolerances must carry ties (case 1: chord points 5-6 on
    the lower bound, which the check rejects)."""
    from proprotor_jax.optimizers.ties import tied_points_on_bounds

    prob, res, _, out = case1_runs
    records = read_history(out / "slsqp.jsonl")
    assert res.message == f"KKT tolerances met at iteration {res.iterations}"
    meets = [r["stationarity"] <= 1e-6 and r["feasibility"] <= 1e-8 for r in records]
    assert meets[-1]
    earlier = [r for r, m in zip(records[:-1], meets[:-1]) if m]
    print(f"stopped at iteration {res.iterations}; earlier KKT iterates with ties: "
          f"{[r['iteration'] for r in earlier]}")
    for r in earlier:
        tied, _ = tied_points_on_bounds(prob, np.asarray(r["x"]))
        assert tied


def test_resume_after_a_kill_gives_the_same_result(case1_runs, tmp_path):
    """Keep only the first third of the history (as a killed run leaves it, with a torn last
    line), resume, and compare with the uninterrupted run."""
    prob, res, _, out = case1_runs
    lines = (out / "slsqp.jsonl").read_text().splitlines()
    keep = max(1, len(lines) // 3)
    path = tmp_path / "killed.jsonl"
    path.write_text("\n".join(lines[:keep]) + "\n" + lines[keep][: len(lines[keep]) // 2])
    fresh = prob  # same compiled problem; the resumed run starts from the file's last record
    resumed = pj.optimize(fresh, method="slsqp", history_path=path, resume=True, progress=False)
    e_full, e_res = prob.evaluate(res.x)["efficiency"], fresh.evaluate(resumed.x)["efficiency"]
    print(f"resume from iteration {keep}: eta {e_res:.10f} vs uninterrupted {e_full:.10f}")
    assert resumed.success
    assert abs(e_full - e_res) < 1e-8
    np.testing.assert_allclose(resumed.x, res.x, atol=1e-4)
    after = read_history(path)
    assert after[keep]["iteration"] == keep  # records 0 .. keep - 1 were kept
    # evaluation counts continue those of the killed run instead of restarting
    assert after[keep]["function_evaluations"] > after[keep - 1]["function_evaluations"]
    assert resumed.function_evaluations >= after[-1]["function_evaluations"]


def test_evaluation_counts_of_a_history_written_by_several_processes():
    """Older histories restart their counts in each resumed process; newer ones are cumulative."""
    from proprotor_jax.optimizers.common import evaluations_before
    per_process = [{"function_evaluations": n} for n in (2, 5, 9, 3, 4, 1)]  # 9 + 4 + 1
    assert evaluations_before(per_process) == 14
    mixed = per_process + [{"function_evaluations": 17, "cumulative_counts": True}]
    assert evaluations_before(mixed) == 17
    assert evaluations_before([]) == 0


def test_resume_during_a_tie_restart_keeps_the_earlier_kkt_point(case1_runs, tmp_path):
    """A run stopped after reaching a KKT point, while a restart was still going: the resumed
    pass (here cut short by maxiter, so unconverged) must not replace that point, and the
    point is re-verified with fresh gradients. Case 1's first pass stops at a tie (chord
    control points 5-6 both on the lower bound) that fails the one-sided check; its restart
    reaches the optimum without the tie."""
    prob, res, _, out = case1_runs
    records = read_history(out / "slsqp.jsonl")
    kkt_rows = [i for i, r in enumerate(records) if r["stationarity"] <= 1e-6 and r["feasibility"] <= 1e-8]
    assert kkt_rows, "the case-1 history has no record meeting the KKT tolerances"
    # the restart's first iterate: a point away from the optimum (the initial design)
    path = tmp_path / "stopped_in_restart.jsonl"

    def resume_after(row):
        head = records[: row + 1]
        path.write_text("".join(json.dumps(r) + "\n" for r in head + [dict(records[0], iteration=len(head) + 1)]))
        return head[-1], pj.optimize(prob, method="slsqp", history_path=path, resume=True, progress=False,
                                     maxiter=2)

    kept, resumed = resume_after(kkt_rows[-1])
    assert resumed.success and "kept the KKT point of iteration" in resumed.message
    np.testing.assert_allclose(resumed.x, kept["x"], atol=0)
    assert resumed.kkt["stationarity"] <= 1e-6 and resumed.kkt["tie_check"] is None
    tied_first = kkt_rows[0]
    if records[tied_first]["x"][5] == records[tied_first]["x"][6] == 0.0:
        kept, resumed = resume_after(tied_first)
        check = resumed.kkt["tie_check"]
        print(f"first-pass tie at iteration {kept['iteration']}: one-sided check {check}")
        assert check["indices"] == [5, 6] and not check["passed"] and not resumed.success
    # without an earlier KKT record the same cut-short resume reports failure
    path.write_text(json.dumps(dict(records[0], iteration=1)) + "\n")
    plain = pj.optimize(prob, method="slsqp", history_path=path, resume=True, progress=False, maxiter=2)
    assert not plain.success


def test_one_sided_tie_check_matches_one_sided_differences(case1_problem):
    """At chord control points tied on the lower bound, D_i of the one-sided check equals the
    one-sided finite difference of L = f + lambda . g along the inward move (step-size study),
    while the plain gradient at the tie can take the other branch."""
    from proprotor_jax.optimizers.ties import one_sided_tie_check, tied_points_on_bounds
    prob = case1_problem
    x = prob.initial_point()
    x[1:4] = (0.2, 0.35, 0.5)   # free chord control points (the initial ones are all equal)
    x[4:7] = 0.0   # chord control points 4-6 on the 1 in lower bound: a three-point tie
    tied, on_bounds = tied_points_on_bounds(prob, x)
    assert tied == [4, 5, 6] and on_bounds
    lam = np.array([0.3])  # any multiplier: the identity D_i = s_i dL/dx_i holds for all
    d = one_sided_tie_check(prob, x, lam)

    def lagrangian(z):
        f, g, _, _ = prob.objective_and_constraints(z, gradients=False)
        return f + lam @ g

    l0 = lagrangian(x)
    for i, d_i in d.items():
        errs = []
        for h in (1e-3, 1e-4, 1e-5):
            z = x.copy()
            z[i] += h
            errs.append(abs((lagrangian(z) - l0) / h - d_i))
        print(f"x{i}: D = {d_i:+.6e}, one-sided FD errors {errs}")
        assert errs[-1] < 1e-4 * max(1.0, abs(d_i)) and errs[-1] < errs[0]
    _, _, df, dg = prob.objective_and_constraints(x, gradients=True)
    at_tie = np.asarray(df) + lam @ np.asarray(dg)
    # the end of the tie (x4, next to a free point) is where the two branches differ
    assert abs(at_tie[4] - d[4]) > 1e-3 * abs(d[4])
    with pytest.raises(ValueError, match="off the bounds"):
        z = x.copy()
        z[2:4] = 0.5
        one_sided_tie_check(prob, z, lam)


def test_one_sided_gradients_match_a_model_run_at_the_probe(case1_problem):
    """DesignProblem.one_sided_gradients (the model's station derivatives at x chained with
    the spline's at x + s eps e_i, no model run) equals the full gradient of a model run at
    that probe, to O(eps), at each point of a three-point tie and a free point, and leaves the
    cache at x (the optimizer's next request at x costs nothing)."""
    prob = case1_problem
    x = prob.initial_point()
    x[1:4] = (0.2, 0.35, 0.5)
    x[4:7] = 0.0
    eps = 1e-8
    prob.objective_and_constraints(x)
    runs = prob.num_evaluations
    chained = {i: prob.one_sided_gradients(x, i, 1.0, eps) for i in (3, 4, 5, 6)}
    assert prob.num_evaluations == runs  # no model run, and x still cached
    for i, (df, dg) in chained.items():
        _, _, df_run, dg_run = prob.objective_and_constraints(x + eps * np.eye(13)[i], gradients=True)
        np.testing.assert_allclose(df, df_run, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(dg, dg_run, rtol=1e-6, atol=1e-9)
    # at the tie the plain gradient differs from the one-sided one: the check is not vacuous
    _, _, df_tie, _ = prob.objective_and_constraints(x, gradients=True)
    assert abs(df_tie[4] - chained[4][0][4]) > 1e-3 * abs(chained[4][0][4])
    for bad, match in (({"index": 13}, "index"), ({"index": 2, "sign": 0.5}, "sign"),
                       ({"index": 2, "eps": 1e-2}, "eps")):
        with pytest.raises(ValueError, match=match):
            prob.one_sided_gradients(x, **{"sign": 1.0, **bad})


def test_one_sided_tie_check_prices_inequalities_only_toward_violation():
    """With inequalities, D_i is the one-sided derivative of
    Phi(z) = f + sum_eq lam g + sum_ineq lam max(0, g(z) - g(x)) along the inward move: an
    active inequality that the move relaxes earns nothing (step-size study). Case 4's plateau:
    chord control points 1-3 tied on the 5 in bound, per-station curvature rows active there."""
    from proprotor_jax.optimizers.ties import one_sided_tie_check, tied_points_on_bounds
    from proprotor_jax.settings import CaseSettings

    prob = pj.DesignProblem(CaseSettings(name="plateau", concavity=True, concavity_form="stations",
                                         track_oaspl=False))
    x = np.array([0.3, 1.0, 1.0, 1.0, 0.85, 0.5, 0.1, 0.6, 0.5, 0.4, 0.35, 0.3, 0.28])
    tied, on_bounds = tied_points_on_bounds(prob, x)
    assert tied == [1, 2, 3] and on_bounds
    m = len(prob.constraint_names)
    lam = np.zeros(m)
    lam[0] = -0.06                       # thrust (equality): any sign
    lam[1:5] = [7e-5, 2e-5, 3e-5, 1e-5]  # the curvature rows of the plateau stations
    d = one_sided_tie_check(prob, x, lam)
    is_eq = np.array([k == "eq" for k in prob.constraint_kinds])
    _, g0, _, _ = prob.objective_and_constraints(x, gradients=False)

    def phi(z):
        f, g, _, _ = prob.objective_and_constraints(z, gradients=False)
        return f + np.sum(np.where(is_eq, lam * g, lam * np.maximum(g - g0, 0.0)))

    phi0 = phi(x)
    relaxed = 0
    for i, d_i in d.items():
        s = -1.0  # all three sit on the upper bound
        errs = []
        for h in (1e-4, 1e-5, 1e-6):
            z = x.copy()
            z[i] += s * h
            errs.append(abs((phi(z) - phi0) / h - d_i))
        _, _, _, dg = prob.objective_and_constraints(x + s * 1e-8 * np.eye(13)[i], gradients=True)
        relaxed += int(np.any((s * np.asarray(dg)[1:5, i] < 0) & (lam[1:5] > 0)))
        print(f"x{i}: D = {d_i:+.6e}, one-sided FD errors {errs}")
        assert errs[-1] < 1e-5 * max(1.0, abs(d_i)) and errs[-1] < errs[0]
    assert relaxed > 0  # the test exercises the relaxed-inequality branch
    with pytest.raises(ValueError, match="multipliers"):
        one_sided_tie_check(prob, x, -np.abs(lam) - 1e-3)
