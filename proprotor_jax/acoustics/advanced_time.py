"""Observers and the advanced (reception) time of compact sources.

All positions are in the fluid-at-rest ("global") frame [m], times in seconds, speeds in m/s
(docs/theory.md §1 and §5). Instead of solving the retarded-time equation for each observer time, the
source-time formulation fixes the emission time ``tau`` of every source element and computes
in closed form the time ``t`` at which its signal reaches the observer:

- stationary observer at ``x``: ``t = tau + |x - y|/c0``;
- observer moving at constant velocity ``v`` (``x(t) = x0 + (t - t0) v``): with
  ``rvec = x(tau) - y``, ``r = |rvec|``, ``Mo = |v|/c0``, ``Mor = v.rvec/(r c0)``,
  ``t = tau + (r/c0) (Mor + sqrt(Mor^2 + 1 - Mo^2)) / (1 - Mo^2)``,
  the positive root of ``|x(t) - y| = c0 (t - tau)`` (for ``Mo < 1`` the only root).

Observers are frozen :class:`equinox.Module` pytrees, so a batch of them can be ``vmap``-ed.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp


def _norm(v):
    return jnp.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2 + v[..., 2] ** 2)


class StationaryObserver(eqx.Module):
    """An observer fixed in the fluid-at-rest frame.

    Fields:
        x: (3,) position [m], global frame.
    """

    x: jnp.ndarray

    def __init__(self, x):
        self.x = jnp.asarray(x, dtype=jnp.float64)

    def position(self, t):
        """Position at observer time ``t`` (any shape) -> ``t.shape + (3,)`` [m]."""
        t = jnp.asarray(t)
        return jnp.broadcast_to(self.x, t.shape + (3,))

    @property
    def velocity(self):
        return jnp.zeros(3)

    def advanced_time(self, tau, y, c0):
        """Reception time [s] of a signal emitted at ``tau`` [s] from ``y`` (..., 3) [m]."""
        return tau + _norm(self.x - y) / c0


class ConstantVelocityObserver(eqx.Module):
    """An observer moving at constant velocity: ``x(t) = x0 + (t - t0) v``.

    Fields:
        x0: (3,) position [m] at time ``t0``, global frame.
        v: (3,) velocity [m/s], global frame.
        t0: reference time [s].
    """

    x0: jnp.ndarray
    v: jnp.ndarray
    t0: jnp.ndarray

    def __init__(self, x0, v, t0=0.0):
        self.x0 = jnp.asarray(x0, dtype=jnp.float64)
        self.v = jnp.asarray(v, dtype=jnp.float64)
        self.t0 = jnp.asarray(t0, dtype=jnp.float64)

    def position(self, t):
        """Position at observer time ``t`` (any shape) -> ``t.shape + (3,)`` [m]."""
        t = jnp.asarray(t)
        return self.x0 + (t - self.t0)[..., None] * self.v

    @property
    def velocity(self):
        return self.v

    def advanced_time(self, tau, y, c0):
        """Reception time [s] of a signal emitted at ``tau`` [s] from ``y`` (..., 3) [m].

        Closed form (no root finding). For a supersonic observer (Mo > 1) the formula still
        returns the root that AcousticAnalogies.jl's nonlinear solve finds; the rotor entry
        points reject such observers before they get here.
        """
        rv = self.position(tau) - y
        r = _norm(rv)
        mo2 = jnp.sum(self.v * self.v) / c0**2
        mor = (self.v[0] * rv[..., 0] + self.v[1] * rv[..., 1] + self.v[2] * rv[..., 2]) / (r * c0)
        return tau + (r / c0) * (mor + jnp.sqrt(mor**2 + 1.0 - mo2)) / (1.0 - mo2)


def doppler_factor(v_source, v_observer, y, tau, observer, t, c0):
    """Doppler factor (1 - M_obs . rhat) / (1 - M_src . rhat).

    ``rhat`` points from the source at emission (``y`` at ``tau``) to the observer at reception
    time ``t``. Used for spectral (broadband) models; compact F1A does not need it, but it is a
    handy check of the advanced-time geometry. Shapes broadcast over leading axes.
    """
    rv = observer.position(t) - y
    rhat = rv / _norm(rv)[..., None]
    m_o = jnp.sum(v_observer * rhat, axis=-1) / c0
    m_s = jnp.sum(v_source * rhat, axis=-1) / c0
    del tau
    return (1.0 - m_o) / (1.0 - m_s)


__all__ = ["StationaryObserver", "ConstantVelocityObserver", "doppler_factor"]
