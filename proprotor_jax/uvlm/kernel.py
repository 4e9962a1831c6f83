"""Regularized Biot-Savart kernel for straight vortex segments, evaluated in target blocks.

A segment from ``a`` to ``b`` with circulation ``gamma`` [m^2/s] induces at a point ``p``

    v = gamma / (4 pi) * (r1 x r2) / (|r1 x r2|^2 + rc^2 |r0|^2) * r0 . (r1/|r1| - r2/|r2|),

r1 = p - a, r2 = p - b, r0 = b - a (Katz & Plotkin eq. 2.72 with a smooth core). Since
|r1 x r2| = |r0| h, with h the distance of p from the segment's line, the denominator is
|r0|^2 (h^2 + rc^2): ``rc`` is a physical core radius [m] (a Scully-like core, no cut-off).
A point on the segment line (its own midpoint, a node of the segment) gets exactly zero from
that segment; the tiny floors below only keep 0/0 out of the arithmetic and the gradients.

Cost: all (target, segment) pairs. Broadcasting every pair at once is memory-bound on CPU
(docs/physics.md §4), so targets are processed in blocks with ``lax.map``; each block is
``jax.checkpoint``-ed so that reverse mode stores only the block's inputs and recomputes the
(block, segments) intermediates during the backward pass: memory stays O(block x segments).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

FOUR_PI = 4.0 * np.pi
# Floors [m^2] and [m^4]: far below any geometric length of interest (1e-12 m, 1e-24 m^4),
# they only matter at exact coincidences (a node on its own segment, zero-length segments).
_LENGTH2_FLOOR = 1e-24
_DENOM_FLOOR = 1e-40

DEFAULT_BLOCK = 64


class Segments(NamedTuple):
    """Straight vortex segments (a pytree; all arrays share the leading size M).

    a, b: (M, 3) start and end points [m]; gamma: (M,) circulation [m^2/s] (positive from a
    to b by the right-hand rule); core2: (M,) squared core radius [m^2], > 0.
    """

    a: jnp.ndarray
    b: jnp.ndarray
    gamma: jnp.ndarray
    core2: jnp.ndarray

    @staticmethod
    def concatenate(parts):
        parts = [p for p in parts if p is not None and p.a.shape[0] > 0]
        return Segments(
            jnp.concatenate([p.a for p in parts]),
            jnp.concatenate([p.b for p in parts]),
            jnp.concatenate([p.gamma for p in parts]),
            jnp.concatenate([p.core2 for p in parts]),
        )

    def rotated(self, rotation):
        """Segments rotated by the (3, 3) matrix ``rotation`` (points map p -> R p)."""
        return Segments(self.a @ rotation.T, self.b @ rotation.T, self.gamma, self.core2)

    @property
    def size(self) -> int:
        return int(self.a.shape[0])


def _pairwise(px, py, pz, seg):
    """Summed induced velocity (T, 3) at targets given as columns px, py, pz (T, 1) from the
    segments given as rows (1, M) in ``seg`` = (ax, ay, az, bx, by, bz, gamma, core2).

    Written component-wise (structure of arrays): XLA on CPU vectorizes this 3-10x better
    than (T, M, 3) arrays with a minor axis of 3.
    """
    ax, ay, az, bx, by, bz, gamma, core2 = seg
    r1x, r1y, r1z = px - ax, py - ay, pz - az
    r2x, r2y, r2z = px - bx, py - by, pz - bz
    cx = r1y * r2z - r1z * r2y
    cy = r1z * r2x - r1x * r2z
    cz = r1x * r2y - r1y * r2x
    r0x, r0y, r0z = bx - ax, by - ay, bz - az
    r0sq = r0x * r0x + r0y * r0y + r0z * r0z
    inv1 = jax.lax.rsqrt(r1x * r1x + r1y * r1y + r1z * r1z + _LENGTH2_FLOOR)
    inv2 = jax.lax.rsqrt(r2x * r2x + r2y * r2y + r2z * r2z + _LENGTH2_FLOOR)
    proj = (r0x * r1x + r0y * r1y + r0z * r1z) * inv1 - (r0x * r2x + r0y * r2y + r0z * r2z) * inv2
    coef = gamma * proj / (FOUR_PI * (cx * cx + cy * cy + cz * cz + core2 * r0sq + _DENOM_FLOOR))
    return jnp.stack([jnp.sum(coef * cx, 1), jnp.sum(coef * cy, 1), jnp.sum(coef * cz, 1)], -1)


def induced_velocity(points, segments: Segments, block: int = DEFAULT_BLOCK):
    """Velocity [m/s] induced at ``points`` (N, 3) by ``segments`` (summed over segments).

    Blocks of ``block`` targets are mapped sequentially (``lax.map``) and checkpointed.
    """
    points = jnp.asarray(points)
    n = points.shape[0]
    if n == 0 or segments.size == 0:
        return jnp.zeros_like(points)
    seg = tuple(segments.a[:, k][None] for k in range(3)) + tuple(
        segments.b[:, k][None] for k in range(3)) + (segments.gamma[None], segments.core2[None])

    def one(p):
        return _pairwise(p[:, 0:1], p[:, 1:2], p[:, 2:3], seg)

    if n <= block:
        return one(points)
    num_blocks = -(-n // block)
    pad = num_blocks * block - n
    # Padded targets sit far away so they never produce 0/0 (their output is discarded).
    padded = jnp.concatenate([points, jnp.full((pad, 3), 1e6, points.dtype)]) if pad else points
    blocks = padded.reshape(num_blocks, block, 3)
    out = jax.lax.map(jax.checkpoint(one), blocks).reshape(num_blocks * block, 3)
    return out[:n]


def ring_influence(points, corners, core2):
    """Velocity per unit ring circulation: (N, R, 3) at ``points`` (N, 3) from rings.

    corners: (R, 4, 3) ring corners in circulation order (a -> b -> c -> d -> a);
    core2: (R,) or (R, 4) squared core radius of the ring's segments [m^2].
    Used for the (small) influence-coefficient matrices; no blocking.
    """
    a = corners
    b = jnp.roll(corners, -1, axis=1)
    core2 = jnp.broadcast_to(jnp.asarray(core2)[..., None] if jnp.ndim(core2) == 1 else core2,
                             corners.shape[:2])
    r1 = points[:, None, None, :] - a[None]
    r2 = points[:, None, None, :] - b[None]
    r0 = b - a
    cross = jnp.cross(r1, r2)
    cross2 = jnp.sum(cross * cross, axis=-1)
    r0sq = jnp.sum(r0 * r0, axis=-1)
    n1 = jnp.sqrt(jnp.sum(r1 * r1, axis=-1) + _LENGTH2_FLOOR)
    n2 = jnp.sqrt(jnp.sum(r2 * r2, axis=-1) + _LENGTH2_FLOOR)
    proj = jnp.sum(r0[None] * (r1 / n1[..., None] - r2 / n2[..., None]), axis=-1)
    coef = proj / (FOUR_PI * (cross2 + core2[None] * r0sq[None] + _DENOM_FLOOR))
    return jnp.sum(coef[..., None] * cross, axis=2)


__all__ = ["Segments", "induced_velocity", "ring_influence", "DEFAULT_BLOCK"]
