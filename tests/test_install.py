"""A non-editable install runs a config: ``pip install`` of the package (not editable) into a
fresh virtual environment, then ``proprotor-jax optimize case1.toml`` in a folder holding only
a copy of experiments/case1.toml and its data, with the source checkout off sys.path.

The environment sees the test interpreter's dependencies (jax, numpy, ...) through a .pth
file, and the package is installed with ``--no-deps``: offline with the dependencies'
setuptools where that can build a wheel, else with pip's isolated build (setuptools and wheel
from the package index; skipped where neither works). Slow (venv, build, install and one
compilation: about a minute or more).
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import site
import subprocess
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


def _run(args, cwd, env, timeout=900):
    done = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, f"{args}: rc {done.returncode}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done


def test_non_editable_install_runs_a_copied_config(tmp_path):
    # the sources, copied: an in-tree build would leave build/ and egg-info in the checkout
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, src / name)
    shutil.copytree(REPO / "proprotor_jax", src / "proprotor_jax",
                    ignore=shutil.ignore_patterns("__pycache__", "*.so", "*.pyc"))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], tmp_path, env)
    python = venv / "bin" / "python"
    purelib = _run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                   tmp_path, env).stdout.strip()
    # the dependencies of this interpreter, after the environment's own site-packages
    deps = [p for p in site.getsitepackages() if pathlib.Path(p).is_dir()]
    (pathlib.Path(purelib) / "test_dependencies.pth").write_text("\n".join(deps) + "\n")
    # offline first: the dependencies' setuptools builds the wheel where it can (setuptools
    # >= 70.1, or with the wheel package); else pip's isolated build, which fetches
    # setuptools >= 77 and wheel from the package index (pyproject.toml's build-system)
    pip = [str(python), "-m", "pip", "install", "--no-deps", "--quiet", "--disable-pip-version-check"]
    errors = []
    for extra in (["--no-build-isolation", "--no-index"], []):
        done = subprocess.run(pip + extra + [str(src)], cwd=tmp_path, env=env, capture_output=True,
                              text=True, timeout=600)
        if done.returncode == 0:
            break
        errors.append(done.stderr[-1500:])
    else:
        pytest.skip("cannot build the package here: no wheel builder offline and no package index "
                    "reachable:\n" + "\n".join(errors))
    shutil.rmtree(src)  # the installed copy is all that is left

    study = tmp_path / "study"
    study.mkdir()
    shutil.copy(REPO / "experiments" / "case1.toml", study / "case1.toml")
    shutil.copytree(REPO / "experiments" / "data", study / "data")
    where = _run([str(python), "-c", "import proprotor_jax; print(proprotor_jax.__file__)"], study, env)
    assert pathlib.Path(where.stdout.strip()).is_relative_to(venv), where.stdout
    cli = venv / "bin" / "proprotor-jax"
    done = subprocess.run([str(cli), "optimize", "case1.toml", "--out", "out", "--maxiter", "2", "--quiet"],
                          cwd=study, env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode in (0, 1), done.stderr[-3000:]  # 1: not converged in 2 iterations
    record = json.loads((study / "out" / "result.json").read_text())
    assert record["case"] == "case1" and record["iterations"] <= 2
    assert record["initial"]["efficiency"] == pytest.approx(0.796009, abs=1e-5)
    settings = json.loads((study / "out" / "settings.json").read_text())
    assert settings["rotor"]["polar"] == "../data/naca0012_neuralfoil_360.csv"
    # the figures of the run, redrawn from its files and its config
    (study / "out" / "design.png").unlink()
    _run([str(cli), "figures", "out", "--config", "case1.toml"], study, env)
    assert (study / "out" / "design.png").stat().st_size > 10_000
