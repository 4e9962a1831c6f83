"""Sweeps (proprotor_jax.sweeps): the sweep file, tasks on a Dask LocalCluster of 2 workers
(same iterates as sequential runs, a killed worker loses nothing, a failing task is recorded
while the others finish, resume skips finished tasks) and design evaluations sharded over 2
host devices (in a subprocess: the device count is fixed when JAX starts).

The Dask tests share one LocalCluster (module fixture) and use case 1 (BEMT); runs are cut
short with maxiter except where a converged optimum is compared (the killed-worker test).
"""

from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from proprotor_jax.problem import experiments_dir
from proprotor_jax.settings import CaseSettings
from proprotor_jax.sweeps import SweepSpec, physical_bounds, run_sweep, worker_environment

REPO = pathlib.Path(__file__).resolve().parents[1]
CASE1 = experiments_dir() / "case1.toml"
CLI_FILES = ("settings.json", "history.jsonl", "result.json", "design.png", "convergence.png")


def _sweep_file(tmp_path, text, name="sweep.toml", base=CASE1):
    path = tmp_path / name
    path.write_text(f'[sweep]\nbase = "{base}"\n' + text)
    return path


# ---- the sweep file --------------------------------------------------------------------
@pytest.mark.parametrize("text, key", [
    ("[vary]\nthrust_targt = [70.0]\n", "thrust_targt"),
    ("[vary]\nthrust_target = 70.0\n", "vary.thrust_target"),
    ("[vary]\nthrust_target = []\n", "vary.thrust_target"),
    ("[vary]\nthrust_target = ['high']\n", "vary.thrust_target"),
    ("[vary]\nrpm_bounds = [3000.0, 9000.0]\n", "vary.rpm_bounds"),
    ("[settings]\nacoustic = 1\n", "settings.acoustic"),
    ("[vary]\nname = ['a', 'b']\n", "name"),
    ("[settings]\nmaxiter = 5\n[vary]\nmaxiter = [1, 2]\n", "maxiter"),
    ("[extra]\na = 1\n", "extra"),
    ("[starts]\nrandom = 2\nsede = 1\n", "sede"),
    ("[starts]\npoints = [[0.5, 0.5]]\n", "starts.points[0]"),
    ("[starts]\npoints = [[" + ", ".join(["0.5"] * 12 + ["1.5"]) + "]]\n", "starts.points[0]"),
    ("[starts]\nrandom = 2\nlow = 0.8\nhigh = 0.2\n", "starts.low"),
    ("[starts]\nrandom = 0\n", "starts"),
    ("", "nothing varies"),
])
def test_bad_sweep_file_names_file_and_key(tmp_path, text, key):
    path = _sweep_file(tmp_path, text)
    with pytest.raises(ValueError) as info:
        SweepSpec.from_toml(path)
    assert str(path) in str(info.value) and key in str(info.value)


def test_bad_combine_and_base(tmp_path):
    path = _sweep_file(tmp_path, 'combine = "zip"\n[vary]\nv_inf = [30.0, 35.0]\nmaxiter = [3]\n')
    with pytest.raises(ValueError, match="zip"):
        SweepSpec.from_toml(path)
    missing = tmp_path / "missing_base.toml"
    missing.write_text('[sweep]\nbase = "nowhere.toml"\n[starts]\nrandom = 1\n')
    with pytest.raises(ValueError, match="sweep.base"):
        SweepSpec.from_toml(missing)


def test_shipped_lattice_sweep_is_cases_2_and_3():
    """experiments/sweeps/lattice_cases_2_3.toml: case 2's problem with case 2's and case 3's
    warm starts and reference designs, zipped into two tasks named by the design files."""
    experiments = pathlib.Path(__file__).resolve().parents[1] / "experiments"
    spec = SweepSpec.from_toml(experiments / "sweeps" / "lattice_cases_2_3.toml")
    tasks = spec.tasks()
    assert [t.name for t in tasks] == ["t000_initial_design-case2_20_uniform_strips_reference_design-baseline",
                                       "t001_initial_design-case3_20_uniform_strips_reference_design-case1"]
    case3 = CaseSettings.from_toml(experiments / "case3.toml")
    assert dict(tasks[1].overrides) == {"initial_design": case3.initial_design,
                                        "reference_design": case3.reference_design}
    assert spec.base == str(experiments / "case2.toml")


