"""Section polars: lift and drag coefficients versus angle of attack and Reynolds number.

A :class:`Polar` holds tabulated cl(alpha, Re) and cd(alpha, Re). Lookup is

* in angle of attack: Akima's piecewise cubic per Reynolds row (C1, reproduces
  ``scipy.interpolate.Akima1DInterpolator`` and CCBlade.jl's ``AlphaAF``); outside the
  tabulated alpha range the end polynomials extrapolate, so tabulate +-180 deg (the default
  NACA 0012 is) for rotors that may reach deep stall;
* in Reynolds number, in log10(Re), by one of two rules (``reynolds_interpolation``):
  ``"pchip"`` (the default): PCHIP across the rows' values at the query angle (C1 in Re, no
  overshoot between rows). Its limiter switches where cl(Re) at fixed alpha changes
  monotonicity, which leaves kinks in cl(alpha) (jumps of dcl/dalpha up to about 1 per radian
  in the NeuralFoil NACA 0012 table) at angles that are not table nodes; optimizers can stall
  on them. ``"tensor"``: a tensor-product cubic Hermite surface whose Re slopes are PCHIP's
  slopes of the table at each alpha node, Akima-interpolated in alpha like the values: C1 in
  alpha and Re everywhere, equal to the table at its nodes, monotone between rows at the alpha
  nodes.
  Outside the tabulated Re range the value is **clamped** to the nearest row (the derivative
  with respect to Re is zero there): extrapolating polar data in Re is not trustworthy.

Angles are radians inside the package; ``from_file`` and ``from_csv`` convert.
"""

from __future__ import annotations

import csv
import functools
import os
from importlib import resources

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .spline import (
    akima_slopes,
    bucket_interval,
    bucket_table,
    hermite_coefficients,
    pchip_end_slope,
    pchip_interior_slope,
    pchip_slopes,
)

#: the rules between Reynolds rows (:class:`Polar`)
REYNOLDS_INTERPOLATIONS = ("pchip", "tensor")


