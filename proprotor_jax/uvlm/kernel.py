"""Regularized Biot-Savart kernel for straight vortex segments, evaluated in target blocks.

A segment from ``a`` to ``b`` with circulation ``gamma`` [m^2/s] induces at a point ``p``

    v = gamma / (4 pi) * (r1 x r2) / (|r1 x r2|^2 + rc^2 |r0|^2) * r0 . (r1/|r1| - r2/|r2|),

r1 = p - a, r2 = p - b, r0 = b - a (Katz & Plotkin eq. 2.72 with a smooth core). Since
|r1 x r2| = |r0| h, with h the distance of p from the segment's line, the denominator is
|r0|^2 (h^2 + rc^2): ``rc`` is a physical core radius [m] (a Scully-like core, no cut-off).
A point on the segment line (its own midpoint, a node of the segment) gets exactly zero from
that segment; the tiny floors below only keep 0/0 out of the arithmetic and the gradients.

Cost: all (target, segment) pairs. Two implementations of the same formula:

- native (default on CPU when it builds, :mod:`.native`): an XLA FFI kernel in C++ whose
  reverse pass is one fused sweep (about 0.5 forward sweeps, 1.5-1.9 for three stacked
  cotangents: experiments/benchmarks/biot_savart_kernel.py); inputs-only residuals; its sums
  run in an order fixed by the shapes, so results are bitwise the same from run to run and
  for any thread count (tests/test_reproducible.py);
- pure JAX (fallback, other platforms, ``backend="jax"``): broadcasting every pair at once is
  memory-bound on CPU (docs/theory.md §4), so targets are processed in blocks with
  ``lax.map``; reverse mode is a hand-written, equally blocked VJP (``jax.custom_vjp``) whose
  only residuals are the inputs. XLA's CPU code for it costs 8-15 forward passes (measured).

Both are checkpoints of the kernel: memory stays O(targets + segments) per call, no
(targets x segments) array is kept for the reverse pass. See experiments/benchmarks/uvlm.py.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from . import native as _native

FOUR_PI = 4.0 * np.pi
# Floors [m^2] and [m^4]: far below any geometric length of interest (1e-12 m, 1e-24 m^4),
# they only matter at exact coincidences (a node on its own segment, zero-length segments).
_LENGTH2_FLOOR = 1e-24
_DENOM_FLOOR = 1e-40

DEFAULT_BLOCK = 64


def _floors(dtype):
    """The two floors in ``dtype``: raised to 100 x its smallest normal number where that is
    larger (float32: 1.2e-36 m^4 instead of 1e-40, a subnormal that XLA flushes to zero, which
    made 0/0 of every exact coincidence, e.g. the empty wake slots the JAX kernel sums).
    float64 keeps 1e-24 and 1e-40, the native kernel's values."""
    tiny = 100.0 * float(jnp.finfo(dtype).tiny)
    return max(_LENGTH2_FLOOR, tiny), max(_DENOM_FLOOR, tiny)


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

    def rotated(self, rotation, orientation=1.0):
        """The image of the segments under the orthogonal (3, 3) matrix ``rotation`` (points
        map p -> R p). ``orientation`` is det R: +1 for a rotation; -1 for a reflection, which
        also flips the circulation (the velocity is a true vector, Biot-Savart's dl x r a
        pseudo-vector, so the mirror image of a vortex turns the other way)."""
        return Segments(self.a @ rotation.T, self.b @ rotation.T, self.gamma * orientation, self.core2)

    @property
    def size(self) -> int:
        return int(self.a.shape[0])


def _pair_geometry(px, py, pz, seg):
    """The per-pair vectors shared by :func:`_pairwise` and :func:`_pair_cotangents`:
    r1 = p - a, r2 = p - b, c = r1 x r2, r0 = b - a, |r0|^2 and the floored 1/|r1|, 1/|r2|
    (each component (T, M))."""
    ax, ay, az, bx, by, bz, _, _ = seg
    r1 = (px - ax, py - ay, pz - az)
    r2 = (px - bx, py - by, pz - bz)
    c = (r1[1] * r2[2] - r1[2] * r2[1], r1[2] * r2[0] - r1[0] * r2[2], r1[0] * r2[1] - r1[1] * r2[0])
    r0 = (bx - ax, by - ay, bz - az)
    r0sq = r0[0] * r0[0] + r0[1] * r0[1] + r0[2] * r0[2]
    length2_floor, _ = _floors(r1[0].dtype)
    inv1 = jax.lax.rsqrt(r1[0] * r1[0] + r1[1] * r1[1] + r1[2] * r1[2] + length2_floor)
    inv2 = jax.lax.rsqrt(r2[0] * r2[0] + r2[1] * r2[1] + r2[2] * r2[2] + length2_floor)
    return r1, r2, c, r0, r0sq, inv1, inv2


