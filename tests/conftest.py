"""Shared test fixtures: the reference-data location and a finite-difference helper."""

from __future__ import annotations

import os
import pathlib

import numpy as np
import pytest

import proprotor_jax  # noqa: F401  (enables float64 before any test builds arrays)

REPO_ROOT = pathlib.Path(__file__).resolve().parents[1]
SHARED = pathlib.Path(os.environ.get("PROPROTOR_SHARED", REPO_ROOT.parent / "shared"))
REFERENCE = SHARED / "reference"
ARTIFACTS = REPO_ROOT / "test-artifacts"


@pytest.fixture(scope="session")
def reference_dir() -> pathlib.Path:
    if not REFERENCE.is_dir():
        pytest.fail(f"reference data not found at {REFERENCE} (set PROPROTOR_SHARED)")
    return REFERENCE


@pytest.fixture(scope="session")
def artifacts_dir() -> pathlib.Path:
    ARTIFACTS.mkdir(exist_ok=True)
    return ARTIFACTS


def read_csv(path) -> dict[str, np.ndarray]:
    """Read a reference CSV ('#' comment lines, then a header) into column arrays.

    Non-numeric columns are returned as string arrays.
    """
    lines = [ln for ln in pathlib.Path(path).read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    header = [h.strip() for h in lines[0].split(",")]
    rows = [ln.split(",") for ln in lines[1:]]
    out = {}
    for j, name in enumerate(header):
        col = [r[j].strip() for r in rows]
        try:
            out[name] = np.array([float(v) for v in col])
        except ValueError:
            out[name] = np.array(col)
    return out


def central_difference_study(fun, x, direction, steps=(1e-3, 1e-4, 1e-5, 1e-6, 1e-7)):
    """Central finite differences of scalar/array ``fun`` along ``direction`` for several steps.

    Returns a list of (step, derivative) pairs; tests compare the exact derivative against the
    best of them and check that the error first falls with the step (second order) before
    round-off takes over, which shows the comparison is meaningful.
    """
    x = np.asarray(x, dtype=np.float64)
    direction = np.asarray(direction, dtype=np.float64)
    out = []
    for h in steps:
        fp = np.asarray(fun(x + h * direction))
        fm = np.asarray(fun(x - h * direction))
        out.append((h, (fp - fm) / (2.0 * h)))
    return out


def assert_gradient_matches(exact, fd_study, rtol, atol_scale=1e-12, label=""):
    """Exact directional derivative vs a central-FD step study.

    Passes when the best step agrees to ``rtol`` (relative to max(|exact|, atol_scale)).
    Prints the study so the test log documents it.
    """
    exact = np.asarray(exact, dtype=np.float64)
    scale = max(np.max(np.abs(exact)), atol_scale)
    errors = [(h, float(np.max(np.abs(d - exact)) / scale)) for h, d in fd_study]
    print(f"FD step study {label}: " + ", ".join(f"h={h:.0e}: {e:.2e}" for h, e in errors))
    best = min(e for _, e in errors)
    assert best <= rtol, f"{label}: best FD relative error {best:.3e} > {rtol:.1e} ({errors})"
    return errors


@pytest.fixture(scope="session")
def case1_problem():
    """The case-1 DesignProblem, compiled once for the whole session (compilation dominates)."""
    from proprotor_jax.problem import DesignProblem

    return DesignProblem.from_case("case1")


class WithoutControlPoints:
    """The members of an OptimizationProblem that a test problem without spline control points
    shares: x passes through as floats, no control-point groups or bends, and no one-sided
    gradients (the tie check never asks for them without groups)."""

    def check_x(self, x):
        return np.asarray(x, float)

    def control_point_groups(self):
        return []

    def control_point_bends(self):
        return []

    def one_sided_gradients(self, x, index, sign, eps=1e-8):
        raise NotImplementedError("no control points")
