"""Execute the design-study notebooks (notebooks/*.ipynb) in FAST mode with nbclient.

FAST mode (environment PROPROTOR_FAST=1, read in each notebook's first code cell) shrinks
meshes, time steps, sweep sizes and iteration counts; the code paths of the full notebooks
run (except that notebook 01 evaluates the directivity arc with a loop over the compiled
single-observer function instead of one batched call, and notebook 02 skips its full-mode
comparison with result.json). The notebooks are executed by one fixture, two kernels at a time on a 2-core
machine (each kernel is one process; JAX compilation, which dominates, is single-threaded),
and each test checks one notebook's outcome. The figures go to test-artifacts/notebooks/.

Budget (2-core machine, two kernels at a time, one shared JAX compilation cache): 122.5 s wall,
240.7 s kernel CPU on an otherwise quiet machine (01: 55 s, 02: 59 s, 03: 66 s, 04: 64 s);
215 s wall / 280 s
kernel CPU while a paper-size UVLM optimization ran beside it (load 5). Compilations dominate
(BEMT, compact F1A, the free-wake UVLM set-ups, two design problems and their report
functions). If the suite needs the time back, mark ``test_notebook_runs`` slow.
"""

from __future__ import annotations

import concurrent.futures
import os
import pathlib
import resource
import time

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

REPO = pathlib.Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((REPO / "notebooks").glob("[0-9][0-9]_*.ipynb"))
NAMES = ("01_baseline_analysis", "02_case1_optimization", "03_sweeps", "04_prop_wing")


def _execute(path: pathlib.Path, out_dir: pathlib.Path):
    nb = nbformat.read(path, as_version=4)
    t0 = time.perf_counter()
    client = nbclient.NotebookClient(nb, timeout=900, kernel_name="python3",
                                     resources={"metadata": {"path": str(path.parent)}})
    error = None
    try:
        client.execute()
    except Exception as exc:  # CellExecutionError and kernel deaths: reported by the test
        error = exc
    wall = time.perf_counter() - t0
    nbformat.write(nb, out_dir / path.name)  # executed copy, for inspection
    return {"error": error, "wall_s": wall, "notebook": nb}


@pytest.fixture(scope="module")
def executed(artifacts_dir, tmp_path_factory):
    out_dir = artifacts_dir / "notebooks"
    out_dir.mkdir(exist_ok=True)
    # one persistent JAX compilation cache, empty at the start of the run, shared by the
    # kernels: a function two notebooks compile alike (the FAST-mode UVLM of 01 and 04, the
    # BEMT of 01 and 03) is compiled once, as a user's cache would do across notebooks
    cache = tmp_path_factory.mktemp("jax_cache")
    keys = ("PROPROTOR_FAST", "PROPROTOR_NB_OUT", "MPLBACKEND", "JAX_COMPILATION_CACHE_DIR")
    env_before = {k: os.environ.get(k) for k in keys}
    os.environ.update(PROPROTOR_FAST="1", PROPROTOR_NB_OUT=str(out_dir), MPLBACKEND="Agg",
                      JAX_COMPILATION_CACHE_DIR=str(cache))
    workers = max(1, min(2, os.cpu_count() or 1))
    usage0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    try:
        with concurrent.futures.ThreadPoolExecutor(max_workers=workers) as pool:
            futures = {p.stem: pool.submit(_execute, p, out_dir) for p in NOTEBOOKS}
            results = {k: f.result() for k, f in futures.items()}
    finally:
        for k, v in env_before.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    usage1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (usage1.ru_utime + usage1.ru_stime) - (usage0.ru_utime + usage0.ru_stime)
    print(f"\nnotebooks (FAST, {workers} kernels at a time): total wall {time.perf_counter() - t0:.1f} s, "
          f"kernel CPU {cpu:.1f} s; " + ", ".join(f"{k} {v['wall_s']:.1f} s" for k, v in results.items()))
    return results


def test_all_notebooks_present():
    assert tuple(p.stem for p in NOTEBOOKS) == NAMES


def test_notebooks_committed_without_outputs():
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        for cell in nb.cells:
            if cell.cell_type == "code":
                assert cell.outputs == [] and cell.execution_count is None, f"{path.name} has outputs"


def _stdout(nb):
    return "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs
                   if o.get("output_type") == "stream")


@pytest.mark.parametrize("name", NAMES)
def test_notebook_runs(executed, name):
    res = executed[name]
    assert res["error"] is None, f"{name} failed: {res['error']}"
    text = _stdout(res["notebook"])
    assert "FAST mode" in text
    if name == "01_baseline_analysis":
        assert "OASPL" in text and "UVLM last revolution" in text
    elif name == "04_prop_wing":
        assert "rotor + wing" in text and "wing CL with the rotor" in text