def _pairwise(px, py, pz, seg):
    """Summed induced velocity (T, 3) at targets given as columns px, py, pz (T, 1) from the
    segments given as rows (1, M) in ``seg`` = (ax, ay, az, bx, by, bz, gamma, core2).

    Written component-wise (structure of arrays): XLA on CPU vectorizes this 3-10x better
    than (T, M, 3) arrays with a minor axis of 3.
    """
    gamma, core2 = seg[6], seg[7]
    (r1x, r1y, r1z), (r2x, r2y, r2z), (cx, cy, cz), (r0x, r0y, r0z), r0sq, inv1, inv2 = \
        _pair_geometry(px, py, pz, seg)
    proj = (r0x * r1x + r0y * r1y + r0z * r1z) * inv1 - (r0x * r2x + r0y * r2y + r0z * r2z) * inv2
    denom_floor = _floors(cx.dtype)[1]
    coef = gamma * proj / (FOUR_PI * (cx * cx + cy * cy + cz * cz + core2 * r0sq + denom_floor))
    return jnp.stack([jnp.sum(coef * cx, 1), jnp.sum(coef * cy, 1), jnp.sum(coef * cz, 1)], -1)


def _pair_cotangents(px, py, pz, seg, wx, wy, wz):
    """Per-pair cotangent terms of :func:`_pairwise` (11 arrays of shape (T, M)): target
    x, y, z; segment start x, y, z; end x, y, z; gamma; core2."""
    gamma, core2 = seg[6], seg[7]
    (r1x, r1y, r1z), (r2x, r2y, r2z), (cx, cy, cz), (r0x, r0y, r0z), r0sq, inv1, inv2 = \
        _pair_geometry(px, py, pz, seg)
    d1 = r0x * r1x + r0y * r1y + r0z * r1z
    d2 = r0x * r2x + r0y * r2y + r0z * r2z
    proj = d1 * inv1 - d2 * inv2
    inv_den = 1.0 / (FOUR_PI * (cx * cx + cy * cy + cz * cz + core2 * r0sq + _floors(cx.dtype)[1]))
    coef = gamma * proj * inv_den
    big_w = wx * cx + wy * cy + wz * cz                      # dL/dcoef
    p_bar = big_w * gamma * inv_den                         # dL/dproj
    d_bar = -big_w * coef * inv_den * FOUR_PI               # dL/dD, D = |c|^2 + k r0^2
    # dL/dc = coef w + 2 dL/dD c
    ccx, ccy, ccz = coef * wx + 2.0 * d_bar * cx, coef * wy + 2.0 * d_bar * cy, coef * wz + 2.0 * d_bar * cz
    # dL/dr0 from proj and from D
    e1, e2 = p_bar * inv1, p_bar * inv2
    r0bx = e1 * r1x - e2 * r2x + 2.0 * d_bar * core2 * r0x
    r0by = e1 * r1y - e2 * r2y + 2.0 * d_bar * core2 * r0y
    r0bz = e1 * r1z - e2 * r2z + 2.0 * d_bar * core2 * r0z
    # dL/dr1 = e1 r0 - p_bar d1 inv1^3 r1 + r2 x cc ; dL/dr2 = -e2 r0 + p_bar d2 inv2^3 r2 + cc x r1
    f1 = p_bar * d1 * inv1 * inv1 * inv1
    f2 = p_bar * d2 * inv2 * inv2 * inv2
    r1bx = e1 * r0x - f1 * r1x + (r2y * ccz - r2z * ccy)
    r1by = e1 * r0y - f1 * r1y + (r2z * ccx - r2x * ccz)
    r1bz = e1 * r0z - f1 * r1z + (r2x * ccy - r2y * ccx)
    r2bx = -e2 * r0x + f2 * r2x + (ccy * r1z - ccz * r1y)
    r2by = -e2 * r0y + f2 * r2y + (ccz * r1x - ccx * r1z)
    r2bz = -e2 * r0z + f2 * r2z + (ccx * r1y - ccy * r1x)
    return (r1bx + r2bx, r1by + r2by, r1bz + r2bz,
            -r1bx - r0bx, -r1by - r0by, -r1bz - r0bz,
            -r2bx + r0bx, -r2by + r0by, -r2bz + r0bz,
            big_w * proj * inv_den, d_bar * r0sq)


