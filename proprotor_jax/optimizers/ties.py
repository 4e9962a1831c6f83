"""Pulling apart tied PCHIP control points (shared by pj.optimize and the OpenMDAO helper)."""

from __future__ import annotations

import itertools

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


def per_group(x, groups, moves):
    """x (a copy) with ``moves[j]`` applied to ``x[groups[j]]`` for each control-point group;
    a move returns the group's new values or None (unchanged). None when no move changed
    anything."""
    x = np.array(x, dtype=float)
    changed = False
    for idx, move in zip(groups, moves):
        moved = move(x[idx])
        if moved is not None:
            x[idx] = moved
            changed = True
    return x if changed else None


def tied_points_on_bounds(prob, x, tol=1e-9):
    """Scaled-vector indices of control points tied with a neighbour, and whether all of them
    lie on a bound of the scaled box [0, 1] (the only ties :func:`one_sided_tie_check` handles)."""
    x = np.asarray(x, dtype=np.float64)
    tied = set()
    for idx in prob.control_point_groups():
        for a, b in itertools.pairwise(idx):
            if abs(x[a] - x[b]) <= tol:
                tied.update((a, b))
    tied = sorted(tied)
    on_bounds = all(x[i] <= tol or x[i] >= 1.0 - tol for i in tied)
    return tied, on_bounds


def one_sided_tie_check(prob, x, multipliers, eps=1e-8):
    """One-sided first-order check at a KKT point whose tied control points lie on bounds.

    At a tie PCHIP's slope formula switches branch, and the exact gradient there is that of the
    branch the tie itself selects (zero slope change), which can differ from the derivative in
    the direction the point may actually move (inward from its bound). For each tied point i
    with inward sign s_i (+1 off a lower bound, -1 off an upper bound) this returns the
    first-order change of the objective along the inward move, with the constraints priced by
    their multipliers:

        D_i = s_i df/dx_i + sum_eq lam_j s_i dg_j/dx_i + sum_ineq lam_j max(0, s_i dg_j/dx_i),

    with the derivatives on the smooth piece that the inward move enters, evaluated at
    x + eps * s_i * e_i (error O(eps)), by
    :meth:`~proprotor_jax.DesignProblem.one_sided_gradients` (the model's derivatives at x,
    where it is smooth, chained with the spline's at the probe: no model run per tied point).
    An equality is held (its multiplier prices the correction); an active inequality is
    priced only where the move pushes it toward violation. Where the move relaxes it
    (s_i dg_j/dx_i < 0) it earns nothing: an inequality that becomes inactive cannot pay for a
    worse objective, so counting its multiplier there (the plain Lagrangian derivative) would
    call an optimum a failure (e.g. a control point at the end of a plateau whose inward move
    relaxes the curvature row that holds it at the tie). D_i >= 0 for all i: no single
    tied point can move inward with a first-order gain. It checks the coordinate directions,
    not every combination of them.

    Args:
        prob: a DesignProblem; x: (n,) scaled point; multipliers: (m,) constraint multipliers
            of the KKT fit at x (kkt_measures' "multipliers").
    Returns:
        dict {index: D_i} over the tied points, empty when there is no tie.
    """
    x = np.asarray(x, dtype=np.float64)
    lam = np.asarray(multipliers, dtype=np.float64)
    is_eq = np.array([k == "eq" for k in prob.constraint_kinds], dtype=bool)
    if lam.shape != is_eq.shape or np.any(lam[~is_eq] < 0):
        raise ValueError(f"multipliers must have shape {is_eq.shape} and be >= 0 on inequalities")
    tied, on_bounds = tied_points_on_bounds(prob, x)
    if not on_bounds:
        raise ValueError("one_sided_tie_check handles ties on bounds only; x has a tie off the bounds")
    out = {}
    for i in tied:
        s = 1.0 if x[i] <= 0.5 else -1.0
        df, dg = prob.one_sided_gradients(x, i, s, eps)  # the model's derivatives at x: no model run
        move = s * np.asarray(dg).reshape(len(lam), -1)[:, i]  # constraint change per unit move
        priced = np.where(is_eq, lam * move, lam * np.maximum(move, 0.0))
        out[i] = float(s * np.asarray(df)[i] + np.sum(priced))
    return out