class Polar(eqx.Module):
    """Tabulated section polar.

    Args:
        alpha: (n_alpha,) angles of attack [rad], strictly increasing, n_alpha >= 2.
        cl, cd: (n_alpha,) for a single Reynolds number, or (n_re, n_alpha) with ``reynolds``.
        reynolds: None, or (n_re,) strictly increasing positive Reynolds numbers of the rows.
        name: a label for plots and reports.
        reynolds_interpolation: ``"pchip"`` or ``"tensor"``, the rule between Reynolds rows
            (module docstring; ignored for a single-row polar).

    Raises:
        ValueError: naming the argument (shapes, ordering, an unknown interpolation rule).

    Call as ``cl, cd = polar(alpha, reynolds)``; ``alpha`` [rad] and ``reynolds`` broadcast.
    """

    alpha: jnp.ndarray
    cl_table: jnp.ndarray  # (n_re, n_alpha)
    cd_table: jnp.ndarray  # (n_re, n_alpha)
    log10_reynolds: jnp.ndarray  # (n_re,)
    coefficients: jnp.ndarray  # (n_alpha - 1, n_re, 4, 2): Akima cubics of (cl, cd) per interval and row
    cl_max: jnp.ndarray  # (n_re,) maximum cl for |alpha| <= 30 deg, per row
    bucket_start: jnp.ndarray | None  # (M,) int32 uniform-bucket table of the alpha knots, or None
    # (n_alpha - 1, n_re, 4, 2): Akima cubics in alpha of the Re slopes d(cl, cd)/dlog10(Re)
    # at the alpha nodes ("tensor" rule), else None
    reynolds_slope_coefficients: jnp.ndarray | None
    name: str = eqx.field(static=True)
    reynolds_interpolation: str = eqx.field(static=True, default="pchip")
    bucket_origin: float = eqx.field(static=True, default=0.0)
    bucket_scale: float = eqx.field(static=True, default=0.0)

    def __init__(self, alpha, cl, cd, reynolds=None, name: str = "polar",
                 reynolds_interpolation: str = "pchip"):
        if reynolds_interpolation not in REYNOLDS_INTERPOLATIONS:
            raise ValueError(f"reynolds_interpolation must be one of {REYNOLDS_INTERPOLATIONS}, "
                             f"got {reynolds_interpolation!r}")
        alpha_np = _as_float_array(alpha, "alpha")
        cl_np = _as_float_array(cl, "cl")
        cd_np = _as_float_array(cd, "cd")
        if alpha_np.ndim != 1 or alpha_np.size < 2:
            raise ValueError(f"alpha must be 1-D with at least 2 entries, got shape {alpha_np.shape}")
        if not np.all(np.diff(alpha_np) > 0):
            raise ValueError("alpha must be strictly increasing")
        if reynolds is None:
            if cl_np.shape != alpha_np.shape or cd_np.shape != alpha_np.shape:
                raise ValueError(
                    f"cl and cd must have the shape of alpha {alpha_np.shape} when reynolds is None, "
                    f"got {cl_np.shape} and {cd_np.shape}"
                )
            cl_np, cd_np = cl_np[None], cd_np[None]
            re_np = np.array([1.0])
        else:
            re_np = _as_float_array(reynolds, "reynolds").reshape(-1)
            if not np.all(re_np > 0):
                raise ValueError(f"reynolds must be > 0, got {re_np}")
            if not np.all(np.diff(re_np) > 0):
                raise ValueError("reynolds must be strictly increasing")
            want = (re_np.size, alpha_np.size)
            if cl_np.shape != want or cd_np.shape != want:
                raise ValueError(
                    f"cl and cd must have shape (n_re, n_alpha) = {want}, got {cl_np.shape} and {cd_np.shape}"
                )
        # Tables are data, not traced values: build them eagerly even when a Polar is first
        # constructed inside a jit trace (naca0012() is cached and must not capture tracers).
        with jax.ensure_compile_time_eval():
            self.alpha = jnp.asarray(alpha_np)
            self.cl_table = jnp.asarray(cl_np)
            self.cd_table = jnp.asarray(cd_np)
            self.log10_reynolds = jnp.asarray(np.log10(re_np))
            # (n_alpha - 1, 4, n_re, 2) -> (n_alpha - 1, n_re, 4, 2): the 8 numbers of one
            # interval and row are contiguous, so a lookup gathers whole rows
            self.coefficients = jnp.moveaxis(
                jnp.stack([_akima_rows(self.alpha, self.cl_table),
                           _akima_rows(self.alpha, self.cd_table)], axis=-1), 1, 2)
            window = np.abs(alpha_np) <= np.deg2rad(30.0)
            if not np.any(window):
                window = np.ones_like(alpha_np, dtype=bool)
            self.cl_max = jnp.asarray(np.max(cl_np[:, window], axis=1))
            self.reynolds_slope_coefficients = None
            if reynolds_interpolation == "tensor" and re_np.size > 1:
                slopes = [pchip_slopes(self.log10_reynolds, t) for t in (self.cl_table, self.cd_table)]
                self.reynolds_slope_coefficients = jnp.moveaxis(
                    jnp.stack([_akima_rows(self.alpha, d) for d in slopes], axis=-1), 1, 2)
            table = bucket_table(alpha_np)
            if table is None:  # very uneven knots: binary search instead
                self.bucket_start, self.bucket_origin, self.bucket_scale = None, 0.0, 0.0
            else:
                self.bucket_origin, self.bucket_scale = table[0], table[1]
                self.bucket_start = jnp.asarray(table[2])
        self.name = name
        self.reynolds_interpolation = reynolds_interpolation

    @property
    def num_reynolds(self) -> int:
        return int(self.log10_reynolds.shape[0])

    def __call__(self, alpha, reynolds=None):
        """Lift and drag coefficients at ``alpha`` [rad] and ``reynolds`` (broadcast).

        ``reynolds`` may be omitted for a single-row polar. Returns (cl, cd), each of the
        broadcast shape. Pass ``reynolds`` with its own (smaller) shape where it is constant
        along an axis (e.g. (n, 1) per station against (n, m) angles): the Reynolds interval
        is then found once per station.
        """
        alpha = jnp.asarray(alpha, dtype=jnp.float64)
        k = self._alpha_interval(alpha)
        s = (alpha - self.alpha[k])[..., None, None]
        n_re = self.num_reynolds
        if n_re == 1:
            c = self.coefficients[k, 0]  # (..., 4, 2)
            both = c[..., 0, :] + s[..., 0] * (c[..., 1, :] + s[..., 0] * (c[..., 2, :] + s[..., 0] * c[..., 3, :]))
            return both[..., 0], both[..., 1]
        if reynolds is None:
            raise ValueError("reynolds is required for a Reynolds-dependent polar")
        knots = self.log10_reynolds
        q = jnp.clip(jnp.log10(jnp.maximum(jnp.asarray(reynolds, dtype=jnp.float64), 1.0)),
                     knots[0], knots[-1])
        shape = jnp.broadcast_shapes(alpha.shape, q.shape)
        if self.reynolds_slope_coefficients is not None:
            return self._tensor_lookup(k, s, q, shape)
        if n_re < 4:  # too few rows for the 4-row window: evaluate every row
            c = self.coefficients[k]  # (..., n_re, 4, 2)
            rows = c[..., 0, :] + s * (c[..., 1, :] + s * (c[..., 2, :] + s * c[..., 3, :]))
            rows = jnp.broadcast_to(rows, shape + rows.shape[-2:])
            both = _pchip_across_rows(knots, jnp.moveaxis(rows, -1, 0),
                                      jnp.broadcast_to(q, shape)[None])
            return both[0], both[1]
        # PCHIP in log10 Re on the interval [j, j+1] needs the slopes at j and j+1, which
        # depend on rows j-1..j+2 only (clipped at the table ends, where the one-sided end
        # slope uses rows 0..2 or n-3..n-1): gather a 4-row window of Akima cubics, not all rows
        j = jnp.clip(jnp.searchsorted(knots, q, side="right") - 1, 0, n_re - 2)
        w = jnp.clip(j - 1, 0, n_re - 4)
        window = jnp.broadcast_to(w, shape)[..., None] + jnp.arange(4)  # (..., 4)
        c = self.coefficients[jnp.broadcast_to(k, shape)[..., None], window]  # (..., 4, 4, 2)
        vals = c[..., 0, :] + s * (c[..., 1, :] + s * (c[..., 2, :] + s * c[..., 3, :]))
        both = _pchip_window(knots, w, j, q, vals)
        return both[..., 0], both[..., 1]

    def _tensor_lookup(self, k, s, q, shape):
        """(cl, cd) of the "tensor" rule: cubic Hermite in log10 Re on the interval [j, j+1],
        its end values and slopes the alpha-cubics of rows j and j+1 at the query angle."""
        knots = self.log10_reynolds
        j = jnp.broadcast_to(jnp.clip(jnp.searchsorted(knots, q, side="right") - 1, 0, knots.shape[0] - 2), shape)
        k = jnp.broadcast_to(k, shape)
        pair = j[..., None] + jnp.arange(2)  # (..., 2)

        def rows(table):  # (..., 2, 2): rows j, j+1 by (cl, cd) at the query angle
            c = table[k[..., None], pair]  # (..., 2, 4, 2)
            return c[..., 0, :] + s * (c[..., 1, :] + s * (c[..., 2, :] + s * c[..., 3, :]))

        vals, slopes = rows(self.coefficients), rows(self.reynolds_slope_coefficients)
        x0 = knots[j]
        h = (knots[j + 1] - x0)[..., None]
        t = ((jnp.broadcast_to(q, shape) - x0)[..., None]) / h
        both = _hermite(t, h, vals[..., 0, :], vals[..., 1, :], slopes[..., 0, :], slopes[..., 1, :])
        return both[..., 0], both[..., 1]

    def _alpha_interval(self, alpha):
        """Index of the alpha interval of each query (end intervals extrapolate)."""
        if self.bucket_start is None:
            k = jnp.searchsorted(self.alpha, alpha, side="right", method="scan") - 1
            return jnp.clip(k, 0, self.alpha.shape[0] - 2)
        return bucket_interval(self.alpha, self.bucket_origin, self.bucket_scale,
                               self.bucket_start, alpha)

    def max_lift(self, reynolds=None):
        """Maximum cl in |alpha| <= 30 deg at ``reynolds`` (same Re rule as the lookup)."""
        if self.num_reynolds == 1:
            return self.cl_max[0] * jnp.ones_like(jnp.asarray(reynolds if reynolds is not None else 0.0))
        log_re = jnp.log10(jnp.maximum(jnp.asarray(reynolds, dtype=jnp.float64), 1.0))
        rows = jnp.broadcast_to(self.cl_max, log_re.shape + self.cl_max.shape)
        return _pchip_across_rows(self.log10_reynolds, rows, log_re)

    # ---- constructors from files ------------------------------------------------------
    @classmethod
    def from_file(cls, path, angle_unit: str = "deg", name: str | None = None) -> "Polar":
        """Read a CCBlade-format polar file.

        Format: line 1 free text, line 2 Reynolds number, line 3 Mach number, then rows
        ``alpha cl cd [cm ...]`` (extra columns ignored). ``angle_unit`` is "deg" or "rad".
        The Re and Mach header values are informative only (single-Re table).
        """
        if angle_unit not in ("deg", "rad"):
            raise ValueError(f"angle_unit must be 'deg' or 'rad', got {angle_unit!r}")
        path = os.fspath(path)
        if not os.path.isfile(path):
            raise ValueError(f"path: no polar file at {path!r}")
        with open(path) as fh:
            lines = fh.read().splitlines()
        if len(lines) < 5:
            raise ValueError(f"path: {path!r} is too short to be a CCBlade polar file")
        try:
            float(lines[1].split()[0])
            float(lines[2].split()[0])
        except (ValueError, IndexError) as exc:
            raise ValueError(
                f"path: {path!r} does not parse as a CCBlade polar (lines 2 and 3 must be Re and Mach)"
            ) from exc
        rows = []
        for k, line in enumerate(lines[3:], start=4):
            parts = line.split()
            if not parts:
                continue
            try:
                rows.append([float(v) for v in parts[:3]])
            except ValueError as exc:
                raise ValueError(f"path: {path!r} line {k} does not parse: {line!r}") from exc
            if len(rows[-1]) < 3:
                raise ValueError(f"path: {path!r} line {k} needs alpha, cl, cd: {line!r}")
        data = np.asarray(rows)
        alpha = np.deg2rad(data[:, 0]) if angle_unit == "deg" else data[:, 0]
        return cls(alpha, data[:, 1], data[:, 2], name=name or os.path.basename(path))

    @classmethod
    def from_csv(cls, path, name: str | None = None, reynolds_interpolation: str = "pchip") -> "Polar":
        """Read a long-format CSV with columns ``alpha_deg, Re, CL, CD`` (others ignored).

        Lines starting with '#' are comments. Every Re must have the same alpha grid.
        ``reynolds_interpolation``: see :class:`Polar`.
        """
        path = os.fspath(path)
        if not os.path.isfile(path):
            raise ValueError(f"path: no polar file at {path!r}")
        with open(path) as fh:
            return cls._from_csv_lines(fh.read().splitlines(), name or os.path.basename(path), path,
                                       reynolds_interpolation)

    @classmethod
    def _from_csv_lines(cls, lines, name, where, reynolds_interpolation: str = "pchip") -> "Polar":
        body = [ln for ln in lines if ln.strip() and not ln.lstrip().startswith("#")]
        reader = csv.DictReader(body)
        need = {"alpha_deg", "Re", "CL", "CD"}
        if reader.fieldnames is None or not need.issubset(reader.fieldnames):
            raise ValueError(f"path: {where!r} must have columns {sorted(need)}, got {reader.fieldnames}")
        try:
            rows = [(float(r["alpha_deg"]), float(r["Re"]), float(r["CL"]), float(r["CD"])) for r in reader]
        except (TypeError, ValueError) as exc:
            raise ValueError(f"path: {where!r} has a non-numeric entry") from exc
        data = np.asarray(rows)
        res = np.unique(data[:, 1])
        alphas = np.unique(data[:, 0])
        cl = np.full((res.size, alphas.size), np.nan)
        cd = np.full_like(cl, np.nan)
        ia = np.searchsorted(alphas, data[:, 0])
        ir = np.searchsorted(res, data[:, 1])
        cl[ir, ia] = data[:, 2]
        cd[ir, ia] = data[:, 3]
        if np.isnan(cl).any():
            raise ValueError(f"path: {where!r} does not hold the same alpha grid for every Re")
        if res.size == 1:
            return cls(np.deg2rad(alphas), cl[0], cd[0], name=name)
        return cls(np.deg2rad(alphas), cl, cd, reynolds=res, name=name,
                   reynolds_interpolation=reynolds_interpolation)


