"""Combining many source histories on one uniform observer-time grid.

Each compact source element has its own non-uniform reception-time grid. The common window
``[t_start, t_start + period)`` starts at a smooth (KS) maximum of the sources' first reception
times, so it is differentiable and lies inside every source's window from the start; the end of
the window must not pass any source's last reception time. That is checked and returned as a
margin (>= 0 means no extrapolation) instead of silently extrapolating (docs/theory.md §5).

Interpolation is Akima (SciPy/FLOWMath-exact, the AcousticAnalogies.jl default) or linear.
Thickness and loading are interpolated and summed separately.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ..constraints import ks_max
from ..spline import akima_slopes, hermite_coefficients


def common_observer_times(t_first, period, num_times: int, hardness_times_period=30.0):
    """Uniform observer grid ``t_start + (0..n-1) period/n`` [s].

    Args:
        t_first: (M,) first reception time of every source [s].
        period: window length [s] (not end-inclusive).
        num_times: n (static).
        hardness_times_period: KS hardness in units of 1/period (30, as AcousticAnalogies.jl).
    """
    t_start = ks_max(t_first, hardness_times_period / period)  # max <= KS <= max + ln(M)/hardness
    return t_start + jnp.arange(num_times) * (period / num_times)


def _uniform_grid_segments(x, t_start, dt, num_times: int):
    """Segment index of every grid time ``t_start + q dt`` in the increasing knots ``x``.

    Equivalent to ``searchsorted(x, t_q, side="right") - 1`` clipped to [0, len(x) - 2], but
    O(len(x) + n): knot j is passed by grid times q >= ceil((x_j - t_start)/dt), so a scatter-add
    of ones and a cumulative sum count the knots at or before each grid time. Integer-valued
    (no gradient flows through it); a rounding tie at a knot picks a neighbouring segment, where
    a C1 interpolant has the same value.
    """
    k = jnp.clip(jnp.ceil((x - t_start) / dt), 0, num_times).astype(jnp.int32)
    counts = jnp.zeros(num_times + 1, jnp.int32).at[k].add(1)
    return jnp.clip(jnp.cumsum(counts)[:num_times] - 1, 0, x.shape[0] - 2)


def _interp_one(x, y, t_start, dt, num_times, method):
    """One source: knots x (nt,), values y (nt, k) -> (n, k) on the uniform grid."""
    idx = _uniform_grid_segments(x, t_start, dt, num_times)
    tq = t_start + jnp.arange(num_times) * dt
    s = (tq - x[idx])[:, None]
    if method == "akima":
        c = hermite_coefficients(x, y, akima_slopes(x, y))  # (nt-1, 4, k)
        cc = c[idx]
        return cc[:, 0] + s * (cc[:, 1] + s * (cc[:, 2] + s * cc[:, 3]))
    w = s / (x[idx + 1] - x[idx])[:, None]
    return y[idx] * (1.0 - w) + y[idx + 1] * w


def interpolate_sources(t_src, values, t_start, dt, num_times: int, method="akima"):
    """Sum over sources of each source's history interpolated onto a uniform grid.

    Args:
        t_src: (nt, M) reception times, increasing along axis 0 for every source [s].
        values: (nt, M, k) per-source quantities (e.g. k = 2: thickness, loading).
        t_start, dt: first grid time and spacing [s]; num_times: n (static).
        method: "akima" (SciPy/FLOWMath Akima, the AcousticAnalogies.jl default) or
            "linear" (static).
    Returns:
        (n, k) summed interpolated values on ``t_start + (0..n-1) dt``.
    """
    if method not in ("akima", "linear"):
        raise ValueError(f"method must be 'akima' or 'linear', got {method!r}")
    per_source = jax.vmap(lambda x, y: _interp_one(x, y, t_start, dt, num_times, method),
                          in_axes=(1, 1))(t_src, values)
    return jnp.sum(per_source, axis=0)


def window_margin(t_src, t_common):
    """Smallest distance [s] by which the grid stays inside every source's reception window.

    ``min(t_common[0] - max first time, min last time - t_common[-1])``; negative means some
    source would be extrapolated.
    """
    start = t_common[0] - jnp.max(t_src[0])
    end = jnp.min(t_src[-1]) - t_common[-1]
    return jnp.minimum(start, end)


def combine(t_src, p_thickness, p_loading, period, num_times: int, method="akima",
            hardness_times_period=30.0):
    """Combine per-source histories (time on axis 0, sources on the other axes).

    Returns ``(t_common (n,), p_thickness (n,), p_loading (n,), margin)``; ``margin`` is
    :func:`window_margin` (>= 0 required: no extrapolation).
    """
    nt = t_src.shape[0]
    ts = t_src.reshape(nt, -1)
    vals = jnp.stack([p_thickness.reshape(nt, -1), p_loading.reshape(nt, -1)], axis=-1)
    t_common = common_observer_times(ts[0], period, num_times, hardness_times_period)
    out = interpolate_sources(ts, vals, t_common[0], period / num_times, num_times, method)
    return t_common, out[:, 0], out[:, 1], window_margin(ts, t_common)


__all__ = ["common_observer_times", "interpolate_sources", "window_margin", "combine"]
