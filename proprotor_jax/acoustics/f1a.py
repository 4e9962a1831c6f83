"""Compact Farassat 1A kernels (Lopes' compact form), docs/theory.md §5.

For each source element (emission time tau, position y and its tau-derivatives, load on the
fluid f and f', span dr, area Lambda) and its reception time t, the observer is frozen at
``x = x_obs(t)``. Everything is in the fluid-at-rest frame, SI units:

- ``rvec = x - y``, ``r = |rvec|``, ``rhat = rvec/r``; tau-derivatives ``rvec' = -y'`` etc.
- ``Mr = y'.rhat/c0`` and its total derivatives (including the turning of ``rhat``).
- ``G = 1/(r(1 - Mr))``; thickness ``p_T = rho0 Lambda dr/(4 pi) [D^2 G'' + D D' G']``,
  loading ``p_L = dr/(4 pi c0) [f'.(D G rhat) + f.(D (G' rhat + G rhat') + c0 G rhat / r)]``
  with ``D = 1/(1 - Mr)``.

Only subsonic sources are valid (``Mr < 1``; there is no absolute value in D). The kernel
returns Mr so callers can flag ``Mr >= 1`` (a ValueError on concrete input, ``eqx.error_if``
under jit) instead of producing garbage.
"""

from __future__ import annotations

import jax.numpy as jnp


def _dot(a, b):
    # explicit components: XLA fuses these, a reduction over a length-3 axis it does not
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def f1a_kernel(y0, y1, y2, y3, f0, f1, dr, area, x, rho0, c0):
    """Thickness and loading acoustic pressure of compact elements at frozen observer points.

    Args:
        y0..y3: (..., 3) source position [m] and tau-derivatives.
        f0, f1: (..., 3) load per unit span on the fluid [N/m] and its tau-derivative.
        dr, area: (...) element span [m] and cross-section area [m^2].
        x: (..., 3) observer position at the reception time [m].
        rho0, c0: ambient density [kg/m^3] and speed of sound [m/s].
    Returns:
        (p_thickness [Pa], p_loading [Pa], Mr) each of shape (...).
    """
    rv = x - y0
    r = jnp.sqrt(_dot(rv, rv))
    rhat = rv / r[..., None]
    rv1, rv2 = -y1, -y2
    r1 = _dot(rhat, rv1)
    r2 = (_dot(rv1, rv1) + _dot(rv, rv2) - r1 * r1) / r
    rhat1 = rv1 / r[..., None] - (r1 / r**2)[..., None] * rv
    rhat2 = (rv2 / r[..., None] - (2.0 * r1 / r**2)[..., None] * rv1
             - (r2 / r**2)[..., None] * rv + (2.0 * r1**2 / r**3)[..., None] * rv)
    mr = _dot(y1, rhat) / c0
    mr1 = (_dot(y2, rhat) + _dot(y1, rhat1)) / c0
    mr2 = (_dot(y3, rhat) + 2.0 * _dot(y2, rhat1) + _dot(y1, rhat2)) / c0

    a = 1.0 / r
    d = 1.0 / (1.0 - mr)
    g = a * d
    a1 = -r1 * a * a
    d1 = mr1 * d * d
    q = -r1 * a + mr1 * d  # G'/G
    g1 = q * g
    g2 = (-a1 * r1 - a * r2 + d1 * mr1 + d * mr2) * g + q * g1

    p_t = rho0 * area * dr / (4.0 * jnp.pi) * (d * d * g2 + d * d1 * g1)
    d1a = (d * g)[..., None] * rhat
    e1a = d[..., None] * (g1[..., None] * rhat + g[..., None] * rhat1) + (c0 * g * a)[..., None] * rhat
    p_l = (_dot(f1, d1a) + _dot(f0, e1a)) * dr / (4.0 * jnp.pi * c0)
    return p_t, p_l, mr


def f1a(sources, observer, rho0, c0):
    """Reception times and compact-F1A pressures of every element of ``sources``.

    Args:
        sources: :class:`~proprotor_jax.acoustics.sources.SourceElements` (leading shape S).
        observer: a StationaryObserver or ConstantVelocityObserver (global frame).
        rho0, c0: ambient density [kg/m^3], speed of sound [m/s].
    Returns:
        (t_obs, p_thickness, p_loading, Mr), each of shape S: reception time [s], pressures [Pa].
    """
    t = observer.advanced_time(sources.tau, sources.y0, c0)
    x = observer.position(t)
    p_t, p_l, mr = f1a_kernel(sources.y0, sources.y1, sources.y2, sources.y3, sources.f0,
                              sources.f1, sources.dr, sources.area, x, rho0, c0)
    return t, p_t, p_l, mr


def f1_thickness_and_loading_integrands(y0, y1, f0, dr, area, x, rho0, c0):
    """Compact Formulation 1 integrands (for verification only).

    Returns ``(g_T, g_L1, g_L2)`` with ``p_T = d2/dt2 g_T``, ``p_L = d/dt g_L1 + g_L2``:
    ``g_T = rho0 Lambda dr / (4 pi r (1 - Mr))``, ``g_L1 = f.rhat dr/(4 pi c0 r (1 - Mr))``,
    ``g_L2 = f.rhat dr/(4 pi r^2 (1 - Mr))``, all at the retarded time.
    """
    rv = x - y0
    r = jnp.sqrt(_dot(rv, rv))
    rhat = rv / r[..., None]
    mr = _dot(y1, rhat) / c0
    fr = _dot(f0, rhat)
    g_t = rho0 * area * dr / (4.0 * jnp.pi * r * (1.0 - mr))
    g_l1 = fr * dr / (4.0 * jnp.pi * c0 * r * (1.0 - mr))
    g_l2 = fr * dr / (4.0 * jnp.pi * r**2 * (1.0 - mr))
    return g_t, g_l1, g_l2


__all__ = ["f1a_kernel", "f1a", "f1_thickness_and_loading_integrands"]
