"""Deterministic root finding for the BEMT residual, vectorized over stations.

1. Bracket: the four quadrant intervals of CCBlade.jl,
   Q1 = [eps, pi/2], Q2 = [-pi/2, -eps], Q3 = [pi/2, pi - eps], Q4 = [-pi + eps, -pi/2]
   (eps = 1e-6), in the order set by the signs of Vx and Vy (Vx > 0, Vy > 0: Q1, Q2, Q3, Q4;
   hover and parked use two intervals ordered by the sign of theta, as CCBlade.jl). Each
   interval is sampled on ``bracket_points`` equally spaced angles, searched from the end
   CCBlade.jl starts from (Q2, Q4 backwards from -pi/2; parked: Q1 backwards from pi/2); the
   first sign change in that order is the bracket. Slots are searched one after the other,
   each as one vectorized residual call over all stations, and only while some station still
   lacks a bracket (usually one slot).
2. Refine: one vectorized subdivision of every bracket (``subdivisions`` equal parts, the
   first sign change kept), then safeguarded Newton steps (at most ``iterations``, stopping when every station
   has converged to round-off) from the regula-falsi point of the bracket (``rtsafe``: a step leaving the bracket or converging too slowly is replaced by
   bisection; every new residual tightens the bracket). dR/dphi comes from forward-mode AD.
3. Differentiate: the station solve (phi* and the outputs at phi*) is a ``jax.custom_jvp``
   implementing the implicit function theorem, dphi* = -(dR/dphi)^-1 (dR/dx . dx), and
   d out = dout/dx . dx + dout/dphi dphi*; the iterations are never differentiated. The rule
   is linear in the tangents, so reverse mode (grad, jacrev) follows by JAX's transposition.

Steps 1-2 run natively when they can (:mod:`.native`, ``root_finder="auto"``): the same
bracket and subdivision, then Brent's method instead of Newton, in one XLA FFI call; the roots
agree with this module's to round-off and step 3 is unchanged.

A station without a sign change (no bracket) gets ``found = 0``; its phi is the sampled
angle with the smallest |R| (finite, flagged, never a silent zero).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from .residual import ZERO_SPEED, Config, StationInputs, evaluate

EPS = 1e-6
_QUADRANTS = np.array(
    [[EPS, np.pi / 2], [-np.pi / 2, -EPS], [np.pi / 2, np.pi - EPS], [-np.pi + EPS, -np.pi / 2]]
)
# quadrant search orders (indices into _QUADRANTS); -1 = unused slot
_ORDER_NORMAL = np.array([[0, 1, 2, 3], [1, 0, 3, 2], [2, 3, 0, 1], [3, 2, 1, 0]])
# hover's case index is taken on (Vy, theta): (+, +) -> Q1, Q2; (-, +) -> Q3, Q4; (+, -) -> Q2, Q1;
# (-, -) -> Q4, Q3 (CCBlade.jl's order for Vx = 0)
_ORDER_HOVER = np.array([[0, 1, -1, -1], [2, 3, -1, -1], [1, 0, -1, -1], [3, 2, -1, -1]])
_ORDER_PARKED = np.array([[0, 2, -1, -1], [1, 3, -1, -1], [2, 0, -1, -1], [3, 1, -1, -1]])


def _case_index(first_pos, second_pos, first_neg, second_neg):
    """CCBlade's if/elseif chain: (+,+) -> 0, (-,+) -> 1, (+,-) -> 2, else 3."""
    return jnp.where(first_pos & second_pos, 0,
                     jnp.where(first_neg & second_pos, 1,
                               jnp.where(first_pos & second_neg, 2, 3)))


def search_plan(inp: StationInputs):
    """Per-station quadrant order (n, 4) int, slot validity (n, 4) and backward flags (n, 4)."""
    vx, vy = inp.vx, inp.vy
    theta = inp.rotor.twist + inp.pitch
    hover = jnp.abs(vx) <= ZERO_SPEED
    parked = (jnp.abs(vy) <= ZERO_SPEED) & ~hover
    i_normal = _case_index(vx > 0, vy > 0, vx < 0, vy < 0)
    i_hover = _case_index(vy > 0, theta > 0, vy < 0, theta < 0)
    small = jnp.abs(theta) < np.pi / 2
    large = jnp.abs(theta) > np.pi / 2
    i_parked = _case_index(vx > 0, small, vx < 0, large)
    order = jnp.where(hover[:, None], jnp.asarray(_ORDER_HOVER)[i_hover],
                      jnp.where(parked[:, None], jnp.asarray(_ORDER_PARKED)[i_parked],
                                jnp.asarray(_ORDER_NORMAL)[i_normal]))
    valid = order >= 0
    order = jnp.maximum(order, 0)
    # normal and hover search Q2 and Q4 from -pi/2 outward; parked searches Q1 from pi/2 down
    backward = jnp.where(parked[:, None], order == 0, (order == 1) | (order == 3))
    return order, valid, backward