@functools.lru_cache(maxsize=1)
def naca0012() -> Polar:
    """The shipped default: NACA 0012, +-180 deg, Re 5e4..1e6 (NeuralFoil 360-degree table).

    Source: ../shared/reference/bemt/airfoils/naca0012_neuralfoil_360.csv (AeroSandbox 4.2.10,
    NeuralFoil xlarge, n_crit 9, Mach 0), copied into the package data.
    """
    text = resources.files("proprotor_jax").joinpath("data/naca0012_neuralfoil_360.csv").read_text()
    return Polar._from_csv_lines(text.splitlines(), "NACA 0012 (NeuralFoil, 360 deg)", "naca0012 data")


def _as_float_array(value, name):
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric") from exc
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return arr


def _akima_rows(alpha, table):
    """Akima cubic coefficients (n_alpha - 1, 4, n_re) for every row of ``table`` (n_re, n_alpha)."""
    values = table.T  # (n_alpha, n_re)
    return hermite_coefficients(alpha, values, akima_slopes(alpha, values))


def _pchip_window(knots, w, j, q, vals):
    """PCHIP across Reynolds rows from a 4-row window (same values as :func:`_pchip_across_rows`).

    Args:
        knots: (n_re,) log10 Re of the rows, n_re >= 4.
        w, j: window start and interval index (j - w in 0..2), shape S broadcasting against
            ``vals.shape[:-2]``.
        q: query log10 Re (clamped to the knots), shape S.
        vals: (..., 4, 2) the (cl, cd) values of rows w..w+3 at the query angle.
    Returns:
        (..., 2) interpolated (cl, cd).

    The window's inner knots get the interior Fritsch-Carlson slope; its end knots get the
    one-sided end slope, which is the table's slope exactly when they are the table's ends,
    and the only case in which the interval uses them (j = 0 or j = n_re - 2).
    """
    xw = knots[w[..., None] + jnp.arange(4)]  # S + (4,)
    h = jnp.diff(xw, axis=-1)[..., None]  # S + (3, 1)
    m = jnp.diff(vals, axis=-2) / h  # (..., 3, 2)
    h0, h1, h2 = h[..., 0, :], h[..., 1, :], h[..., 2, :]
    m0, m1, m2 = m[..., 0, :], m[..., 1, :], m[..., 2, :]
    far_first = (jax.lax.stop_gradient(vals[..., 2, :]) - vals[..., 1, :]) / h1
    far_last = (vals[..., 2, :] - jax.lax.stop_gradient(vals[..., 1, :])) / h1
    slopes = jnp.stack([pchip_end_slope(h0, h1, m0, m1, far_first),
                        pchip_interior_slope(h0, h1, m0, m1),
                        pchip_interior_slope(h1, h2, m1, m2),
                        pchip_end_slope(h2, h1, m2, m1, far_last)], axis=-2)  # (..., 4, 2)
    local = (j - w)[..., None] == jnp.arange(4)  # one-hot of the interval's left knot
    right = (j - w + 1)[..., None] == jnp.arange(4)
    pick = lambda a, oh: jnp.sum(jnp.where(oh[..., None], a, 0.0), axis=-2)  # noqa: E731
    y0, y1, d0, d1 = pick(vals, local), pick(vals, right), pick(slopes, local), pick(slopes, right)
    x0 = jnp.sum(jnp.where(local, xw, 0.0), axis=-1)
    x1 = jnp.sum(jnp.where(right, xw, 0.0), axis=-1)
    hh = (x1 - x0)[..., None]
    t = ((q - x0)[..., None]) / hh
    return _hermite(t, hh, y0, y1, d0, d1)


