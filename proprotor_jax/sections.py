"""Airfoil sections along the span: the polar and camber line of a station, interpolated
linearly in radius between tabulated sections.

The one implementation behind the measured rotors' tables (:mod:`proprotor_jax.io.rotor_tables`)
and a config's ``[[rotor.section]]`` entries (:class:`proprotor_jax.settings.RotorConfig`).
Sections sit at radii given as fractions r / R_tip, strictly increasing. A station at r / R_tip
= f between the sections k and k + 1 takes the weight w = (f - f_k) / (f_{k+1} - f_k) and

* the polar (1 - w) P_k + w P_{k+1} (:func:`blend_polars`): a :class:`~proprotor_jax.Polar`
  tabulated on the union of the two polars' angle knots and Reynolds rows, whose values there
  are exactly the blend of the two polars' lookups; between the knots it is the Akima / PCHIP
  lookup of those values (not exactly the blend of the two lookups: Akima's slopes are not
  linear in the data, a difference of second order in the knot spacing);
* the camber line (1 - w) z_k + w z_{k+1}.

Outside the sections' range a station takes the nearest section (w clamped to [0, 1]).
"""

from __future__ import annotations

import jax
import numpy as np

from .airfoil import Polar


def span_interval(fractions, fraction: float) -> tuple[int, float]:
    """(k, w): the section k at or below ``fraction`` and the weight w in [0, 1] of section
    k + 1, so that a property is (1 - w) p_k + w p_{k+1}.

    Args:
        fractions: (n,) section radii r / R_tip, strictly increasing, n >= 1.
        fraction: the station's r / R_tip.

    With one section, (0, 0.0). Outside the range, the nearest end (w = 0 or 1).
    """
    f = np.asarray(fractions, dtype=np.float64)
    if f.size == 1:
        return 0, 0.0
    k = int(np.clip(np.searchsorted(f, fraction) - 1, 0, f.size - 2))
    w = float(np.clip((fraction - f[k]) / max(f[k + 1] - f[k], 1e-12), 0.0, 1.0))
    return k, w


def same_tables(a: Polar, b: Polar) -> bool:
    """Whether two polars hold identical tables (angles, Reynolds rows, cl, cd)."""
    pairs = ((a.alpha, b.alpha), (a.log10_reynolds, b.log10_reynolds),
             (a.cl_table, b.cl_table), (a.cd_table, b.cd_table))
    return all(np.shape(x) == np.shape(y) and np.array_equal(np.asarray(x), np.asarray(y)) for x, y in pairs)


def _tables_on(polar: Polar, alpha: np.ndarray, log10_re: np.ndarray | None):
    """(cl, cd) of ``polar`` on the grid (n_re, n_alpha): its own table where the grid is its
    own (no rounding), else its lookup at the knots (log10_re None: Re-independent rows)."""
    own_re = log10_re is None or np.array_equal(log10_re, np.asarray(polar.log10_reynolds))
    if own_re and np.array_equal(alpha, np.asarray(polar.alpha)):
        return np.asarray(polar.cl_table), np.asarray(polar.cd_table)
    re = None if polar.num_reynolds == 1 else 10.0 ** log10_re[:, None]
    # tables are data: evaluate eagerly also when first built inside a jit trace (the
    # station polars are cached and must not hold tracers)
    with jax.ensure_compile_time_eval():
        cl, cd = polar(alpha[None, :], re)
    rows = 1 if log10_re is None else log10_re.size
    return np.broadcast_to(np.asarray(cl), (rows, alpha.size)), np.broadcast_to(np.asarray(cd), (rows, alpha.size))


def blend_polars(a: Polar, b: Polar, weight: float, name: str | None = None) -> Polar:
    """The polar (1 - weight) a + weight b, tabulated (module docstring).

    Args:
        a, b: the two sections' polars (one Reynolds row or several; a one-row polar is
            Re-independent and takes every row of the other).
        weight: w in [0, 1], the share of ``b``.
        name: the blended polar's label (default "a|b@w").

    Returns:
        ``a`` itself where w = 0 or the two tables are identical, ``b`` where w = 1 (so that
        stations between equal sections share one Polar object), else a new Polar on the union
        of the angle knots [rad] and Reynolds rows, whose table is exactly
        (1 - w) a(alpha_i, Re_j) + w b(alpha_i, Re_j).

    Raises:
        ValueError: weight outside [0, 1] or not finite.
    """
    if not (np.isfinite(weight) and 0.0 <= weight <= 1.0):
        raise ValueError(f"weight must be in [0, 1], got {weight!r}")
    if weight == 0.0 or a is b or same_tables(a, b):
        return a
    if weight == 1.0:
        return b
    alpha = np.union1d(np.asarray(a.alpha), np.asarray(b.alpha))
    rows = [np.asarray(p.log10_reynolds) for p in (a, b) if p.num_reynolds > 1]
    log10_re = np.unique(np.concatenate(rows)) if rows else None
    cla, cda = _tables_on(a, alpha, log10_re)
    clb, cdb = _tables_on(b, alpha, log10_re)
    cl, cd = (1 - weight) * cla + weight * clb, (1 - weight) * cda + weight * cdb
    label = name or f"{a.name}|{b.name}@{weight:.3f}"
    if log10_re is None:
        return Polar(alpha, cl[0], cd[0], name=label)
    return Polar(alpha, cl, cd, reynolds=10.0**log10_re, name=label)


def station_section(fractions, polars, fraction: float, camber_lines=None, name: str | None = None):
    """(polar, camber line or None) of a station at r / R_tip = ``fraction``.

    Args:
        fractions: (n,) section radii r / R_tip, strictly increasing.
        polars: n :class:`~proprotor_jax.Polar` of the sections.
        fraction: the station's r / R_tip.
        camber_lines: None, or (n, K) camber heights / chord of the sections.
        name: label of a blended polar.
    """
    k, w = span_interval(fractions, fraction)
    if len(polars) == 1:
        return polars[0], (None if camber_lines is None else np.asarray(camber_lines[0], dtype=np.float64))
    polar = blend_polars(polars[k], polars[k + 1], w, name=name)
    if camber_lines is None:
        return polar, None
    return polar, (1 - w) * np.asarray(camber_lines[k]) + w * np.asarray(camber_lines[k + 1])


__all__ = ["span_interval", "blend_polars", "same_tables", "station_section"]
