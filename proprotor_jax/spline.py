"""Piecewise-cubic Hermite interpolants in JAX: PCHIP (Fritsch-Carlson) and Akima.

Both reproduce SciPy (``PchipInterpolator``, ``Akima1DInterpolator(method="akima")``) to
round-off, are differentiable with respect to the data values ``y`` (and the knots ``x``) and
the query points, and extrapolate with the end polynomials as SciPy does.

Shapes: knots ``x`` (n,) strictly increasing, values ``y`` (n, ...) with the interpolation
axis first, queries ``xq`` of any shape; the result has shape ``xq.shape + y.shape[1:]``.

Pitfalls (docs/theory.md §3): PCHIP's limiter sets a slope to zero where neighbouring secant
slopes change sign, and Akima's weights use absolute values: both have kinks at ties, where
derivatives are one-sided but finite. Division guards use the double-``where`` pattern so that
unused branches cannot put NaN into gradients.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from jax import lax


def _safe_div(num, den, fallback=0.0):
    """num/den where den != 0, ``fallback`` elsewhere, with NaN-free gradients."""
    ok = den != 0
    return jnp.where(ok, num / jnp.where(ok, den, 1.0), fallback)


def _expand(a, ndim):
    """Append trailing singleton axes so ``a`` (n,) broadcasts against (n, ...)."""
    return a.reshape(a.shape + (1,) * (ndim - 1))


def pchip_interior_slope(h0, h1, m0, m1):
    """Fritsch-Carlson slope at an interior knot from the neighbouring interval widths h0, h1
    and secant slopes m0, m1 (broadcast): the weighted harmonic mean of the secants where they
    agree in sign, zero elsewhere (SciPy's PCHIP rule)."""
    w1 = 2.0 * h1 + h0
    w2 = h1 + 2.0 * h0
    same_sign = (jnp.sign(m0) == jnp.sign(m1)) & (m0 != 0) & (m1 != 0)
    inv = (w1 / jnp.where(same_sign, m0, 1.0) + w2 / jnp.where(same_sign, m1, 1.0)) / (w1 + w2)
    return jnp.where(same_sign, 1.0 / jnp.where(same_sign, inv, 1.0), 0.0)


def pchip_slopes(x, y):
    """Knot derivatives of the Fritsch-Carlson monotone cubic (SciPy's PCHIP rule).

    Args:
        x: (n,) strictly increasing knots, n >= 2.
        y: (n, ...) values.
    Returns:
        (n, ...) slopes dy/dx at the knots.
    """
    x = jnp.asarray(x)
    y = jnp.asarray(y)
    n = x.shape[0]
    h = _expand(jnp.diff(x), y.ndim)
    m = jnp.diff(y, axis=0) / h
    if n == 2:
        return jnp.concatenate([m, m], axis=0)
    interior = pchip_interior_slope(h[:-1], h[1:], m[:-1], m[1:])
    # the far secant of each end stencil, with the far value's derivative removed at an exact
    # tie of the near secant (see pchip_end_slope)
    far_first = (lax.stop_gradient(y[2]) - y[1]) / h[1]
    far_last = (y[-2] - lax.stop_gradient(y[-3])) / h[-2]
    first = pchip_end_slope(h[0], h[1], m[0], m[1], far_first)
    last = pchip_end_slope(h[-1], h[-2], m[-1], m[-2], far_last)
    return jnp.concatenate([first[None], interior, last[None]], axis=0)


def pchip_end_slope(h0, h1, m0, m1, m1_far_stopped):
    """One-sided three-point end slope with SciPy's shape-preserving adjustments.

    ``h0``, ``h1`` are the widths of the end interval and its neighbour, ``m0``, ``m1`` their
    secant slopes (broadcast); the result is the slope at the end knot.

    At an exact tie of the near secant (m0 == 0, e.g. a constant chord) the end slope is not
    differentiable: moving the far value y2 alone gives d of the opposite sign to the (zero)
    m0, which the limiter sets to 0, while moving y0 or y1 keeps the three-point formula. The
    derivative returned there is the one central differences along each data value give: the
    formula's, without its y2 term (``m1_far_stopped`` carries m1 with y2 under stop_gradient).
    Away from ties this changes nothing.
    """
    m1 = jnp.where(m0 == 0, m1_far_stopped, m1)
    d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    d = jnp.where(jnp.sign(d) != jnp.sign(m0), 0.0, d)
    clip = (jnp.sign(m0) != jnp.sign(m1)) & (jnp.abs(d) > 3.0 * jnp.abs(m0))
    return jnp.where(clip, 3.0 * m0, d)


def akima_slopes(x, y):
    """Knot derivatives of Akima's (1970) interpolant, as SciPy's ``method="akima"``.

    Args:
        x: (n,) strictly increasing knots, n >= 2.
        y: (n, ...) values.
    Returns:
        (n, ...) slopes at the knots.
    """
    x = jnp.asarray(x)
    y = jnp.asarray(y)
    n = x.shape[0]
    h = _expand(jnp.diff(x), y.ndim)
    m = jnp.diff(y, axis=0) / h
    if n == 2:
        return jnp.concatenate([m, m], axis=0)
    # two ghost secants at each end by linear extrapolation of the secant sequence
    ml1 = 2.0 * m[0] - m[1]
    ml2 = 2.0 * ml1 - m[0]
    mr1 = 2.0 * m[-1] - m[-2]
    mr2 = 2.0 * mr1 - m[-1]
    mm = jnp.concatenate([ml2[None], ml1[None], m, mr1[None], mr2[None]], axis=0)
    dm = jnp.abs(jnp.diff(mm, axis=0))
    f1 = dm[2:]
    f2 = dm[:-2]
    f12 = f1 + f2
    fill = 0.5 * (mm[3:] + mm[:-3])
    # SciPy's rule: the weighted slope is used only where f12 is not negligible
    threshold = 1e-9 * jnp.max(f12, axis=0, keepdims=True)
    defined = f12 > threshold
    weighted = (f1 * mm[1:-2] + f2 * mm[2:-1]) / jnp.where(defined, f12, 1.0)
    return jnp.where(defined, weighted, fill)


def hermite_coefficients(x, y, dydx):
    """Per-interval cubic coefficients c0..c3 in the local variable s = xq - x_k.

    Returns an array (n - 1, 4, ...) with p(s) = c0 + c1 s + c2 s^2 + c3 s^3.
    """
    h = _expand(jnp.diff(x), y.ndim)
    dy = jnp.diff(y, axis=0)
    m = dy / h
    d0, d1 = dydx[:-1], dydx[1:]
    c0 = y[:-1]
    c1 = d0
    c2 = (3.0 * m - 2.0 * d0 - d1) / h
    c3 = (d0 + d1 - 2.0 * m) / h**2
    return jnp.stack([c0, c1, c2, c3], axis=1)


def evaluate_piecewise_cubic(x, coefficients, xq, method: str = "scan"):
    """Evaluate coefficients from :func:`hermite_coefficients` at ``xq`` (any shape).

    Queries outside [x[0], x[-1]] use the first or last polynomial (SciPy's extrapolation).
    ``method`` is jnp.searchsorted's: "compare_all" (no loop; fastest to compile and run for
    tables of a few hundred knots such as polars) or "scan" (log n, for long knot vectors).
    """
    x = jnp.asarray(x)
    xq = jnp.asarray(xq, dtype=x.dtype)
    idx = jnp.clip(jnp.searchsorted(x, xq, side="right", method=method) - 1, 0, x.shape[0] - 2)
    s = xq - x[idx]
    c = coefficients[idx]  # xq.shape + (4,) + trailing value axes
    c = jnp.moveaxis(c, xq.ndim, 0)  # (4,) + xq.shape + trailing
    s = s.reshape(s.shape + (1,) * (c.ndim - 1 - xq.ndim))
    return c[0] + s * (c[1] + s * (c[2] + s * c[3]))


def bucket_table(x, max_cells: int = 100_000):
    """Uniform-bucket table for an O(1) interval search on fixed knots (NumPy, at set-up).

    The knot range is cut into M equal cells of width min(diff(x)) / 2, so no cell holds more
    than one knot; ``start[c]`` is the interval containing the left edge of cell c. Returns
    (origin, cells_per_unit, start (M,) int32), or None when M would exceed ``max_cells``
    (very uneven knots: use a binary search instead).
    """
    x = np.asarray(x, dtype=float)
    span = float(x[-1] - x[0])
    cells = int(np.ceil(2.0 * span / float(np.min(np.diff(x)))))
    if cells > max_cells:
        return None
    scale = cells / span
    edges = x[0] + np.arange(cells) / scale
    start = np.clip(np.searchsorted(x, edges, side="right") - 1, 0, x.shape[0] - 2)
    return float(x[0]), float(scale), start.astype(np.int32)


def bucket_interval(x, origin: float, scale: float, start, xq):
    """Index k of the interval [x_k, x_k+1] containing ``xq`` (clipped to 0..n-2), equal to
    ``searchsorted(x, xq, side="right") - 1`` clipped, from a :func:`bucket_table`.

    The cell of ``xq`` gives a first guess within one knot of the answer (one knot per cell,
    plus one for rounding at a cell edge); three comparisons correct it.
    """
    n = x.shape[0]
    cells = start.shape[0]
    cell = jnp.clip(jnp.floor((xq - origin) * scale), 0, cells - 1).astype(jnp.int32)
    k = start[cell]
    k = k - (xq < x[k]) + (xq >= x[k + 1]) + (xq >= x[jnp.minimum(k + 2, n - 1)])
    return jnp.clip(k, 0, n - 2)


def pchip(x, y, xq):
    """PCHIP interpolation of (x, y) at ``xq`` (as ``scipy.interpolate.PchipInterpolator``)."""
    x = jnp.asarray(x)
    y = jnp.asarray(y)
    return evaluate_piecewise_cubic(x, hermite_coefficients(x, y, pchip_slopes(x, y)), xq)


def akima(x, y, xq):
    """Akima interpolation of (x, y) at ``xq`` (as ``scipy.interpolate.Akima1DInterpolator``)."""
    x = jnp.asarray(x)
    y = jnp.asarray(y)
    return evaluate_piecewise_cubic(x, hermite_coefficients(x, y, akima_slopes(x, y)), xq)


__all__ = [
    "pchip",
    "akima",
    "pchip_slopes",
    "pchip_interior_slope",
    "pchip_end_slope",
    "bucket_table",
    "bucket_interval",
    "akima_slopes",
    "hermite_coefficients",
    "evaluate_piecewise_cubic",
]