def _pchip_across_rows(knots, rows, query):
    """PCHIP in the last axis of ``rows`` (..., n) at ``query`` (...), clamped to the knots.

    Every element has its own data row: slopes are computed row-wise, then one interval is
    gathered per element.
    """
    n = knots.shape[0]
    q = jnp.clip(query, knots[0], knots[-1])
    vals = jnp.moveaxis(rows, -1, 0)  # (n, ...)
    slopes = pchip_slopes(knots, vals)
    idx = jnp.clip(jnp.searchsorted(knots, q, side="right") - 1, 0, n - 2)
    def take(a, i):
        return jnp.take_along_axis(jnp.moveaxis(a, 0, -1), i[..., None], axis=-1)[..., 0]
    y0, y1 = take(vals, idx), take(vals, idx + 1)
    d0, d1 = take(slopes, idx), take(slopes, idx + 1)
    h = knots[idx + 1] - knots[idx]
    t = (q - knots[idx]) / h
    return _hermite(t, h, y0, y1, d0, d1)


def _hermite(t, h, y0, y1, d0, d1):
    """Cubic Hermite on an interval of width h at t in [0, 1], from the end values y0, y1 and
    end slopes d0, d1 (broadcast)."""
    return ((1 + 2 * t) * (1 - t) ** 2 * y0 + t * (1 - t) ** 2 * h * d0
            + t**2 * (3 - 2 * t) * y1 + t**2 * (t - 1) * h * d1)