def _pairwise_vjp(px, py, pz, seg, wx, wy, wz):
    """Reverse mode of :func:`_pairwise` for one target block, written out by hand in the same
    component-wise form. Cotangent (wx, wy, wz) (T, 1) of the block's velocities; returns the
    cotangents of the targets (T, 3) and of the 8 segment rows (each (1, M), summed over the
    block's targets).

    The 11 per-pair terms are materialized once behind an optimization barrier before the
    row and column sums (otherwise XLA re-fuses the whole expression into every reduction).
    Measured on the 2-core CPU this is still ~10-15x the forward pass (XLA's CPU code for the
    long cotangent expression vectorizes far worse than the forward's); the native kernel
    (:mod:`.native`, ``_biot_savart.cc``) does the same sums in one fused sweep.
    """
    t = jax.lax.optimization_barrier(jnp.stack(_pair_cotangents(px, py, pz, seg, wx, wy, wz)))
    g_p = jnp.sum(t[:3], axis=2).T
    cols = jnp.sum(t[3:], axis=1, keepdims=True)
    return g_p, tuple(cols[k] for k in range(8))


def _block_forward(blocks, seg):
    def one(p):
        return _pairwise(p[:, 0:1], p[:, 1:2], p[:, 2:3], seg)

    return jax.lax.map(one, blocks)


@jax.custom_vjp
def _blocked(blocks, seg):
    return _block_forward(blocks, seg)


def _blocked_fwd(blocks, seg):
    # residuals: the inputs only (memory O(targets + segments) per call, as a checkpoint)
    return _block_forward(blocks, seg), (blocks, seg)


def _blocked_bwd(res, ct):
    blocks, seg = res

    def body(acc, xs):
        p, w = xs
        g_p, g_seg = _pairwise_vjp(p[:, 0:1], p[:, 1:2], p[:, 2:3], seg, w[:, 0:1], w[:, 1:2], w[:, 2:3])
        return tuple(a + g for a, g in zip(acc, g_seg)), g_p

    acc0 = tuple(jnp.zeros_like(x) for x in seg)
    acc, g_blocks = jax.lax.scan(body, acc0, (blocks, ct))
    return g_blocks, acc


_blocked.defvjp(_blocked_fwd, _blocked_bwd)


def _segment_rows(segments: Segments):
    """(8, M) rows ax ay az bx by bz gamma core2 (the native kernel's layout)."""
    return jnp.concatenate([segments.a.T, segments.b.T, segments.gamma[None], segments.core2[None]])


def _native_call(target, points, rows, tranges, sranges, *cts):
    """The FFI call; a backward call with a stacked cotangent (K, n, 3) returns stacked
    cotangents (K, n, 3) and (K, 8, m)."""
    n = points.shape[0]
    if target == _native.FORWARD_TARGET:
        shapes = jax.ShapeDtypeStruct((n, 3), points.dtype)
    else:
        stack = cts[0].shape[:-2]  # () or (K,)
        shapes = (jax.ShapeDtypeStruct(stack + (n, 3), points.dtype),
                  jax.ShapeDtypeStruct(stack + rows.shape, rows.dtype))
    return jax.ffi.ffi_call(target, shapes, vmap_method="sequential")(
        points, rows, tranges, sranges, *cts, threads=np.int64(_native.num_threads()))


@jax.custom_vjp
def _native_kernel(points, rows, tranges, sranges):
    return _native_call(_native.FORWARD_TARGET, points, rows, tranges, sranges)


def _native_fwd(points, rows, tranges, sranges):
    return _native_call(_native.FORWARD_TARGET, points, rows, tranges, sranges), (points, rows, tranges, sranges)


@jax.custom_batching.custom_vmap
def _native_backward(points, rows, tranges, sranges, ct):
    return _native_call(_native.BACKWARD_TARGET, points, rows, tranges, sranges, ct)


@_native_backward.def_vmap
def _native_backward_vmap(axis_size, in_batched, points, rows, tranges, sranges, ct):
    """Batching rule of the reverse sweep. Several cotangents of one forward call (the
    problem's ``jax.vmap(vjp)`` over thrust, torque and OASPL) go to the kernel as one stack
    (K, n, 3): it shares the pair geometry between them. Anything else batched (other
    geometry per batch element) runs the calls one after the other."""
    *geometry_batched, ct_batched = in_batched
    if ct_batched and not any(geometry_batched):
        return _native_call(_native.BACKWARD_TARGET, points, rows, tranges, sranges, ct), (True, True)
    args = (points, rows, tranges, sranges, ct)
    stacked = tuple(a if b else jnp.broadcast_to(a, (axis_size,) + a.shape) for a, b in zip(args, in_batched))
    return jax.lax.map(lambda a: _native_backward(*a), stacked), (True, True)


