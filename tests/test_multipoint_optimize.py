"""The multi-point problem under the existing optimizer machinery: it satisfies the
OptimizationProblem protocol, SLSQP converges on it to the KKT tolerances, and a run stopped
early and resumed from its history ends at the uninterrupted run's optimum. The committed
study's config (experiments/multipoint/hover_cruise.toml, w = 0.6) without its observers.
Budget: ~1.5 min (one compilation; the runs take seconds).

(A 10-station blade was tried first: SLSQP did not converge on it within 400 iterations; its
coarse hover loads are rougher in the design.)"""

from __future__ import annotations

import dataclasses
import json
import pathlib

import numpy as np
import pytest

import proprotor_jax as pj
from proprotor_jax.optimizers import OptimizationProblem, check_problem

TOLS = dict(stationarity_tol=1e-6, feasibility_tol=1e-8)


STUDY = pathlib.Path(__file__).resolve().parents[1] / "experiments" / "multipoint" / "hover_cruise.toml"


@pytest.fixture(scope="module")
def problem():
    settings = pj.read_multipoint_config(STUDY)
    quiet = tuple(dataclasses.replace(p, observers=None) for p in settings.points)  # no acoustics: faster
    return pj.MultipointProblem(settings.replace(points=quiet))


def test_satisfies_the_protocol(problem):
    assert isinstance(problem, OptimizationProblem)
    check_problem(problem)  # raises if a member is missing
    assert problem.variable_names[:3] == ("hover.rpm", "hover.collective", "cruise.rpm")
    assert problem.constraint_names == ("hover.thrust", "hover.tip_mach", "hover.alpha_max", "cruise.thrust")
    assert problem.constraint_kinds == ("eq", "ineq", "ineq", "eq")
    lower, upper = problem.bounds
    assert np.all((lower <= problem.initial_point()) & (problem.initial_point() <= upper))
    with pytest.raises(ValueError, match="x must have shape"):
        problem.check_x(np.zeros(3))


def test_slsqp_converges_and_a_resumed_run_reaches_the_same_optimum(problem, tmp_path):
    full = pj.optimize(problem, pj.SLSQP(**TOLS), progress=False)
    e = problem.evaluate(full.x)
    print(f"full run: {full.result}, {full.iterations} iterations, stationarity {full.kkt['stationarity']:.1e}, "
          f"FM {e['points']['hover']['figure_of_merit']:.4f}, eta {e['points']['cruise']['efficiency']:.4f}")
    assert full.result == "converged"
    assert full.kkt["stationarity"] <= 1e-6 and full.kkt["feasibility"] <= 1e-8
    assert e["points"]["hover"]["thrust"] == pytest.approx(147.10, rel=1e-7)
    assert e["points"]["cruise"]["thrust"] == pytest.approx(problem.thrust_required["cruise"], rel=1e-7)
    # both terms improve on the baseline blade's (FM 0.673 at 147.1 N, eta 0.796)
    assert e["points"]["hover"]["figure_of_merit"] > 0.75 and e["points"]["cruise"]["efficiency"] > 0.81

    history = tmp_path / "history.jsonl"
    stopped = pj.optimize(problem, pj.SLSQP(maxiter=5, restarts=0, **TOLS), history_path=history, progress=False)
    assert stopped.result != "converged"
    n_stopped = len(history.read_text().splitlines())
    resumed = pj.optimize(problem, pj.SLSQP(**TOLS), history_path=history, resume=True, progress=False)
    records = [json.loads(line) for line in history.read_text().splitlines()]
    print(f"stopped after {n_stopped} records; resumed: {resumed.result}, {len(records)} records, "
          f"f {resumed.history[-1]['objective']:.12f} vs {full.history[-1]['objective']:.12f}")
    assert resumed.result == "converged" and len(records) > n_stopped
    assert records[n_stopped]["iteration"] > records[n_stopped - 1]["iteration"] - 1  # the run continues
    f_full, _, _, _ = problem.objective_and_constraints(full.x, gradients=False)
    f_resumed, _, _, _ = problem.objective_and_constraints(resumed.x, gradients=False)
    assert f_resumed == pytest.approx(f_full, abs=1e-9)
    np.testing.assert_allclose(resumed.x, full.x, atol=1e-4)