#: chord fractions of :func:`naca4_mean_line`'s camber lines: 0, 0.05, ..., 1 (as the contour
#: camber lines of :mod:`proprotor_jax.io.rotor_tables`). 21 points put the lattice's
#: thin-airfoil zero-lift angle of a NACA 4412 within 0.02 deg of the exact mean line's
#: (-4.139 vs -4.154 deg; 41 points: -4.150), far finer than the lattice's chordwise panels
#: (8 in the configs), which sample the line by linear interpolation.
CAMBER_POINTS = 21


def naca4_camber(designation: str) -> tuple[float, float]:
    """(m, p) of a NACA 4-digit designation "nacaMPTT" (case-insensitive, e.g. "naca4412"):
    maximum camber m = M / 100 [chord] at p = P / 10 [chord] (thickness TT is not used).
    ValueError for anything else, and for a cambered section with p = 0 ("naca4012")."""
    text = designation.strip().lower() if isinstance(designation, str) else None
    if text is None or len(text) != 8 or not text.startswith("naca") or not text[4:].isdigit():
        raise ValueError(f"not a NACA 4-digit designation such as 'naca4412': {designation!r}")
    m, p = int(text[4]) / 100.0, int(text[5]) / 10.0
    if m > 0 and p == 0:
        raise ValueError(f"{designation!r}: a cambered NACA 4-digit section needs its camber position "
                         f"(second digit) in 1..9")
    return m, p