def tie_check_record(prob, x, kkt, stationarity_tol):
    """The one-sided tie check at a KKT point ``x`` (``kkt``: its kkt_measures) as stored in a
    result: {"indices", "one_sided_lagrangian_derivatives", "passed"}; None when x has no tied
    control points or a tie off the bounds (which the check cannot settle), as for problems
    without PCHIP control points (empty ``control_point_groups``)."""
    tied, on_bounds = tied_points_on_bounds(prob, x)
    if not tied or not on_bounds:
        return None
    d = one_sided_tie_check(prob, x, kkt["multipliers"])
    passed = min(d.values()) >= -stationarity_tol
    return {"indices": list(d), "one_sided_lagrangian_derivatives": list(d.values()), "passed": bool(passed)}


def tied_runs_off_bounds(values, tol=1e-9):
    """Runs (lists of indices, length >= 2) of neighbouring control points that are equal to
    within ``tol`` and lie off the bounds of the scaled box [0, 1]."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    runs, run = [], [0]
    for k in range(1, len(v) + 1):
        if k < len(v) and abs(v[k] - v[k - 1]) <= tol:
            run.append(k)
            continue
        if len(run) >= 2 and all(tol < v[i] < 1.0 - tol for i in run):
            runs.append(run)
        run = [k]
    return runs


def bend_tied_runs(values, bend, gap=2e-3, tol=1e-9):
    """Control points with every tied run off the bounds bent apart, or None when there is none.

    A run of equal control points (a plateau) is a kink of PCHIP: its slopes are zero there and
    the exact derivative is that of the zero-slope branch. Linearized on that branch, the
    curvature rows forbid any unequal move of the run (a Hermite piece with zero end slopes is
    S-shaped), so SLSQP can only move the plateau as a whole. The run is bent by ``gap`` (scaled units) into a small arch, ``bend`` = +1 up
    (concave down, allowed by the chord rows c'' <= 0) or -1 down (the twist rows theta'' >= 0),
    plus a tilt of gap/4 across the run so that no two neighbours stay equal; clipped to [0, 1].
    """
    v = np.array(values, dtype=np.float64).reshape(-1)
    runs = tied_runs_off_bounds(v, tol)
    if not runs:
        return None
    for run in runs:
        t = (np.arange(len(run)) + 1.0) / (len(run) + 1.0)
        v[run] = np.clip(v[run] + gap * (bend * np.sin(np.pi * t) + 0.25 * t), 0.0, 1.0)
    return v


def snap_to_bound_plateaus(values, near=1e-3, tol=1e-9):
    """Control points within ``near`` (scaled units) of a neighbour that lies on a bound of
    [0, 1], moved onto that bound (repeated along a chain); None when nothing moves.

    Just below a plateau on a bound (e.g. chord points 1-3 on the upper bound and point 4 at
    0.9993) the secant to the plateau is tiny and PCHIP bends sharply on that scale: SLSQP
    then crawls with steps of 1e-5 while the optimum may be the point on the plateau. The
    restarted run starts on the plateau; the one-sided tie check decides whether it stays.
    """
    v = np.array(values, dtype=np.float64).reshape(-1)
    moved = False
    changed = True
    while changed:
        changed = False
        for i in range(len(v)):
            if v[i] <= tol or v[i] >= 1.0 - tol:
                continue
            for j in (i - 1, i + 1):
                if 0 <= j < len(v) and (v[j] <= tol or v[j] >= 1.0 - tol):
                    bound = 0.0 if v[j] <= tol else 1.0
                    if abs(v[i] - bound) <= near:
                        v[i] = bound
                        moved = changed = True
                        break
    return v if moved else None
