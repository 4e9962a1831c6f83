"""Compact source elements and rotor kinematics (blade frame -> fluid-at-rest frame).

Rotor ("blade") frame, as docs/theory.md §1: x is the rotation axis; a blade element of
station radius r at rotation angle phi (right-handed about +x, phi = 0 along +y) sits at
``r e_r`` with ``e_r = (0, cos phi, sin phi)``, ``e_phi = (0, -sin phi, cos phi)``.
The rotor turns with rotation sense ``sense`` (+1: right-handed about +x, -1: about -x, the
problem's propeller) at rate ``omega > 0``: ``phi_k(tau) = sense (omega tau + psi_k)`` where
``psi_k`` is blade k's start azimuth, measured from +y in the sense of rotation.

Loads enter in blade components (axial along +x, radial along e_r, "motion" along the blade's
direction of motion ``e_m = sense e_phi``), per unit span, ON THE FLUID. From an aero model
giving loads on the blade (Np > 0 thrust, Tp > 0 opposing rotation) that is
``(axial, radial, motion) = (-Np * thrust_direction_x, 0, +Tp)`` (the fluid is pushed along the
blade's motion); see :func:`fluid_loads_from_blade_loads`.

Transformation to the global frame (fluid at rest): a constant orthogonal ``axis_map`` (3, 3)
whose columns are the rotor-frame unit vectors in global coordinates, then a translation at
constant hub velocity ``hub_velocity`` (global) from ``hub_position`` at tau = 0:
``y_g = M (r e_r) + hub_position + tau hub_velocity``. With ``w = sense omega``:
``y' = r w e_phi``, ``y'' = -r w^2 e_r``, ``y''' = -r w^3 e_phi`` (mapped by M; y' gains the
hub velocity), and the load derivative in the fluid frame carries the rotation term
``f' = M [fa' x + (fr' - w fphi) e_r + (fphi' + w fr) e_phi]`` (dropping ``w`` terms is the
classic error: a load steady in the blade frame still turns in the fluid frame).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..spline import akima_slopes, hermite_coefficients


class SourceElements(eqx.Module):
    """A batch of compact F1A source elements in the fluid-at-rest frame.

    Fields (leading shape ``S``, e.g. (num_src_times, num_blades, num_stations); the source
    time axis is the first one):
        tau: ``S`` emission times [s].
        y0, y1, y2, y3: ``S + (3,)`` position [m] and its 1st..3rd tau-derivatives.
        f0, f1: ``S + (3,)`` load per unit span ON THE FLUID [N/m] and its tau-derivative
            [N/(m s)], in the fluid-at-rest frame.
        dr: ``S`` element span [m].
        area: ``S`` cross-section area Lambda [m^2] (compact thickness source).
    """

    tau: jnp.ndarray
    y0: jnp.ndarray
    y1: jnp.ndarray
    y2: jnp.ndarray
    y3: jnp.ndarray
    f0: jnp.ndarray
    f1: jnp.ndarray
    dr: jnp.ndarray
    area: jnp.ndarray

    def reshape_sources(self, shape):
        """The same elements with the leading shape replaced by ``shape``."""
        vec = lambda a: a.reshape(tuple(shape) + (3,))  # noqa: E731
        sca = lambda a: a.reshape(tuple(shape))  # noqa: E731
        return SourceElements(sca(self.tau), vec(self.y0), vec(self.y1), vec(self.y2),
                              vec(self.y3), vec(self.f0), vec(self.f1), sca(self.dr),
                              sca(self.area))


def fluid_loads_from_blade_loads(Np, Tp, thrust_direction_x=-1.0):
    """(…, 3) loads on the fluid in (axial, radial, motion) components from on-blade loads.

    Args:
        Np: normal load per unit span on the blade [N/m], > 0 = thrust.
        Tp: tangential load per unit span on the blade [N/m], > 0 opposes rotation.
        thrust_direction_x: +1 if thrust points along the rotor-frame +x axis, -1 (the
            problem's frame: the rotor flies toward -x) if along -x.
    Returns:
        array ``Np.shape + (3,)``: axial = -Np * thrust_direction_x, radial = 0, motion = +Tp.
    """
    Np = jnp.asarray(Np)
    Tp = jnp.asarray(Tp)
    return jnp.stack([-thrust_direction_x * Np, jnp.zeros_like(Np), Tp], axis=-1)


def rotor_source_elements(radii, dr, area, loads, omega, tau, azimuths, *, sense=-1,
                          loads_dot=None, hub_velocity=(0.0, 0.0, 0.0),
                          hub_position=(0.0, 0.0, 0.0), axis_map=None):
    """Source elements of a steadily rotating, translating rotor.

    Args:
        radii, dr, area: (n,) station radius [m], element span [m], cross-section area [m^2].
        loads: on the fluid, (axial, radial, motion) blade-frame components [N/m], shape
            broadcastable to (nt, B, n, 3) (e.g. (n, 3) for steady identical blades).
        omega: rotation rate [rad/s] (> 0; the sense is ``sense``).
        tau: (nt,) source times [s].
        azimuths: (B,) start azimuths psi_k [rad] from +y, measured in the sense of rotation.
        sense: +1 right-handed rotation about rotor +x, -1 about -x (static).
        loads_dot: blade-frame tau-derivative of ``loads`` (same layout), default zero.
        hub_velocity, hub_position: (3,) global-frame hub velocity [m/s] and position at
            tau = 0 [m].
        axis_map: (3, 3) orthogonal, columns = rotor-frame axes in global coordinates
            (default identity: the rotor frame at t = 0 is the global frame).
    Returns:
        :class:`SourceElements` with leading shape (nt, B, n).
    """
    if sense not in (1, -1):
        raise ValueError(f"sense must be +1 or -1, got {sense!r}")
    radii = jnp.asarray(radii)
    dr = jnp.asarray(dr)
    area = jnp.asarray(area)
    tau = jnp.asarray(tau)
    azimuths = jnp.asarray(azimuths)
    nt, nb, n = tau.shape[0], azimuths.shape[0], radii.shape[0]
    shape = (nt, nb, n)
    w = sense * omega
    phi = sense * (omega * tau[:, None, None] + azimuths[None, :, None])  # (nt, B, 1)
    c, s = jnp.cos(phi), jnp.sin(phi)
    zero = jnp.zeros_like(c)
    one = jnp.ones_like(c)
    e_x = jnp.stack([one, zero, zero], axis=-1)
    e_r = jnp.stack([zero, c, s], axis=-1)  # (nt, B, 1, 3)
    e_p = jnp.stack([zero, -s, c], axis=-1)
    r = radii[None, None, :, None]
    y0 = r * e_r
    y1 = r * w * e_p
    y2 = -r * w**2 * e_r
    y3 = -r * w**3 * e_p

    loads = jnp.broadcast_to(jnp.asarray(loads), shape + (3,))
    ldot = jnp.zeros_like(loads) if loads_dot is None else jnp.broadcast_to(jnp.asarray(loads_dot), shape + (3,))
    fa, fr, fphi = loads[..., 0:1], loads[..., 1:2], sense * loads[..., 2:3]
    fa1, fr1, fphi1 = ldot[..., 0:1], ldot[..., 1:2], sense * ldot[..., 2:3]
    f0 = fa * e_x + fr * e_r + fphi * e_p
    f1 = fa1 * e_x + (fr1 - w * fphi) * e_r + (fphi1 + w * fr) * e_p

    vel = jnp.asarray(hub_velocity, dtype=y0.dtype)
    pos = jnp.asarray(hub_position, dtype=y0.dtype)
    if axis_map is not None:
        m = jnp.asarray(axis_map)
        rot = lambda a: jnp.einsum("ij,...j->...i", m, a)  # noqa: E731
        y0, y1, y2, y3, f0, f1 = (rot(a) for a in (y0, y1, y2, y3, f0, f1))
    y0 = y0 + pos + tau[:, None, None, None] * vel
    y1 = y1 + vel
    bc = lambda a: jnp.broadcast_to(a, shape + (3,))  # noqa: E731
    return SourceElements(
        tau=jnp.broadcast_to(tau[:, None, None], shape),
        y0=bc(y0), y1=bc(y1), y2=bc(y2), y3=bc(y3), f0=bc(f0), f1=bc(f1),
        dr=jnp.broadcast_to(dr, shape), area=jnp.broadcast_to(area, shape),
    )


# --- time-varying blade-frame loads --------------------------------------------------------

def fourier_weights(num_samples: int, phase):
    """Trigonometric-interpolation weights of N uniform periodic samples.

    Samples ``f_i`` at phases ``2 pi i / N`` (one period = 2 pi) define the unique band-limited
    interpolant (Nyquist term split symmetrically for even N). Returns ``(W, dW)`` of shape
    ``phase.shape + (N,)`` with ``f(phase) = W @ f`` and ``df/dphase = dW @ f``: exact for
    signals band-limited below N/2 per period, and the derivative is the exact spectral
    derivative of the interpolant (consistent with the values).
    """
    N = int(num_samples)
    phase = jnp.asarray(phase)
    x = phase[..., None] - 2.0 * jnp.pi * jnp.arange(N) / N  # (..., N)
    kmax = (N - 1) // 2
    k = jnp.arange(1, kmax + 1)
    kx = x[..., None] * k
    W = 1.0 + 2.0 * jnp.sum(jnp.cos(kx), axis=-1)
    dW = -2.0 * jnp.sum(k * jnp.sin(kx), axis=-1)
    if N % 2 == 0:
        W = W + jnp.cos(0.5 * N * x)
        dW = dW - 0.5 * N * jnp.sin(0.5 * N * x)
    return W / N, dW / N


def periodic_akima(num_samples: int, values, phase):
    """Akima interpolation of N uniform periodic samples (period 2 pi) and its derivative.

    The periodic extension (3 samples padded at each end) makes the end slopes periodic.
    Args:
        values: (N, ...) samples at phases 2 pi i / N.
        phase: query phases (any shape; reduced modulo 2 pi).
    Returns:
        (f, df/dphase) of shape ``phase.shape + values.shape[1:]``.
    """
    N = int(num_samples)
    values = jnp.asarray(values)
    pad = 3
    idx = np.arange(-pad, N + pad + 1)
    knots = 2.0 * np.pi * idx / N
    ext = values[idx % N]
    coeff = hermite_coefficients(jnp.asarray(knots), ext, akima_slopes(jnp.asarray(knots), ext))
    ph = jnp.mod(jnp.asarray(phase), 2.0 * jnp.pi)
    seg = jnp.clip(jnp.searchsorted(jnp.asarray(knots), ph, side="right") - 1, 0, len(knots) - 2)
    sloc = ph - jnp.asarray(knots)[seg]
    cc = jnp.moveaxis(coeff[seg], ph.ndim, 0)
    sloc = sloc.reshape(sloc.shape + (1,) * (cc.ndim - 1 - ph.ndim))
    f = cc[0] + sloc * (cc[1] + sloc * (cc[2] + sloc * cc[3]))
    df = cc[1] + sloc * (2.0 * cc[2] + 3.0 * sloc * cc[3])
    return f, df


def finite_difference_derivative(values, times):
    """Second-order finite-difference time derivative of (possibly non-periodic) samples.

    Differences in the computational index (interior central, one-sided three-point ends),
    applied to both ``values`` and ``times`` so non-uniform steps are handled:
    ``df/dt = (df/di) / (dt/di)``. ``values`` has time on axis 0, ``times`` is (nt,).
    """
    values = jnp.asarray(values)
    times = jnp.asarray(times)

    def d_index(a):
        interior = 0.5 * (a[2:] - a[:-2])
        first = 0.5 * (-3.0 * a[0] + 4.0 * a[1] - a[2])
        last = 0.5 * (3.0 * a[-1] - 4.0 * a[-2] + a[-3])
        return jnp.concatenate([first[None], interior, last[None]], axis=0)

    dt = d_index(times).reshape((-1,) + (1,) * (values.ndim - 1))
    return d_index(values) / dt


__all__ = [
    "SourceElements",
    "fluid_loads_from_blade_loads",
    "rotor_source_elements",
    "fourier_weights",
    "periodic_akima",
    "finite_difference_derivative",
]
