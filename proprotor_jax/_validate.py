"""Input checks run before tracing.

Every public constructor calls these on concrete inputs so that bad input fails with a
``ValueError`` naming the argument. Under ``jit`` the values are tracers: the checks that need
concrete values are skipped then (the caller already validated them outside).
"""

from __future__ import annotations

import numpy as np
import jax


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
    arr = as_concrete_array(value, name)
    if arr is not None and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf), got {arr}")


def check_positive_finite(value, name: str) -> None:
    arr = as_concrete_array(value, name)
    if arr is None:
        return
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf), got {arr}")
    if not np.all(arr > 0):
        raise ValueError(f"{name} must be > 0, got {arr}")


def check_shape(value, shape: tuple, name: str) -> None:
    got = np.shape(value)
    if tuple(got) != tuple(shape):
        raise ValueError(f"{name} must have shape {shape}, got {got}")


def check_strictly_increasing(value, name: str) -> None:
    arr = as_concrete_array(value, name)
    if arr is not None and arr.size > 1 and not np.all(np.diff(arr) > 0):
        raise ValueError(f"{name} must be strictly increasing, got {arr}")