def bracket(inp: StationInputs, cfg: Config):
    """First sign change along the search plan.

    The quadrant slots are searched one at a time (a ``while_loop`` that stops as soon as every
    station has a bracket or has no slot left), so the usual case, a root in the first
    quadrant, costs one residual evaluation on (n, bracket_points) samples.

    Returns (found (n,) bool, xa, fa, xb, fb (n,) each, x_best (n,)): the bracket ends in search
    order with their residuals, and the sampled angle of least |R| (fallback without bracket).
    """
    order, valid, backward = search_plan(inp)
    quadrants = jnp.asarray(_QUADRANTS)
    n, p = order.shape[0], cfg.bracket_points
    t = jnp.linspace(0.0, 1.0, p)
    rows = jnp.arange(n)

    def search(state):
        slot, found, xa, fa, xb, fb, x_best, f_best = state
        q = quadrants[order[:, slot]]  # (n, 2)
        lo, hi = q[:, 0:1], q[:, 1:2]
        grid = jnp.where(backward[:, slot, None], hi - (hi - lo) * t, lo + (hi - lo) * t)
        f = evaluate(grid, inp, cfg)  # (n, p)
        usable = valid[:, slot]
        change = (f[:, :-1] * f[:, 1:] < 0) & usable[:, None]
        k = jnp.argmax(change, axis=1)
        new = jnp.any(change, axis=1) & ~found
        xa = jnp.where(new, grid[rows, k], xa)
        fa = jnp.where(new, f[rows, k], fa)
        xb = jnp.where(new, grid[rows, k + 1], xb)
        fb = jnp.where(new, f[rows, k + 1], fb)
        absf = jnp.where(usable[:, None], jnp.abs(f), jnp.inf)
        j = jnp.argmin(absf, axis=1)
        better = absf[rows, j] < f_best
        x_best = jnp.where(better, grid[rows, j], x_best)
        f_best = jnp.where(better, absf[rows, j], f_best)
        return slot + 1, found | new, xa, fa, xb, fb, x_best, f_best

    def unfinished(state):
        slot, found = state[0], state[1]
        remaining = jnp.any(valid[:, jnp.minimum(slot, 3)] & ~found)
        return (slot < 4) & remaining

    zeros = jnp.zeros(n)
    state = (0, jnp.zeros(n, dtype=bool), zeros, zeros, zeros, zeros, zeros, jnp.full(n, jnp.inf))
    _, found, xa, fa, xb, fb, x_best, _ = jax.lax.while_loop(unfinished, search, state)
    return found, xa, fa, xb, fb, x_best


def subdivide(xa, fa, xb, fb, inp: StationInputs, cfg: Config):
    """Narrow each bracket by sampling it on ``cfg.subdivisions + 1`` points (one vectorized
    residual call: on CPU a call costs about as much for 16 samples per station as for one)
    and keeping the first sign change from the xa end. Stations whose bracket shows no inner
    sign change (round-off, a discontinuous residual) keep their bracket."""
    m = cfg.subdivisions
    if m < 2:
        return xa, fa, xb, fb
    t = jnp.linspace(0.0, 1.0, m + 1)[1:-1]
    inner = xa[:, None] + (xb - xa)[:, None] * t  # (n, m - 1)
    f_inner = evaluate(inner, inp, cfg)
    x = jnp.concatenate([xa[:, None], inner, xb[:, None]], axis=1)
    f = jnp.concatenate([fa[:, None], f_inner, fb[:, None]], axis=1)
    change = f[:, :-1] * f[:, 1:] < 0
    ok = jnp.any(change, axis=1)
    k = jnp.argmax(change, axis=1)
    rows = jnp.arange(x.shape[0])
    pick = lambda a, j, fallback: jnp.where(ok, a[rows, j], fallback)  # noqa: E731
    return pick(x, k, xa), pick(f, k, fa), pick(x, k + 1, xb), pick(f, k + 1, fb)


def value_and_slope(phi, inp: StationInputs, cfg: Config):
    """Residual R(phi) (n,) and its diagonal derivative dR_i/dphi_i (n,) [1/rad] at ``phi`` (n,)
    [rad], one forward-mode pass (stations are independent, so the JVP with a unit tangent is
    the diagonal)."""
    return jax.jvp(lambda x: evaluate(x, inp, cfg), (phi,), (jnp.ones_like(phi),))