def test_tasks_grid_zip_and_seeded_starts(tmp_path):
    grid = SweepSpec.from_toml(_sweep_file(
        tmp_path, '[settings]\nmaxiter = 7\n[vary]\nv_inf = [30.0, 35.0]\n'
                  'rpm_bounds = [[3000.0, 9000.0], [4000.0, 9000.0]]\n'
                  '[starts]\nrandom = 2\nseed = 5\ninclude_initial = true\n'))
    tasks = grid.tasks()
    assert len(tasks) == 2 * 2 * 3  # combinations x (initial + 2 random)
    assert tasks[0].name == "t000_v_inf-30_rpm_bounds-3000-9000_start0" and tasks[0].x0 is None
    assert dict(tasks[-1].overrides) == {"maxiter": 7, "v_inf": 35.0, "rpm_bounds": (4000.0, 9000.0)}
    assert len({t.name for t in tasks}) == len(tasks)
    # the random starts depend on the seed only, and lie in the box
    again = SweepSpec.from_toml(_sweep_file(tmp_path, "[starts]\nrandom = 2\nseed = 5\n", "b.toml"))
    assert [t.x0 for t in again.tasks()] == [t.x0 for t in tasks[1:3]]
    assert all(0.0 <= v <= 1.0 for t in again.tasks() for v in t.x0)
    zipped = SweepSpec.from_toml(_sweep_file(
        tmp_path, 'combine = "zip"\n[vary]\nv_inf = [30.0, 35.0]\nthrust_target = [60.0, 70.0]\n',
        "c.toml"))
    assert [dict(t.varied) for t in zipped.tasks()] == [{"v_inf": 30.0, "thrust_target": 60.0},
                                                        {"v_inf": 35.0, "thrust_target": 70.0}]


def test_shipped_sweeps_plan():
    multistart = SweepSpec.from_toml(REPO / "experiments/sweeps/case1_multistart.toml")
    assert len(multistart.tasks()) == 8 and all(t.x0 is not None for t in multistart.tasks())
    pareto = SweepSpec.from_toml(REPO / "experiments/sweeps/case1_noise_pareto.toml")
    assert [dict(t.varied)["oaspl_reduction_db"] for t in pareto.tasks()] == [8, 12, 14, 16, 18, 20]
    assert pareto.base.endswith("case1_noise.toml")


MULTIPOINT = REPO / "experiments" / "multipoint" / "hover_cruise.toml"


def _multipoint_sweep(tmp_path, text, name="mp.toml"):
    return _sweep_file(tmp_path, text, name, base=MULTIPOINT)


@pytest.mark.parametrize("text, key", [
    ("[vary]\nhovr.thrust_N = [100.0]\n", "hovr.thrust_N"),
    ("[vary]\nhover.name = ['a']\n", "hover.name"),
    ("[vary]\nhover.observers = [[[1.0, 2.0, 3.0]]]\n", "hover.observers"),
    ("[vary]\npoints = [1]\n", "points"),
    ("[vary]\nthrust_target = [70.0]\n", "thrust_target"),  # a single-point setting
    ("[vary]\nhover.thrust_N = ['heavy']\n", "vary.hover.thrust_N"),
    ("[vary]\nobjective.weights = [0.5, 0.5]\n", "vary.objective.weights"),
    ("[settings]\nhover.tip_mach_limit = true\n", "settings.hover.tip_mach_limit"),
    ("[starts]\npoints = [[" + ", ".join(["0.5"] * 13) + "]]\n", "starts.points[0]"),
])
def test_bad_multipoint_sweep_file_names_file_and_key(tmp_path, text, key):
    path = _multipoint_sweep(tmp_path, text)
    with pytest.raises(ValueError) as info:
        SweepSpec.from_toml(path)
    assert str(path) in str(info.value) and key in str(info.value)


