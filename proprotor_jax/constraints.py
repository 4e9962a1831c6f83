"""Constraint building blocks: finite-difference curvature and Kreisselmeier-Steinhauser
aggregation (docs/theory.md §6). All functions are pure and differentiable.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
from jax import lax


def second_derivative(values, positions):
    """d2f/dr2 at every station by three-point finite differences.

    Interior points use the (non-uniform) three-point formula, which for uniform spacing h is
    (f[i+1] - 2 f[i] + f[i-1]) / h^2 (second order). The end points reuse the stencil of their
    neighbour (first order): at the hub the value at station 1, at the tip that at station n-2.
    Exact for quadratics everywhere.

    Args:
        values: (n,) f at the stations, n >= 3.
        positions: (n,) strictly increasing station coordinates.
    Returns:
        (n,) second derivatives.
    """
    f = jnp.asarray(values)
    r = jnp.asarray(positions)
    if f.shape[0] < 3:
        raise ValueError(f"values needs at least 3 stations, got {f.shape[0]}")
    h0 = r[1:-1] - r[:-2]
    h1 = r[2:] - r[1:-1]
    inner = 2.0 * (f[:-2] / (h0 * (h0 + h1)) - f[1:-1] / (h0 * h1) + f[2:] / (h1 * (h0 + h1)))
    return jnp.concatenate([inner[:1], inner, inner[-1:]])


def ks_max(g, rho=50.0, bound="upper", axis=None):
    """Smooth maximum by Kreisselmeier-Steinhauser aggregation (the package's one KS).

    ``bound="upper"`` (the conservative KS of the study's statement, docs/theory.md §6): max(g) <= KS <= max(g) + ln(n)/rho.
    ``bound="lower"``: the same function shifted down by ln(n)/rho, so max(g) - ln(n)/rho <= KS
    <= max(g), exact when all n values are equal. Why the choice exists: with ``"upper"`` a curve
    whose curvature is exactly zero at k stations (a chord plateau on a bound) has KS >= ln(k)/rho
    > 0, so "KS <= 0" forbids it and forces a microscopic dome (docs/studies.md, "The concavity constraints");
    ``"lower"`` admits the plateau and errs by at most ln(n)/rho on the permissive side instead.

    Uses the max-shifted form, so no overflow. ``rho`` is the aggregation parameter (> 0, in
    the inverse units of ``g``); it acts on the values as given, so normalise ``g`` to O(1) first
    (the design problem does). ``axis`` (an int or None for all entries) is the axis
    aggregated over; n is its length. The gradient is the softmax weights.
    """
    if bound not in ("upper", "lower"):
        raise ValueError(f"bound must be 'upper' or 'lower', got {bound!r}")
    g = jnp.asarray(g)
    # stop_gradient on the shift: KS is invariant to it, and its derivative would only add a
    # kink-valued term that cancels exactly
    shift = lax.stop_gradient(jnp.max(g, axis=axis, keepdims=True))
    ks = jnp.squeeze(shift, axis) + jnp.log(jnp.sum(jnp.exp(rho * (g - shift)), axis=axis)) / rho
    if bound == "lower":
        ks = ks - math.log(g.size if axis is None else g.shape[axis]) / rho
    return ks


def ks_min(g, rho=50.0, bound="lower"):
    """Smooth minimum, the mirror of :func:`ks_max`.

    ``bound="lower"`` (conservative for "KS_min >= 0"): min(g) - ln(n)/rho <= KS_min <= min(g).
    ``bound="upper"``: min(g) <= KS_min <= min(g) + ln(n)/rho, exact when all values are equal.
    """
    if bound not in ("upper", "lower"):
        raise ValueError(f"bound must be 'upper' or 'lower', got {bound!r}")
    mirrored = {"lower": "upper", "upper": "lower"}[bound]
    return -ks_max(-jnp.asarray(g), rho, bound=mirrored)


__all__ = ["second_derivative", "ks_max", "ks_min"]