def naca4_mean_line(designation: str, num_points: int = CAMBER_POINTS) -> np.ndarray:
    """Mean camber line (num_points,) of a NACA 4-digit section: heights / chord above the
    chord line at ``num_points`` equally spaced chord fractions x = 0 .. 1 (leading to
    trailing edge), positive toward the suction side (the convention of
    ``pj.uvlm.simulate(camber=...)``).

    The analytic mean line (Abbott & von Doenhoff, *Theory of Wing Sections*, 1959, sec. 6.4),
    with (m, p) from :func:`naca4_camber`:
    z = m / p^2 (2 p x - x^2) for x < p, z = m / (1 - p)^2 ((1 - 2 p) + 2 p x - x^2) for x >= p;
    zero at both ends, maximum m at x = p. A symmetric section ("naca0012") gives zeros."""
    m, p = naca4_camber(designation)
    if isinstance(num_points, bool) or not isinstance(num_points, int) or num_points < 3:
        raise ValueError(f"num_points must be an integer >= 3, got {num_points!r}")
    x = np.linspace(0.0, 1.0, num_points)
    if m == 0:
        return np.zeros_like(x)
    front = m / p**2 * (2.0 * p * x - x * x)
    back = m / (1.0 - p) ** 2 * ((1.0 - 2.0 * p) + 2.0 * p * x - x * x)
    return np.where(x < p, front, back)