def test_a_smooth_polar_lets_slsqp_converge_where_pchip_stalls(problem):
    """At w = 0.5 SLSQP from the baseline ends on a kink of cl(alpha) that the polar's "pchip"
    rule between Reynolds rows leaves (one-sided derivatives 0.12193 against 0.12091 along
    twist_cp[3], docs/studies.md; stationarity stalls at 2e-4). With the C1 "tensor" rule the
    same problem converges to the KKT tolerances, at the same figure of merit and efficiency
    to 1e-4 (the rules differ by < 5e-4 in cl)."""
    s = problem.settings
    smooth = s.replace(rotor=dataclasses.replace(s.rotor, reynolds_interpolation="tensor"),
                       objective=s.objective.with_weights([0.5, 0.5]))
    prob = pj.MultipointProblem(smooth)
    res = pj.optimize(prob, pj.SLSQP(**TOLS), progress=False)
    e = prob.evaluate(res.x, with_oaspl=False)["points"]
    print(f"tensor polar, w = 0.5: {res.result}, {res.iterations} iterations, stationarity "
          f"{res.kkt['stationarity']:.1e}, FM {e['hover']['figure_of_merit']:.6f}, eta {e['cruise']['efficiency']:.6f}")
    assert res.result == "converged"
    assert res.kkt["stationarity"] <= 1e-6 and res.kkt["feasibility"] <= 1e-8
    committed = json.loads((STUDY.parents[1] / "results" / "multipoint_bemt" / "w_0.50" / "result.json").read_text())
    assert e["hover"]["figure_of_merit"] == pytest.approx(committed["final"]["points"]["hover"]["figure_of_merit"], abs=1e-4)
    assert e["cruise"]["efficiency"] == pytest.approx(committed["final"]["points"]["cruise"]["efficiency"], abs=1e-4)


def test_a_new_weight_or_target_compiles_nothing(problem):
    """The objective weights, thrust targets, limits, bounds and names are host-side: a problem
    built from settings that differ only in those reuses the compiled programs (traced once)."""
    from proprotor_jax.multipoint import TRACES

    s = problem.settings
    problem.objective_and_constraints(problem.initial_point(), gradients=True)  # compiled here at the latest
    before = dict(TRACES)
    hover = dataclasses.replace(s.point("hover"), thrust_N=150.0, tip_mach_limit=0.55, description="other")
    other = pj.MultipointProblem(s.replace(name="renamed", objective=s.objective.with_weights([0.2, 0.8]),
                                           points=(hover, s.point("cruise"))))
    x = other.initial_point() + 0.01
    f, g, df, dg = other.objective_and_constraints(x, gradients=True)
    assert TRACES == before
    assert other.thrust_required["hover"] == 150.0 and np.all(np.isfinite(df)) and np.all(np.isfinite(dg))
    # the control: a change the traced function reads (the hover point's flight speed) traces again
    climb = dataclasses.replace(s.point("hover"), v_inf=1.0)
    pj.MultipointProblem(s.replace(points=(climb, s.point("cruise")))).objective_and_constraints(x, gradients=False)
    assert TRACES["values"] == before["values"] + 1


def test_concavity_rows_per_station_at_the_baseline(problem):
    """concavity_form "stations": one row per interior station, host-side (no new program). At
    the baseline blade the chord is constant (c'' = 0: rows 0) and the twist atan(P / (2 pi r))
    is convex in r (theta'' = 16 pi^3 P r / (4 pi^2 r^2 + P^2)^2 > 0: rows -theta'' R^2 < 0)."""
    from proprotor_jax.multipoint import TRACES

    problem.objective_and_constraints(problem.initial_point(), gradients=True)  # compiled here at the latest
    before = dict(TRACES)
    s = problem.settings.replace(concavity=True, concavity_form="stations")
    prob = pj.MultipointProblem(s)
    n = s.num_stations - 2
    names = prob.constraint_names
    assert names[-2 * n:] == tuple(f"chord_concavity[{i}]" for i in range(1, n + 1)) + tuple(
        f"twist_concavity[{i}]" for i in range(1, n + 1))
    _, g, _, dg = prob.objective_and_constraints(prob.initial_point())
    chord_rows, twist_rows = g[-2 * n:-n], g[-n:]
    np.testing.assert_allclose(chord_rows, 0.0, atol=1e-9)
    assert np.all(twist_rows < 0)
    assert dg.shape == (len(names), prob.num_variables)
    assert TRACES == before