def _native_bwd(res, ct):
    points, rows, tranges, sranges = res
    g_points, g_rows = _native_backward(points, rows, tranges, sranges, ct)
    return g_points, g_rows, None, None


_native_kernel.defvjp(_native_fwd, _native_bwd)


def _ranges(ranges, size):
    if ranges is None:
        return jnp.array([[0, size]], dtype=jnp.int64)
    ranges = jnp.asarray(ranges, dtype=jnp.int64)
    if ranges.ndim != 2 or ranges.shape[1] != 2:
        raise ValueError(f"ranges must have shape (k, 2) [start, length], got {ranges.shape}")
    return ranges


def resolve_backend(backend: str | None = None) -> str:
    """"native" or "jax": ``backend`` if given, else native when it is available and JAX's
    default backend is the CPU (decided at trace time)."""
    if backend is None:
        return "native" if jax.default_backend() == "cpu" and _native.available() else "jax"
    if backend not in ("native", "jax"):
        raise ValueError(f"backend must be 'native', 'jax' or None, got {backend!r}")
    if backend == "native" and not _native.available():
        raise ValueError(f"backend: the native kernel is not available ({_native.unavailable_reason()})")
    return backend


def induced_velocity(points, segments: Segments, block: int = DEFAULT_BLOCK, backend: str | None = None,
                     target_ranges=None, segment_ranges=None):
    """Velocity [m/s] induced at ``points`` (N, 3) by ``segments`` (summed over segments).

    ``backend``: "native" (C++ FFI kernel), "jax" (targets in blocks of ``block``,
    ``lax.map``), or None (native on CPU when available). Reverse mode keeps only the inputs
    as residuals in both (the kernel is checkpointed: no (targets x segments) array is stored).

    ``target_ranges``, ``segment_ranges``: optional int arrays (k, 2) of [start, length] rows
    (runtime values, static k) naming the targets and segments that take part: the output is 0
    at other targets. The segments left out must carry zero circulation and be inert (e.g. the
    not yet shed slots of a preallocated wake, whose values never reach any result): the
    native kernel skips them (their cotangents are 0), the JAX kernel sums them (exact zeros).
    """
    points = jnp.asarray(points)
    n = points.shape[0]
    if n == 0 or segments.size == 0:
        return jnp.zeros_like(points)
    tr, sr = _ranges(target_ranges, n), _ranges(segment_ranges, segments.size)
    if resolve_backend(backend) == "native":
        return _native_kernel(points.astype(jnp.float64), _segment_rows(segments).astype(jnp.float64), tr, sr)
    seg = tuple(segments.a[:, k][None] for k in range(3)) + tuple(
        segments.b[:, k][None] for k in range(3)) + (segments.gamma[None], segments.core2[None])
    num_blocks = -(-n // block)
    pad = num_blocks * block - n
    # Padded targets sit far away so they never produce 0/0 (their output is discarded).
    padded = jnp.concatenate([points, jnp.full((pad, 3), 1e6, points.dtype)]) if pad else points
    blocks = padded.reshape(num_blocks, block, 3)
    out = _blocked(blocks, seg).reshape(num_blocks * block, 3)[:n]
    if target_ranges is not None:
        idx = jnp.arange(n)[:, None]
        inside = jnp.any((idx >= tr[None, :, 0]) & (idx < tr[None, :, 0] + tr[None, :, 1]), axis=1)
        out = jnp.where(inside[:, None], out, 0.0)
    return out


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
    length2_floor, denom_floor = _floors(r1.dtype)
    n1 = jnp.sqrt(jnp.sum(r1 * r1, axis=-1) + length2_floor)
    n2 = jnp.sqrt(jnp.sum(r2 * r2, axis=-1) + length2_floor)
    proj = jnp.sum(r0[None] * (r1 / n1[..., None] - r2 / n2[..., None]), axis=-1)
    coef = proj / (FOUR_PI * (cross2 + core2[None] * r0sq[None] + denom_floor))
    return jnp.sum(coef[..., None] * cross, axis=2)


__all__ = ["DEFAULT_BLOCK", "Segments", "induced_velocity", "resolve_backend", "ring_influence"]
