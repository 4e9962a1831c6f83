"""The command line: optimize writes history, result.json and figures; evaluate prints JSON."""

import json
import shutil

import pytest

from proprotor_jax.cli import main
from proprotor_jax.problem import experiments_dir

EXPERIMENTS = experiments_dir()

REQUIRED = ("case", "model", "x", "success", "kkt", "iterations", "function_evaluations",
            "gradient_evaluations", "wall_time_s", "initial", "final", "active_constraints")


def test_optimize_case1_writes_results(case1_problem, tmp_path, capsys):
    out = tmp_path / "case1"
    assert main(["optimize", "case1", "--out", str(out), "--quiet"]) == 0
    record = json.loads((out / "result.json").read_text())
    for key in REQUIRED:
        assert key in record, key
    for key in ("rpm", "efficiency", "thrust", "oaspl", "chord_cp", "twist_cp"):
        assert key in record["initial"] and key in record["final"]
    assert record["success"] and record["kkt"]["stationarity"] <= 1e-6
    assert record["final"]["oaspl"] < record["initial"]["oaspl"]
    assert (out / "design.png").stat().st_size > 10_000 and (out / "convergence.png").stat().st_size > 10_000
    lines = (out / "history.jsonl").read_text().splitlines()
    assert len(lines) == record["iterations"] + 1  # iteration 0: the start point
    summary = json.loads(capsys.readouterr().out)
    assert summary["success"] is True and summary["result"] == "converged"
    # figures can be redrawn from the files alone
    for name in ("design.png", "convergence.png"):
        (out / name).unlink()
    assert main(["figures", str(out)]) == 0
    assert (out / "design.png").stat().st_size > 10_000 and (out / "convergence.png").stat().st_size > 10_000
    assert main(["figures", str(tmp_path / "missing")]) == 2
    assert "folder" in capsys.readouterr().err
    # the settings are stored beside the history, and a resume under a changed config is
    # refused (naming the changed key) instead of mixing two problems in one history
    assert json.loads((out / "settings.json").read_text())["ks_side"] == "conservative"
    changed = tmp_path / "case1_changed.toml"
    shutil.copytree(EXPERIMENTS / "data", tmp_path / "data")  # the config's polar, beside it
    changed.write_text((EXPERIMENTS / "case1.toml").read_text().replace("ks_rho = 100.0", "ks_rho = 50.0"))
    assert main(["optimize", str(changed), "--out", str(out), "--resume", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "cannot resume" in err and "ks_rho" in err


def test_evaluate_prints_json_with_oaspl(case1_problem, tmp_path, capsys):
    fig = tmp_path / "spectrum.png"
    assert main(["evaluate", "case1", "--figure", str(fig)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["rpm"] == pytest.approx(7000.0)
    assert out["thrust"] == pytest.approx(case1_problem.thrust_target)
    assert 60.0 < out["oaspl"] < 100.0
    assert fig.stat().st_size > 10_000


def test_bad_config_exits_with_a_message(tmp_path, capsys):
    assert main(["evaluate", str(tmp_path / "missing.toml")]) == 2
    assert "config" in capsys.readouterr().err


def test_station_constraint_names_fold_for_figures():
    from proprotor_jax.plotting.design import fold_station_names

    names = ["thrust"] + [f"chord_concavity[{i}]" for i in range(1, 19)] + [f"twist_concavity[{i}]" for i in range(1, 19)]
    assert fold_station_names(names + ["oaspl"]) == ["thrust", "chord_concavity[1..18]", "twist_concavity[1..18]", "oaspl"]
    assert fold_station_names(["thrust", "chord_concavity"]) == ["thrust", "chord_concavity"]


def test_optimize_warm_start_keeps_the_reference_targets(case1_problem, tmp_path, capsys):
    """A config starting from another run's optimum with reference_design = "baseline" records
    the baseline as its reference and compares the figure with it."""
    start = EXPERIMENTS / "results" / "case1" / "result.json"
    config = tmp_path / "case1_warm.toml"
    shutil.copytree(EXPERIMENTS / "data", tmp_path / "data")  # the config's polar, beside it
    text = (EXPERIMENTS / "case1.toml").read_text()
    assert 'initial_design = "baseline"' in text
    config.write_text(text.replace('initial_design = "baseline"',
                                   f'initial_design = "{start}"\nreference_design = "baseline"'))
    out = tmp_path / "warm"
    main(["optimize", str(config), "--out", str(out), "--quiet", "--maxiter", "3"])
    record = json.loads((out / "result.json").read_text())
    committed = json.loads(start.read_text())
    assert record["reference"]["source"] == "baseline"
    assert record["reference"]["efficiency"] == pytest.approx(committed["initial"]["efficiency"], rel=1e-10)
    assert record["thrust_target"] == pytest.approx(committed["thrust_target"], rel=1e-10)
    assert record["initial"]["rpm"] == pytest.approx(committed["final"]["rpm"], rel=1e-10)
    assert (out / "design.png").stat().st_size > 10_000
    # a run that starts at its reference records none
    assert committed.get("reference") is None


def test_resume_check_survives_a_moved_checkout(tmp_path):
    """settings.json stores design-source paths relative to its folder: a results folder copied
    with its checkout to another place resumes, while a different source file is refused."""
    import dataclasses
    import shutil

    from proprotor_jax.problem import case_settings
    from proprotor_jax.resume_guard import record_case_settings

    base = case_settings("case1")
    for checkout in ("a", "b"):
        (tmp_path / checkout / "results" / "start").mkdir(parents=True)
    source_a = tmp_path / "a" / "results" / "start" / "result.json"
    settings_a = dataclasses.replace(base, initial_design=str(source_a))
    stored = tmp_path / "a" / "results" / "run" / "settings.json"
    stored.parent.mkdir()
    record_case_settings(settings_a, stored, resume=False)
    assert json.loads(stored.read_text())["initial_design"] == "../start/result.json"

    shutil.copytree(tmp_path / "a" / "results" / "run", tmp_path / "b" / "results" / "run")
    moved = tmp_path / "b" / "results" / "run" / "settings.json"
    settings_b = dataclasses.replace(base, initial_design=str(tmp_path / "b" / "results" / "start" / "result.json"))
    record_case_settings(settings_b, moved, resume=True)  # same problem, moved checkout
    # a history written before a setting existed resumes when the setting keeps its default
    older = json.loads(moved.read_text())
    del older["wake_velocity"]
    moved.write_text(json.dumps(older))
    record_case_settings(settings_b, moved, resume=True)
    assert json.loads(moved.read_text())["wake_velocity"] == "full"
    moved.write_text(json.dumps(older))
    with pytest.raises(ValueError, match="wake_velocity"):
        record_case_settings(dataclasses.replace(settings_b, wake_velocity="axial"), moved, resume=True)
    other = dataclasses.replace(base, initial_design=str(tmp_path / "b" / "results" / "other.json"))
    with pytest.raises(ValueError, match="initial_design"):
        record_case_settings(other, moved, resume=True)
