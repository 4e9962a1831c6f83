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
    assert len(records) == res.iterations
    assert [r["iteration"] for r in records] == list(range(1, res.iterations + 1))
    for key in ("x", "objective", "constraints", "stationarity", "feasibility", "rpm", "efficiency"):
        assert key in records[-1]
    np.testing.assert_allclose(records[-1]["x"], res.x, atol=1e-10)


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
    assert after[keep]["iteration"] == keep + 1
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
    """A run stopped after reaching a KKT point, while its tie restart was still going: the
    resumed pass (here cut short by maxiter, so unconverged) must not replace that point,
    and the point is re-verified with fresh gradients."""
    prob, res, _, out = case1_runs
    records = read_history(out / "slsqp.jsonl")
    kkt_rows = [i for i, r in enumerate(records) if r["stationarity"] <= 1e-6 and r["feasibility"] <= 1e-8]
    assert kkt_rows, "the case-1 history has no record meeting the KKT tolerances"
    head = records[: kkt_rows[0] + 1]
    # the restart's first iterate: a point away from the optimum (the initial design)
    restart = dict(records[0], iteration=head[-1]["iteration"] + 1)
    path = tmp_path / "stopped_in_restart.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in head + [restart]))
    resumed = pj.optimize(prob, method="slsqp", history_path=path, resume=True, progress=False, maxiter=2)
    assert resumed.success and "kept the KKT point of iteration" in resumed.message
    np.testing.assert_allclose(resumed.x, head[-1]["x"], atol=0)
    assert resumed.kkt["stationarity"] <= 1e-6
    # without an earlier KKT record the same cut-short resume reports failure
    path.write_text(json.dumps(restart) + "\n")
    plain = pj.optimize(prob, method="slsqp", history_path=path, resume=True, progress=False, maxiter=2)
    assert not plain.success
