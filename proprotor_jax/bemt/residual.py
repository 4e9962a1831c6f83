"""The BEMT residual R(phi) of one blade station and the station outputs at a root.

Formulation: CCBlade.jl v1.0 (Ning 2014, "A simple solution method for the blade element
momentum equations with guaranteed convergence", plus the v1.0 changes), written in the
propeller convention of docs/theory.md §2. Per station, with Vx (axial, toward the rotor) and
Vy (in plane) the uninduced inflow components [m/s]:

    sigma' = B c / (2 pi r),  alpha = theta - phi,
    Re, M from W0 = sqrt(Vx^2 + Vy^2) (independent of the inductions),
    cn = cl cos phi - cd sin phi,  ct = cl sin phi + cd cos phi,
    k = sigma' cn / (4 F sin^2 phi),  k' = sigma' ct / (4 F sin phi cos phi),
    (phi < 0: k -> -k)  a = k / (1 - k) for k >= -2/3, else Buhl's fit with F = 1,
    (Vx < 0: k' -> -k')  a' = k' / (1 + k'),
    R = sin phi / (1 + a) - (Vx / Vy) cos phi / (1 - a').

Hover (|Vx| <= 1e-6) uses R = sign(phi) - k with the swirl a' = k' / (1 + k') kept in the
outputs (CCBlade.jl drops it; the Vx -> 0+ limit keeps it), parked (|Vy| <= 1e-6)
R = sign(Vx) + k'.
Singular states (|k - 1| or |k' + 1| <= 1e-6) return R = 1, as CCBlade does.

Turbine convention (``turbine=True``): the airfoil is looked up mirrored (cl = -cl(-alpha)) and
the signed outputs (Np, Tp, a, a', u, v, alpha, cl, cn, ct) are flipped on output, exactly as
CCBlade.jl v1.0; the residual itself is the propeller one.

Every branch is a double ``jnp.where`` so the unused side cannot put NaN into gradients.
Arrays: station quantities have shape (n,); ``phi`` has shape (n,) or (n, m) (m trial angles
per station, used by the bracket search).
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax.numpy as jnp

from ..atmosphere import Atmosphere
from ..geometry import Rotor
from . import corrections

ZERO_SPEED = 1e-6  # |Vx| or |Vy| at or below this is "zero" (CCBlade's isapprox atol)
SINGULAR = 1e-6  # |k - 1|, |k' + 1| at or below this: singular state, residual 1


class Config(NamedTuple):
    """Static (hashable) model options; see :func:`proprotor_jax.bemt.solve`. (The Mach
    correction is a value in :class:`StationInputs`.)"""

    turbine: bool = False
    tip: str = corrections.TIP_HUB
    reynolds: corrections.SkinFriction | None = None
    bracket_points: int = 10
    iterations: int = 100
    subdivisions: int = 16
    root_finder: str = "auto"  # "auto", "native" or "jax" (see bemt.solve)


class StationInputs(eqx.Module):
    """Everything the residual depends on (the differentiable inputs).

    rotor: the :class:`~proprotor_jax.Rotor` (radii, chord, twist, hub/tip radius, polar).
    vx, vy: (n,) uninduced inflow components at the stations [m/s] (propeller convention:
        vx toward the rotor along the axis, vy the in-plane speed Omega r cos(precone)).
    pitch: collective pitch added to the twist [rad] (scalar).
    air: :class:`~proprotor_jax.Atmosphere`.
    mach_factor: 1.0 applies Prandtl-Glauert, 0.0 does not (a value, not static config, so
        that both settings share one compiled solver).
    """

    rotor: Rotor
    vx: jnp.ndarray
    vy: jnp.ndarray
    pitch: jnp.ndarray
    air: Atmosphere
    mach_factor: jnp.ndarray


def _safe(ok, x, fill=1.0):
    return jnp.where(ok, x, fill)


def _sqrt0(x):
    """sqrt with a finite (zero) gradient at x <= 0 and value 0 there."""
    pos = x > 0
    return jnp.where(pos, jnp.sqrt(_safe(pos, x)), 0.0)


def uninduced_speed(inp: StationInputs):
    """(n,) W0 = sqrt(Vx^2 + Vy^2) [m/s]."""
    return _sqrt0(inp.vx**2 + inp.vy**2)


class _Section(NamedTuple):
    """Blade-element quantities of :func:`evaluate` at the trial angles (shapes of ``phi``)."""

    phi: jnp.ndarray
    sphi: jnp.ndarray
    cphi: jnp.ndarray
    alpha: jnp.ndarray
    sigma: jnp.ndarray
    chord: jnp.ndarray
    vx: jnp.ndarray
    vy: jnp.ndarray
    cl: jnp.ndarray
    cd: jnp.ndarray
    cn: jnp.ndarray
    ct: jnp.ndarray
    F: jnp.ndarray
    k: jnp.ndarray
    kp: jnp.ndarray


def _section(phi, inp: StationInputs, cfg: Config) -> _Section:
    """Angles, section coefficients, loss factor and load factors k, k' at the trial angles
    ``phi`` ((n,) or (n, m)); station quantities are broadcast against the trailing axes."""
    rotor = inp.rotor
    extra = phi.ndim - 1

    def ex(x):
        x = jnp.asarray(x)
        return x.reshape(x.shape + (1,) * extra) if x.ndim else x

    r, chord = ex(rotor.radii), ex(rotor.chord)
    theta = ex(rotor.twist + inp.pitch)
    vx, vy = ex(inp.vx), ex(inp.vy)
    air = inp.air
    num_blades = rotor.num_blades

    sigma = num_blades * chord / (2.0 * jnp.pi * r)
    sphi, cphi = jnp.sin(phi), jnp.cos(phi)
    alpha = theta - phi

    # Re and Mach from the uninduced speed: independent of phi, one value per station
    w0 = uninduced_speed(inp)
    reynolds = air.density * w0 * rotor.chord / air.viscosity
    mach = w0 / air.speed_of_sound
    # (n, 1) against (n, m) angles: the polar finds the Reynolds interval once per station
    re_b = ex(reynolds)
    if cfg.turbine:
        cl, cd = rotor.section_coefficients(-alpha, re_b)
        cl = -cl
    else:
        cl, cd = rotor.section_coefficients(alpha, re_b)
    if cfg.reynolds is not None:
        cl, cd = corrections.skin_friction(cl, cd, re_b, cfg.reynolds)
    # mach_factor 0 gives sqrt(1 - 0) = 1 exactly: cl unchanged
    cl, cd = corrections.prandtl_glauert(cl, cd, ex(mach * inp.mach_factor))

    cn = cl * cphi - cd * sphi
    ct = cl * sphi + cd * cphi
    F = corrections.loss_factor(cfg.tip, r, rotor.hub_radius, rotor.tip_radius, jnp.abs(sphi),
                                num_blades)

    k = cn * sigma / (4.0 * F * sphi * sphi)
    kp = ct * sigma / (4.0 * F * sphi * cphi)
    return _Section(phi, sphi, cphi, alpha, sigma, chord, vx, vy, cl, cd, cn, ct, F, k, kp)


def _normal_inductions(sec: _Section, normal):
    """Normal operation (momentum / Buhl empirical region): the inductions a, a' and the
    residual, with the singular states (|k - 1|, |k' + 1| <= SINGULAR) set to residual 1."""
    kk = jnp.where(sec.phi < 0, -sec.k, sec.k)
    sing_k = jnp.abs(kk - 1.0) <= SINGULAR
    momentum = kk >= -2.0 / 3.0
    a_mom = kk / _safe(~sing_k, 1.0 - kk)
    # Buhl's empirical fit with F = 1 (continuous with the momentum branch at k = -2/3); the loss
    # factor enters through k (loads), as in CCBlade.jl v1.0
    g1 = 2.0 * kk + 1.0 / 9.0
    g2 = _safe(~momentum, -2.0 * kk - 1.0 / 3.0)
    g3 = _safe(~momentum, -2.0 * kk - 7.0 / 9.0)
    a_emp = (g1 + jnp.sqrt(g2)) / g3
    a_n = jnp.where(momentum, a_mom, a_emp)
    kpp = jnp.where(sec.vx < 0, -sec.kp, sec.kp)
    sing_kp = jnp.abs(kpp + 1.0) <= SINGULAR
    ap_n = kpp / _safe(~sing_kp, 1.0 + kpp)
    vy_safe = _safe(normal, sec.vy)
    res_n = (sec.sphi / _safe(~sing_k, 1.0 + a_n)
             - (sec.vx / vy_safe) * sec.cphi / _safe(~sing_kp, 1.0 - ap_n))
    res_n = jnp.where(sing_k | sing_kp, 1.0, res_n)
    return a_n, ap_n, res_n


def _hover_swirl(sec: _Section):
    """The swirl factor a' = k' / (1 + k') of a hovering station (|Vx| <= ZERO_SPEED), 0 at the
    singular state |k' + 1| <= SINGULAR.

    CCBlade.jl's hover branch drops the swirl (v = 0); its Vx -> 0+ limit keeps it, and the
    axial balance R = sign(phi) - k, which fixes phi, holds with or without it (W = u / sin phi).
    Keeping a' makes the hover loads the limit of the climbing ones: W = Vy (1 - a') / cos phi.
    """
    sing = jnp.abs(sec.kp + 1.0) <= SINGULAR
    return jnp.where(sing, 0.0, sec.kp / _safe(~sing, 1.0 + sec.kp))


def _station_outputs(sec: _Section, air: Atmosphere, a_n, ap_n, hover, parked, turbine: bool):
    """The station outputs of :func:`evaluate` (a dict; see there) at a root."""
    phi, sphi, cphi, vx, vy = sec.phi, sec.sphi, sec.cphi, sec.vx, sec.vy
    cn, ct, F, sigma = sec.cn, sec.ct, sec.F, sec.sigma
    normal = ~(hover | parked)
    zero = jnp.zeros_like(phi)
    ap_h = _hover_swirl(sec)
    a = jnp.where(normal, a_n, zero)
    ap = jnp.where(normal, ap_n, jnp.where(hover, ap_h, zero))
    # hover: u = sign(phi) sigma' cn / (4 F sin phi cos phi) Vy (1 - a') (= tan phi Vy (1 - a')
    # at the root, where sign(phi) k = 1), the Vx -> 0+ limit of a Vx with the swirl kept;
    # parked: v = sigma' ct / (4 F sin^2 phi) |Vx| (= k ct/cn |Vx|), written without 0/0
    u_h = jnp.sign(phi) * cn * sigma / (4.0 * F * sphi * cphi) * vy * (1.0 - ap_h)
    v_p = ct * sigma / (4.0 * F * sphi * sphi) * jnp.abs(vx)
    u = jnp.where(hover, u_h, jnp.where(parked, zero, a_n * vx))
    v = jnp.where(hover, ap_h * vy, jnp.where(parked, v_p, ap_n * vy))
    w2 = (vx + u) ** 2 + (vy - v) ** 2
    W = _sqrt0(w2)
    q = 0.5 * air.density * w2
    Np = cn * q * sec.chord
    Tp = ct * q * sec.chord

    # Effective loss factor G for the induced velocities: 4 a (1 + a) F = 4 aG (1 + aG), written
    # as G = 2 F (1 + a) / (1 + sqrt(1 + 4 a (1 + a) F)) (no 0/0 at a = 0)
    disc = 1.0 + 4.0 * a * (1.0 + a) * F
    G_n = 2.0 * F * (1.0 + a) / (1.0 + _sqrt0(disc))
    G = jnp.where(hover, jnp.sqrt(F), jnp.where(parked, F, G_n))
    u = u * G
    v = v * G

    out = dict(Np=Np, Tp=Tp, a=a, ap=ap, u=u, v=v, phi=phi, alpha=sec.alpha, W=W, cl=sec.cl,
               cd=sec.cd, cn=cn, ct=ct, F=F, G=G)
    if turbine:
        for name in ("Np", "Tp", "a", "ap", "u", "v", "alpha", "cl", "cn", "ct"):
            out[name] = -out[name]
    return out


def evaluate(phi, inp: StationInputs, cfg: Config, outputs: bool = False):
    """Residual R(phi) (shape of ``phi``) and, with ``outputs=True``, the station outputs.

    Outputs (propeller convention unless cfg.turbine, then CCBlade's turbine convention):
    Np, Tp [N/m per blade], a, ap, u, v [m/s] (times the effective loss factor G), phi, alpha
    [rad], W [m/s], cl, cd, cn, ct, F, G.
    """
    sec = _section(phi, inp, cfg)
    hover = jnp.abs(sec.vx) <= ZERO_SPEED
    parked = (jnp.abs(sec.vy) <= ZERO_SPEED) & ~hover
    normal = ~(hover | parked)
    a_n, ap_n, res_n = _normal_inductions(sec, normal)
    # hover and parked rotor
    res_h = jnp.sign(phi) - sec.k
    res_p = jnp.sign(sec.vx) + sec.kp
    res = jnp.where(hover, res_h, jnp.where(parked, res_p, res_n))
    if not outputs:
        return res
    return res, _station_outputs(sec, inp.air, a_n, ap_n, hover, parked, cfg.turbine)


__all__ = ["Config", "StationInputs", "evaluate", "uninduced_speed", "ZERO_SPEED"]