def test_multipoint_sweep_plans_weights_points_and_starts(tmp_path):
    """Dotted keys reach the study's objective and its points; the design vector of the study
    (two rpms, the hover collective, 6 + 6 control points) sizes the start points."""
    from proprotor_jax.multipoint_config import read_multipoint_config
    from proprotor_jax.sweeps.bases import read_base

    spec = SweepSpec.from_toml(_multipoint_sweep(
        tmp_path, '[settings]\nmaxiter = 40\ncruise.oaspl_limit_db = 68.0\n[vary]\n'
                  'objective.weights = [[0.9, 0.1], [0.2, 0.8]]\nhover.thrust_N = [120.0, 147.1]\n'
                  '[starts]\nrandom = 1\nseed = 3\n'))
    tasks = spec.tasks()
    assert spec.base_kind == "multipoint" and len(tasks) == 4
    assert tasks[0].name == "t000_objective.weights-0.9-0.1_hover.thrust_N-120_start0"
    assert len(tasks[0].x0) == 15
    settings = read_base(spec.base).task_settings(tasks[-1].overrides)
    base = read_multipoint_config(MULTIPOINT)
    assert [t.weight for t in settings.objective.terms] == [0.2, 0.8]
    assert settings.point("hover").thrust_N == 147.1 and settings.point("cruise").oaspl_limit_db == 68.0
    assert settings.maxiter == 40
    assert settings.replace(objective=base.objective, points=base.points, maxiter=base.maxiter) == base
    # the weights and the thrust required change nothing compiled; an OASPL limit does
    assert read_base(spec.base).task_settings(tasks[-1].varied).compile_key() == base.compile_key()
    assert settings.compile_key() != base.compile_key()


def test_multipoint_sweep_runs_and_reports(tmp_path):
    """Two tasks in this process: the first reaches the committed front's optimum at its weight
    (experiments/results/multipoint_bemt, a continuation in the weight; here a cold start from
    the baseline), the second has a thrust the study rejects and fails, recorded."""
    path = _multipoint_sweep(tmp_path, 'combine = "zip"\n[vary]\n'
                                       'objective.weights = [[0.95, 0.05], [0.6, 0.4]]\n'
                                       'hover.thrust_N = [147.1, -1.0]\n')
    outcome = run_sweep(path, tmp_path / "out", workers=0, on_event=None, poll_s=0.2)
    good, bad = "t000_objective.weights-0.95-0.05_hover.thrust_N-147.1", "t001_objective.weights-0.6-0.4_hover.thrust_N--1"
    assert outcome.converged == (good,) and outcome.failed == (bad,)
    status = json.loads((tmp_path / "out" / bad / "status.json").read_text())
    assert "hover.thrust_N" in status["error"] and "thrust_N must be a thrust > 0" in status["error"]
    committed = json.loads((REPO / "experiments/results/multipoint_bemt/w_0.95/result.json").read_text())
    row = outcome.rows[0]
    for point, merit in (("hover", "figure_of_merit"), ("cruise", "efficiency")):
        assert row[f"{point}.{merit}"] == pytest.approx(committed["final"]["points"][point][merit], abs=2e-6)
    assert row["stationarity"] <= 1e-6
    header = (tmp_path / "out" / "results.csv").read_text().splitlines()[0].split(",")
    assert {"hover.figure_of_merit", "cruise.efficiency", "hover.collective_deg", "x14"} <= set(header)
    table = (tmp_path / "out" / "results.md").read_text()
    assert "FM 0.794" in table and "failed: ValueError" in table
    assert not (tmp_path / "out" / "sweep.png").is_file()  # two varied keys: no figure
    for name in CLI_FILES:
        assert (tmp_path / "out" / good / name).is_file()


def test_shipped_multipoint_front_sweep_plans_the_weights():
    spec = SweepSpec.from_toml(REPO / "experiments/sweeps/hover_cruise_front.toml")
    weights = [dict(t.varied)["objective.weights"] for t in spec.tasks()]
    assert spec.base_kind == "multipoint" and weights[0] == (0.95, 0.05) and weights[-1] == (0.05, 0.95)
    assert all(w0 + w1 == pytest.approx(1.0) for w0, w1 in weights)


def test_worker_environment_limits_threads():
    one = worker_environment(1)
    assert one["PROPROTOR_JAX_THREADS"] == "1" and "--xla_cpu_multi_thread_eigen=false" in one["XLA_FLAGS"]
    assert worker_environment(4)["PROPROTOR_JAX_THREADS"] == "4" and "XLA_FLAGS" not in worker_environment(4)
    with pytest.raises(ValueError):
        worker_environment(0)


def test_physical_bounds_match_the_problem_scaling(case1_problem):
    lower, span = physical_bounds(case1_problem.settings)
    n = case1_problem.num_variables
    np.testing.assert_allclose(case1_problem.physical_from_x(np.zeros(n)), lower, rtol=0, atol=0)
    np.testing.assert_allclose(case1_problem.physical_from_x(np.ones(n)), lower + span, rtol=1e-15)