# ---- one polar per station ----------------------------------------------------------------
# A rotor may carry one Polar per station (blended sections). Looking each station up in its
# own call would copy the lookup's graph once per station into every traced program (compile
# time grows with the station count); instead the stations whose polars have the same table
# shapes and alpha buckets are stacked and looked up in one vmapped call.


def _layout(polar: Polar):
    """What must agree for two polars to be stacked: the static bucket settings and the
    shapes of the table leaves (the name may differ)."""
    leaves = jax.tree.leaves(polar)
    return (polar.bucket_origin, polar.bucket_scale, polar.bucket_start is None,
            tuple((leaf.shape, leaf.dtype) for leaf in leaves))


def _stacked(polars) -> Polar:
    """One Polar whose table leaves carry a leading axis over ``polars`` (same layout)."""
    treedef = jax.tree.structure(polars[0])
    columns = zip(*(jax.tree.leaves(p) for p in polars))
    return jax.tree.unflatten(treedef, [jnp.stack(column) for column in columns])


def _by_layout(polars) -> list[np.ndarray]:
    groups: dict = {}
    for i, polar in enumerate(polars):
        groups.setdefault(_layout(polar), []).append(i)
    return [np.asarray(idx) for idx in groups.values()]


def _per_station(polars, lookup, *station_arrays):
    """Apply ``lookup(polar, *arrays)`` station by station (arrays: leading axis = station),
    one vmapped call per group of polars with the same layout; results stacked on axis 0."""
    n = len(polars)
    for a in station_arrays:
        if a.ndim < 1 or a.shape[0] != n:
            raise ValueError(f"per-station lookup: arrays need a leading axis of {n} stations, "
                             f"got shape {a.shape}")
    groups = _by_layout(polars)
    results = None
    for idx in groups:
        values = jax.vmap(lookup)(_stacked([polars[i] for i in idx]), *(a[idx] for a in station_arrays))
        if len(groups) == 1:
            return values
        if results is None:
            results = [jnp.zeros((n,) + v.shape[1:], v.dtype) for v in values]
        results = [r.at[idx].set(v) for r, v in zip(results, values)]
    return tuple(results)


def station_coefficients(polars, alpha, reynolds):
    """(cl, cd) with one polar per station: ``polars`` a sequence of n :class:`Polar`,
    ``alpha`` [rad] of shape (n, ...), ``reynolds`` broadcastable to it with the same leading
    axis (e.g. (n, 1)). Same values as looking up station i in ``polars[i]``."""
    alpha = jnp.asarray(alpha, dtype=jnp.float64)
    reynolds = jnp.asarray(reynolds, dtype=jnp.float64)
    if reynolds.ndim < alpha.ndim:
        reynolds = reynolds.reshape(reynolds.shape + (1,) * (alpha.ndim - reynolds.ndim))
    return _per_station(polars, lambda p, a, r: p(a, r), alpha, reynolds)


def station_max_lift(polars, reynolds):
    """(n, ...) maximum cl (|alpha| <= 30 deg) of station i's polar at ``reynolds[i]``."""
    reynolds = jnp.asarray(reynolds, dtype=jnp.float64)
    return _per_station(polars, lambda p, r: (p.max_lift(r),), reynolds)[0]


__all__ = ["Polar", "naca0012", "naca4_camber", "naca4_mean_line", "CAMBER_POINTS", "station_coefficients",
           "station_max_lift"]