def _quiet_copy(tmp_path, **replace):
    """The committed study's config in tmp_path: absolute polar path, no observers (no
    acoustics: the fixture's compiled programs serve it), and ``replace``'s text edits."""
    text = STUDY.read_text().replace('"../data/', f'"{STUDY.parent.parent}/data/')
    text = "\n".join(line for line in text.splitlines() if not line.startswith("observer"))
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "study.toml"
    path.write_text(text + "\n")
    return path


def test_cli_runs_a_multipoint_config_into_a_folder_and_guards_its_resume(problem, tmp_path, capsys):
    """``proprotor-jax optimize`` of a config with [[operating_point]] tables: converged from
    the baseline at the committed w = 0.6 front point (reached there from another start, the
    w = 0.7 optimum); the files written; a resume with another iteration limit continues, one
    under another hover thrust is refused before anything runs; the augmented Lagrangian
    reaches the same optimum; the figures are redrawn from the folder."""
    from proprotor_jax import cli

    out = tmp_path / "run"
    assert cli.main(["optimize", str(_quiet_copy(tmp_path)), "--out", str(out), "--quiet"]) == 0
    assert {p.name for p in out.iterdir()} >= {"settings.json", "history.jsonl", "result.json", "design.png",
                                                "convergence.png"}
    record = json.loads((out / "result.json").read_text())
    assert record["result"] == "converged" and record["stationarity"] <= 1e-6 and record["feasibility"] <= 1e-8
    committed = json.loads((STUDY.parents[1] / "results" / "multipoint_bemt" / "w_0.60" / "result.json").read_text())
    for point, key in (("hover", "figure_of_merit"), ("cruise", "efficiency")):
        assert record["final"]["points"][point][key] == pytest.approx(committed["final"]["points"][point][key], abs=1e-6)
    assert record["final"]["points"]["hover"]["regime"] == "propulsive"
    summary = json.loads(capsys.readouterr().out)
    assert summary["points"]["hover"]["thrust"] == pytest.approx(147.10, rel=1e-7)

    records = len((out / "history.jsonl").read_text().splitlines())
    assert cli.main(["optimize", str(_quiet_copy(tmp_path)), "--out", str(out), "--quiet", "--resume",
                     "--maxiter", "400"]) == 0
    assert len((out / "history.jsonl").read_text().splitlines()) >= records
    capsys.readouterr()
    heavier = _quiet_copy(tmp_path, **{"thrust_N = 147.10": "thrust_N = 150.0"})
    assert cli.main(["optimize", str(heavier), "--out", str(out), "--quiet", "--resume"]) == 2
    err = capsys.readouterr().err
    assert "cannot resume" in err and "different settings for ['points']" in err
    # the augmented Lagrangian (--method auglag) reaches the same optimum
    other = tmp_path / "auglag"
    assert cli.main(["optimize", str(_quiet_copy(tmp_path)), "--out", str(other), "--method", "auglag",
                     "--quiet"]) == 0
    by_auglag = json.loads((other / "result.json").read_text())
    assert by_auglag["method"] == "auglag" and by_auglag["result"] == "converged"
    for point, key in (("hover", "figure_of_merit"), ("cruise", "efficiency")):
        assert by_auglag["final"]["points"][point][key] == pytest.approx(record["final"]["points"][point][key],
                                                                         abs=1e-6)
    # the figures are redrawn from the folder and the config
    (out / "design.png").unlink()
    assert cli.main(["figures", str(out)]) == 2
    assert "--config:" in capsys.readouterr().err
    assert cli.main(["figures", str(out), "--config", str(_quiet_copy(tmp_path))]) == 0
    assert (out / "design.png").is_file()


def test_a_point_without_thrust_reports_no_efficiency(problem):
    """The baseline blade at 3500 rpm in cruise windmills (thrust and shaft power < 0): the
    efficiency and figure of merit are undefined there and reported as None with the regime,
    not as the 0 the optimizer's objective holds."""
    x = problem.x_from_physical(problem.baseline_physical(rpms=[5000.0, 3500.0], collectives_rad=[0.0, 0.0]))
    points = problem.evaluate(x, with_oaspl=False)["points"]
    cruise = points["cruise"]
    assert cruise["thrust"] < 0 and cruise["power"] < 0
    assert cruise["regime"] == "no thrust" and cruise["efficiency"] is None and cruise["figure_of_merit"] is None
    assert points["hover"]["regime"] == "propulsive" and 0.5 < points["hover"]["figure_of_merit"] < 1.0
    assert problem.progress_report(x)["cruise.efficiency"] == 0.0