def refine(found, xa, fa, xb, fb, inp: StationInputs, cfg: Config):
    """Safeguarded Newton iterations in the bracket [xa, xb] (fa fb < 0); returns phi (n,).

    Newton-Raphson with bisection fallback (the ``rtsafe`` rule): a Newton step that would
    leave the current bracket, or that does not halve the step before last, is replaced by
    bisection, so the iteration cannot leave the bracket; each new residual tightens it.
    Stations stop when the Newton step (or the bracket) falls below 1e-15 (1 + |phi|); the
    loop ends when all stations have stopped or after ``cfg.iterations`` iterations.
    Stations without a bracket (``found`` False) do not iterate.
    """
    neg_a = fa < 0
    xl, xh = jnp.where(neg_a, xa, xb), jnp.where(neg_a, xb, xa)  # R(xl) < 0 < R(xh)
    den = fb - fa
    x = jnp.where(den != 0, xa - fa * (xb - xa) / jnp.where(den != 0, den, 1.0), 0.5 * (xa + xb))
    width = jnp.abs(xh - xl)

    def step(state):
        i, x, xl, xh, dx, dxold, done = state
        f, df = value_and_slope(x, inp, cfg)
        xl, xh = jnp.where(f < 0, x, xl), jnp.where(f < 0, xh, x)
        outside = ((x - xh) * df - f) * ((x - xl) * df - f) > 0
        slow = jnp.abs(2.0 * f) > jnp.abs(dxold * df)
        bisect = outside | slow | (df == 0)
        newton = f / jnp.where(df == 0, 1.0, df)
        dxold = dx
        dx = jnp.where(bisect, 0.5 * (xh - xl), newton)
        x_new = jnp.where(bisect, 0.5 * (xl + xh), x - newton)
        # freeze a converged station: further steps would only chase round-off (and the
        # "slow" test would then bisect back into a wide bracket)
        tiny = 1e-15 * (1.0 + jnp.abs(x))
        x_new = jnp.where(done | (f == 0), x, x_new)
        done = done | (f == 0) | (~bisect & (jnp.abs(newton) <= tiny)) | (jnp.abs(xh - xl) <= tiny)
        return i + 1, x_new, xl, xh, dx, dxold, done

    def keep_going(state):
        return (state[0] < cfg.iterations) & ~jnp.all(state[-1])

    state = (0, x, xl, xh, width, width, ~found)
    return jax.lax.while_loop(keep_going, step, state)[1]


def _solve_phi(cfg: Config, inp: StationInputs):
    if cfg.root_finder != "jax":
        from . import native

        if native.supports(inp):
            return native.solve_phi(cfg, inp)
        if cfg.root_finder == "native":
            raise ValueError("root_finder: 'native' needs one shared Polar with at most 64 Reynolds rows")
    found, xa, fa, xb, fb, x_best = bracket(inp, cfg)
    xa, fa, xb, fb = subdivide(xa, fa, xb, fb, inp, cfg)
    phi = refine(found, xa, fa, xb, fb, inp, cfg)
    return jnp.where(found, phi, x_best), found


@functools.partial(jax.custom_jvp, nondiff_argnums=(0,))
def solve_stations(cfg: Config, inp: StationInputs):
    """Root phi* (n,) [rad], bracket flag (n,) (1.0 found, 0.0 not), residual at phi* (n,) and
    the station outputs (dict of (n,) arrays, see :func:`residual.evaluate`)."""
    phi, found = _solve_phi(cfg, inp)
    res, out = evaluate(phi, inp, cfg, outputs=True)
    return phi, found.astype(phi.dtype), res, out


@solve_stations.defjvp
def _solve_stations_jvp(cfg, primals, tangents):
    (inp,), (dinp,) = primals, tangents
    phi, found = _solve_phi(cfg, inp)
    # one JVP along phi (dR/dphi and d outputs/dphi; independent of the tangents) and one along
    # the inputs (linear in dinp, transposed by JAX for reverse mode)
    (res, out), (slope, dout_dphi) = jax.jvp(
        lambda x: evaluate(x, inp, cfg, outputs=True), (phi,), (jnp.ones_like(phi),))
    _, (dres, dout_dinp) = jax.jvp(
        lambda p: evaluate(phi, p, cfg, outputs=True), (inp,), (dinp,))
    ok = found & (slope != 0)
    dphi = jnp.where(ok, -dres / jnp.where(ok, slope, 1.0), 0.0)
    dout = jax.tree_util.tree_map(lambda a, b: a + b * dphi, dout_dinp, dout_dphi)
    primal_out = (phi, found.astype(phi.dtype), res, out)
    return primal_out, (dphi, jnp.zeros_like(phi), dres + slope * dphi, dout)


__all__ = ["solve_stations", "bracket", "subdivide", "value_and_slope", "refine", "search_plan"]
