"""Pulling apart tied PCHIP control points (shared by pj.optimize and the OpenMDAO helper)."""

from __future__ import annotations

import numpy as np


def separate_ties(values, bounds, tol=1e-9, gap=0.01):
    """Control points with tied neighbours pulled apart, or None when nothing is tied.

    PCHIP's limiter is not differentiable where two neighbouring control points are equal
    (e.g. the last two chord points both at the lower bound), and SLSQP can stop at such a
    kink on the derivative of the wrong side. ``pj.optimize`` restarts from the tie pulled
    apart; do the same in an OpenMDAO driver loop::

        prob.run_driver()
        for name in ("chord_cp", "twist_cp"):
            new = separate_ties(prob.get_val(name), physical_bounds(settings)[name])
            ...  # set it, run_driver again, keep the better result

    Args:
        values: (n,) control points (physical units); bounds: (lower, upper).
        tol, gap: tie tolerance and the move, both as fractions of ``upper - lower``; the
            member of the pair nearer the blade middle moves, inward from any bound.
    """
    lo, hi = (float(b) for b in bounds)
    span = hi - lo
    x = np.array(values, dtype=np.float64).reshape(-1)
    changed = False
    for a in range(len(x) - 1):
        if abs(x[a] - x[a + 1]) <= tol * span:
            move = a if a != 0 else a + 1
            x[move] = np.clip(x[move] + (gap if (x[move] - lo) < 0.5 * span else -gap) * span, lo, hi)
            changed = True
    return x if changed else None
