"""Argument checks run before tracing: the one place for the package's input validators.

Every public constructor and entry point calls these on concrete inputs so that bad input fails
with a ``ValueError`` naming the argument. Under ``jit`` the values are tracers: the checks that
need concrete values are skipped then (the caller already validated them outside).
"""

from __future__ import annotations

import jax
import numpy as np


def is_concrete(value) -> bool:
    """True when ``value`` holds concrete numbers (not a JAX tracer)."""
    leaves = jax.tree_util.tree_leaves(value)
    return not any(isinstance(leaf, jax.core.Tracer) for leaf in leaves)


def as_concrete_array(value, name: str) -> np.ndarray | None:
    """A float64 NumPy view of ``value``, or None when it is traced."""
    if not is_concrete(value):
        return None
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc


def check_finite(value, name: str) -> None:
    """Raise ValueError naming ``name`` if concrete ``value`` holds a NaN or inf."""
    arr = as_concrete_array(value, name)
    if arr is not None and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf), got {arr}")


def check_positive_finite(value, name: str) -> None:
    """Raise ValueError naming ``name`` unless every entry of concrete ``value`` is finite and > 0."""
    arr = as_concrete_array(value, name)
    if arr is None:
        return
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf), got {arr}")
    if not np.all(arr > 0):
        raise ValueError(f"{name} must be > 0, got {arr}")


def check_count(value, name: str, minimum: int = 1) -> int:
    """``value`` as a Python int; ValueError naming ``name`` unless it is an integer (not a bool)
    >= ``minimum``. Counts are static (array shapes, loop lengths), so they are never traced."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_scalar(value, name, lo=None, lo_open=True, hi=None):
    """ValueError naming ``name`` unless a concrete ``value`` is a finite scalar in the range
    (``lo``, ``hi``] (``[lo, hi]`` when not ``lo_open``; a bound None is open); a traced
    ``value`` passes."""
    arr = as_concrete_array(value, name)
    if arr is None:
        return
    if arr.size != 1 or not np.isfinite(arr).all():
        raise ValueError(f"{name} must be a finite scalar, got {value!r}")
    v = float(arr)
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ValueError(f"{name} must be {'>' if lo_open else '>='} {lo}, got {v}")
    if hi is not None and v > hi:
        raise ValueError(f"{name} must be <= {hi}, got {v}")


__all__ = ["is_concrete", "as_concrete_array", "check_finite", "check_positive_finite", "check_count",
           "check_scalar"]
