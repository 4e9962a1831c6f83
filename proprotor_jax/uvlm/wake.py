"""Preallocated, masked free wake: segments of a ring grid, core growth, shedding, convection.

A wake of one surface is a grid of vortex rings: node rows r = 0..R (row 0 is attached to the
surface's trailing-edge line, row r is r time steps old), ring rows r = 0..R-1 with strengths
(n,). Shapes are fixed: rings not shed yet carry zero circulation, which makes their
contribution exactly zero (the mask is the strength itself); their nodes sit at finite,
non-degenerate prescribed positions beyond the last shed row so the kernel never sees 0/0.

Core growth (Lamb-Oseen with Squire's turbulent-viscosity factor, as PteraSoftware):
    rc^2 = rc0^2 + 4 * LAMB_OSEEN * (nu + a1 |Gamma|) * age,
with |Gamma| smoothed as sqrt(Gamma^2 + eps^2) so the core is differentiable everywhere.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from .kernel import Segments

#: Lamb-Oseen constant of the viscous core growth (the only place its value is written)
LAMB_OSEEN = 1.25643
_GAMMA_EPS = 1e-9  # m^2/s, smoothing of |Gamma| in the core law


class WakeState(NamedTuple):
    """Wakes of S surfaces: nodes (S, R+1, n+1, 3) [m], gamma (S, R, n) [m^2/s]."""

    nodes: jnp.ndarray
    gamma: jnp.ndarray


def grid_segment_strengths(gamma):
    """Net circulation of the segments of a ring grid with strengths (..., M, N).

    Returns (span (..., M+1, N), chord (..., M, N+1)): the segment on node row i going
    toward +j carries Gamma_i - Gamma_{i-1}; the segment on column j going toward +i carries
    Gamma_{j-1} - Gamma_j (out-of-range rings count as zero).
    """
    zr = jnp.zeros(gamma.shape[:-2] + (1, gamma.shape[-1]), gamma.dtype)
    gp = jnp.concatenate([zr, gamma, zr], axis=-2)
    span = gp[..., 1:, :] - gp[..., :-1, :]
    zc = jnp.zeros(gamma.shape[:-1] + (1,), gamma.dtype)
    gc = jnp.concatenate([zc, gamma, zc], axis=-1)
    chord = gc[..., :-1] - gc[..., 1:]
    return span, chord


def grid_segments(nodes, gamma, core2_fn=None, row_age=None):
    """All segments of ring grids: nodes (..., M+1, N+1, 3), gamma (..., M, N).

    ``core2_fn(gamma_seg, age_rows)`` gives squared cores; ``row_age`` (M+1,) is the age of
    each node row [s] (chordwise segments use the mean of their two rows). Without them a
    zero-age core of 0 is returned (the caller fills it).
    """
    g_span, g_chord = grid_segment_strengths(gamma)
    a_span, b_span = nodes[..., :, :-1, :], nodes[..., :, 1:, :]
    a_chord, b_chord = nodes[..., :-1, :, :], nodes[..., 1:, :, :]
    if row_age is None:
        c_span = jnp.zeros_like(g_span)
        c_chord = jnp.zeros_like(g_chord)
    else:
        age_span = jnp.broadcast_to(row_age[:, None], g_span.shape)
        mid = 0.5 * (row_age[1:] + row_age[:-1])
        age_chord = jnp.broadcast_to(mid[:, None], g_chord.shape)
        c_span = core2_fn(g_span, age_span)
        c_chord = core2_fn(g_chord, age_chord)
    return Segments(
        jnp.concatenate([a_span.reshape(-1, 3), a_chord.reshape(-1, 3)]),
        jnp.concatenate([b_span.reshape(-1, 3), b_chord.reshape(-1, 3)]),
        jnp.concatenate([g_span.reshape(-1), g_chord.reshape(-1)]),
        jnp.concatenate([c_span.reshape(-1), c_chord.reshape(-1)]),
    )


def grid_segments_by_row(nodes, gamma, core2_fn, row_age):
    """The segments of :func:`grid_segments` ordered by age row, for wakes.

    Per surface (leading axes ...), row i = 0..M holds the N spanwise segments of node row i,
    then the N+1 chordwise segments of ring row i (row M: N+1 zero-length, zero-strength
    placeholders on node row M), so a surface has (M+1)(2N+1) segments and those of the rows
    shed so far form a prefix (:func:`wake_prefix_length`), which lets the kernel skip the
    empty slots of a preallocated wake at run time.
    """
    g_span, g_chord = grid_segment_strengths(gamma)
    zc = jnp.zeros_like(g_chord[..., :1, :])
    g_chord = jnp.concatenate([g_chord, zc], axis=-2)  # (..., M+1, N+1)
    a_span, b_span = nodes[..., :, :-1, :], nodes[..., :, 1:, :]
    a_chord = nodes
    b_chord = jnp.concatenate([nodes[..., 1:, :, :], nodes[..., -1:, :, :]], axis=-3)
    mid = jnp.concatenate([0.5 * (row_age[1:] + row_age[:-1]), row_age[-1:]])
    c_span = core2_fn(g_span, jnp.broadcast_to(row_age[:, None], g_span.shape))
    c_chord = core2_fn(g_chord, jnp.broadcast_to(mid[:, None], g_chord.shape))
    lead = g_span.shape[:-1]  # (..., M+1)

    def rows(x_span, x_chord):
        return jnp.concatenate([x_span, x_chord], axis=len(lead)).reshape((-1,) + x_span.shape[len(lead) + 1:])

    return Segments(rows(a_span, a_chord), rows(b_span, b_chord), rows(g_span, g_chord), rows(c_span, c_chord))


def wake_prefix_length(active_rings, num_span):
    """Number of leading segments per surface in :func:`grid_segments_by_row` that can be
    non-zero when ``active_rings`` ring rows have been shed: rows 0..active_rings."""
    return (active_rings + 1) * (2 * num_span + 1)


def core_law(core_radius, viscosity_kinematic, squire, scale=1.0):
    """The squared-core function (gamma_seg, age) -> rc^2 [m^2] of wake segments:
    scale^2 (rc0^2 + 4 * LAMB_OSEEN * (nu + a1 |Gamma|) * age). ``scale`` multiplies the whole
    core radius (1 by default; the core-convergence study divides it by 3)."""

    def core2(gamma_seg, age):
        mag = jnp.sqrt(gamma_seg * gamma_seg + _GAMMA_EPS**2)
        return scale**2 * (core_radius**2 + 4.0 * LAMB_OSEEN * (viscosity_kinematic + squire * mag) * age)

    return core2


def shed_and_convect(wake: WakeState, node_velocity, dt, te_line, te_gamma) -> WakeState:
    """One step of the wake: move every node by ``node_velocity * dt`` (explicit Euler), push
    the grid back one row (the oldest node row and ring fall off the preallocated end), attach
    a new node row 0 at ``te_line`` (S, n+1, 3) and give the new ring row 0 the trailing-edge
    circulation ``te_gamma`` (S, n) (Kelvin: the shed ring keeps the strength the trailing-edge
    ring had). ``node_velocity`` has the shape of ``wake.nodes[:, :-1]`` (the last row is
    dropped, so its velocity is never needed)."""
    moved = wake.nodes[:, :-1] + node_velocity * dt
    nodes = jnp.concatenate([te_line[:, None], moved], axis=1)
    gamma = jnp.concatenate([te_gamma[:, None], wake.gamma[:, :-1]], axis=1)
    return WakeState(nodes, gamma)


def pad_wake(wake: WakeState, extra_rows: int) -> WakeState:
    """Grow the capacity by ``extra_rows`` empty rings at the old end; their nodes continue
    the last row spacing (non-degenerate, zero strength)."""
    if extra_rows <= 0:
        return wake
    last = wake.nodes[:, -1]
    step = wake.nodes[:, -1] - wake.nodes[:, -2]
    k = jnp.arange(1, extra_rows + 1, dtype=last.dtype)
    new = last[:, None] + k[None, :, None, None] * step[:, None]
    zeros = jnp.zeros(wake.gamma.shape[:1] + (extra_rows,) + wake.gamma.shape[2:], wake.gamma.dtype)
    return WakeState(jnp.concatenate([wake.nodes, new], axis=1),
                     jnp.concatenate([wake.gamma, zeros], axis=1))


def truncate_wake(wake: WakeState, rows: int) -> WakeState:
    """Keep the ``rows`` newest rings (used for a bounded wake length)."""
    return WakeState(wake.nodes[:, : rows + 1], wake.gamma[:, :rows])


def helical_wake_nodes(te_line_ref, psi0, omega, axial_speed, dt, num_rows, rotation_fn):
    """Node rows (num_rows+1, n+1, 3) of a prescribed helical wake of blade-frame trailing-edge
    line ``te_line_ref`` (n+1, 3) given at azimuth 0: row r was shed r dt ago, when the blade
    was at azimuth psi0 - omega r dt, and has since moved ``axial_speed * r dt`` along +x."""
    ages = jnp.arange(num_rows + 1) * dt
    rot = rotation_fn(psi0 - omega * ages)  # (R+1, 3, 3)
    pts = jnp.einsum("rij,nj->rni", rot, te_line_ref)
    return pts + (axial_speed * ages)[:, None, None] * jnp.array([1.0, 0.0, 0.0])


def flat_wake_nodes(te_line, speed, dt, num_rows):
    """Node rows (num_rows+1, n+1, 3) of a wake convected along +x at ``speed`` [m/s]."""
    ages = jnp.arange(num_rows + 1) * dt
    return te_line[None] + (speed * ages)[:, None, None] * jnp.array([1.0, 0.0, 0.0])


__all__ = [
    "WakeState",
    "grid_segment_strengths",
    "grid_segments",
    "grid_segments_by_row",
    "wake_prefix_length",
    "core_law",
    "shed_and_convect",
    "pad_wake",
    "truncate_wake",
    "helical_wake_nodes",
    "flat_wake_nodes",
    "LAMB_OSEEN",
]