# ---- sweeps on a LocalCluster of 2 workers -----------------------------------------------
@pytest.fixture(scope="module")
def client():
    pytest.importorskip("distributed", reason="Dask distributed is not installed "
                                              "(pip install -e '.[distributed]')")
    from proprotor_jax.sweeps import local_cluster

    with local_cluster(2) as c:
        yield c


def _collect():
    events = []
    return events, events.append


def test_cluster_sweep_matches_sequential_runs(client, case1_problem, tmp_path):
    import proprotor_jax as pj

    path = _sweep_file(tmp_path, "[settings]\nmaxiter = 4\n[starts]\nrandom = 3\nseed = 11\n"
                                 "include_initial = true\n")
    events, on_event = _collect()
    outcome = run_sweep(path, tmp_path / "out", client=client, on_event=on_event, poll_s=0.2)
    assert len(outcome.finished) == 4 and not outcome.failed
    for task in SweepSpec.from_toml(path).tasks():
        folder = tmp_path / "out" / task.name
        for name in CLI_FILES:  # what `proprotor-jax optimize` writes
            assert (folder / name).is_file(), (task.name, name)
        record = json.loads((folder / "result.json").read_text())
        seq = pj.optimize(case1_problem, method="slsqp", x0=task.x0, maxiter=4, progress=False)
        np.testing.assert_allclose(record["x"], seq.x, rtol=0, atol=1e-12)
        assert record["iterations"] == seq.iterations
        kinds = [e.kind for e in events if e.task == task.name]
        assert kinds[0] == "started" and kinds[-1] == "finished", kinds
    assert events[-1].kind == "summary" and "4 finished" in events[-1].message
    lines = (tmp_path / "out" / "results.csv").read_text().splitlines()
    assert len(lines) == 5 and "stationarity" in lines[0] and "x12" in lines[0]
    assert (tmp_path / "out" / "results.md").read_text().count("\n| t00") == 4
    assert pathlib.Path(outcome.figure).stat().st_size > 10_000  # the spread of the optima


def test_killed_worker_loses_nothing(client, tmp_path):
    """Two identical converged case-1 runs (maxiter only differs); the worker of one is
    killed mid-run: the task completes on resubmission from its own history, to the same
    optimum as its twin, with every record written before the kill kept."""
    path = _sweep_file(tmp_path, "[vary]\nmaxiter = [300, 301]\n")
    task = SweepSpec.from_toml(path).tasks()[0]
    history = tmp_path / "out" / task.name / "history.jsonl"
    events, on_event = _collect()
    result = {}
    runner = threading.Thread(target=lambda: result.setdefault("outcome", run_sweep(
        path, tmp_path / "out", client=client, on_event=on_event, poll_s=0.2)))
    runner.start()
    deadline = time.monotonic() + 120.0
    while not (history.is_file() and history.read_text().count("\n") >= 8):
        assert time.monotonic() < deadline and runner.is_alive(), "the task did not start"
        time.sleep(0.05)
    attempts = [json.loads(line) for line in (history.parent / "attempts.jsonl").read_text().splitlines()]
    os.kill(attempts[-1]["pid"], signal.SIGKILL)
    before = [json.loads(line) for line in history.read_text().splitlines()[:8]]
    runner.join(timeout=240.0)
    assert not runner.is_alive()
    outcome = result["outcome"]
    assert not outcome.failed and len(outcome.converged) == 2, outcome
    attempts = [json.loads(line) for line in (history.parent / "attempts.jsonl").read_text().splitlines()]
    assert len(attempts) == 2 and attempts[1]["history_records"] >= 8
    assert any(e.kind == "started" and e.task == task.name and "attempt 2" in e.message for e in events)
    records = [json.loads(line) for line in history.read_text().splitlines()]
    assert records[:8] == before  # nothing written before the kill was lost
    assert [r["iteration"] for r in records] == list(range(len(records)))
    killed, twin = (json.loads((tmp_path / "out" / t.name / "result.json").read_text())
                    for t in SweepSpec.from_toml(path).tasks())
    assert killed["success"] and twin["success"]
    assert killed["final"]["efficiency"] == pytest.approx(twin["final"]["efficiency"], rel=1e-8)
    np.testing.assert_allclose(killed["x"], twin["x"], atol=1e-4)


@pytest.fixture(scope="module")
def failing_sweep(client, tmp_path_factory):
    """A sweep of three tasks, the second with a thrust target CaseSettings rejects."""
    tmp = tmp_path_factory.mktemp("failing")
    path = _sweep_file(tmp, "[settings]\nmaxiter = 2\n[vary]\nthrust_target = [79.0, -1.0, 80.0]\n")
    events, on_event = _collect()
    outcome = run_sweep(path, tmp / "out", client=client, on_event=on_event, poll_s=0.2)
    return path, tmp / "out", outcome, events


def test_failing_task_is_reported_and_the_others_finish(failing_sweep):
    _, out, outcome, events = failing_sweep
    bad = "t001_thrust_target--1"
    assert outcome.failed == (bad,) and set(outcome.finished) == {"t000_thrust_target-79",
                                                                  "t002_thrust_target-80"}
    status = json.loads((out / bad / "status.json").read_text())
    assert status["status"] == "failed" and "thrust_target must be > 0" in status["error"]
    assert "Traceback" in status["traceback"]
    failed = [e for e in events if e.kind == "failed"]
    assert len(failed) == 1 and failed[0].task == bad and "thrust_target" in failed[0].message
    assert "1 failed" in events[-1].message
    table = (out / "results.md").read_text()
    assert "failed: ValueError" in table and table.count("finished, not converged") == 2


def test_resume_skips_finished_tasks(failing_sweep, client):
    path, out, _, _ = failing_sweep
    finished = ("t000_thrust_target-79", "t002_thrust_target-80")
    stamps = {t: (out / t / "result.json").stat().st_mtime_ns for t in finished}
    with pytest.raises(ValueError, match="--resume"):  # a sweep folder is not overwritten
        run_sweep(path, out, client=client, on_event=None)
    events, on_event = _collect()
    outcome = run_sweep(path, out, client=client, resume=True, on_event=on_event, poll_s=0.2)
    assert set(outcome.skipped) == set(finished) and outcome.failed == ("t001_thrust_target--1",)
    assert {e.task for e in events if e.kind == "skipped"} == set(finished)
    assert not any(e.kind == "started" and e.task in finished for e in events)
    assert {t: (out / t / "result.json").stat().st_mtime_ns for t in finished} == stamps
    assert len((out / finished[0] / "attempts.jsonl").read_text().splitlines()) == 1
    assert len(outcome.rows) == 3  # the table still holds every task
    # a resume under a changed sweep file is refused instead of mixing two plans
    changed = path.with_name("changed.toml")
    changed.write_text(path.read_text().replace("80.0", "81.0"))
    with pytest.raises(ValueError, match="cannot resume"):
        run_sweep(changed, out, client=client, resume=True, on_event=None)


# ---- design sweeps sharded over devices -----------------------------------------------------
SHARDED_SCRIPT = r"""
import json, sys
import jax, numpy as np
from proprotor_jax.sweeps import device_mesh, evaluate_designs, sharded_vmap

assert len(jax.devices()) == 2, jax.devices()
mesh = device_mesh()
# which device evaluated each item: the batch of 5 is padded to 6 and split 3 + 3
where = sharded_vmap(lambda x: x * 0 + jax.lax.axis_index("batch"), np.arange(5.0), mesh=mesh)
xs = np.asarray(json.loads(sys.argv[1]))
out = evaluate_designs("case1", xs, mesh=mesh)
print(json.dumps({"where": where.tolist(), **{k: np.asarray(v).tolist() for k, v in out.items()}}))
"""


def test_design_evaluation_sharded_over_two_devices(case1_problem):
    rng = np.random.default_rng(3)
    xs = np.vstack([case1_problem.initial_point(), rng.uniform(0.2, 0.8, (2, 13))])
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2",
               JAX_PLATFORMS="cpu")
    proc = subprocess.run([sys.executable, "-c", SHARDED_SCRIPT, json.dumps(xs.tolist())],
                          capture_output=True, text=True, env=env, timeout=300, cwd=REPO,
                          check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["where"] == [0, 0, 0, 1, 1]
    for i, x in enumerate(xs):
        ref = case1_problem.evaluate(x)
        for key in ("efficiency", "thrust", "torque", "oaspl", "rpm"):
            assert out[key][i] == pytest.approx(ref[key], rel=1e-10), (i, key)
