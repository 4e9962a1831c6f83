"""Strip corrections applied to the lattice's inviscid loads (each switchable).

The lattice gives, per spanwise strip, the inviscid force F_inv [N] (Kutta-Joukowski on the
bound segments plus the unsteady rho dGamma/dt A n term) and the strip circulation Gamma [m^2/s]
(the circulation of the strip's trailing-edge ring = total bound circulation of the section).
The reference study (VSPAERO) relied on three corrections; here they are, in this order:

1. Prandtl-Glauert (``prandtl_glauert``): F_inv /= sqrt(1 - M^2), with M the *uninduced* local
   Mach number of the strip, |V x_hat - v_body| / c0 taken normal to the span (the
   rotor-appropriate choice: VSPAERO scales the kernel with the
   free-stream Mach, which leaves a rotor's tip almost uncorrected). Only the strip forces
   are scaled; the circulation and wake are left incompressible.
2. Stall limiter (``stall``): with the section lift coefficient cl = 2 Gamma / (W c) / beta
   (W the effective local speed, beta = sqrt(1 - M^2) when PG is on) and cl_max(Re) from the
   polar, the inviscid strip force is multiplied by s(|cl| / cl_max), s = 1 below 0.95 and
   falling to 0 at 2 with the quintic smootherstep (C2, no if/else). This is a force limiter:
   the wake keeps the full circulation (VSPAERO's limiter reduces the shed circulation; doing
   that here would break vortex-line continuity at the trailing edge).
3. Span-local viscous loading (``viscous``): section drag cd(alpha_eff, Re) from the polar
   with Re = rho W0 c / mu on the uninduced speed W0 (as the BEMT) and alpha_eff = cl_inc /
   (2 pi) (thin-airfoil inversion of the lattice's own incompressible cl, consistent with the
   inviscid lattice; exact for the slope of a flat lattice), applied as
   D' = 1/2 rho W^2 c cd along the local relative-flow direction (the effective velocity
   normal to the span: kinematic + wake-induced).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp


class Corrections(eqx.Module):
    """Switches for the strip corrections (all static)."""

    prandtl_glauert: bool = eqx.field(static=True, default=True)
    viscous: bool = eqx.field(static=True, default=True)
    stall: bool = eqx.field(static=True, default=True)
    stall_onset: float = eqx.field(static=True, default=0.95)
    stall_end: float = eqx.field(static=True, default=2.0)

    def __check_init__(self):
        if not 0.0 < self.stall_onset < self.stall_end:
            raise ValueError(
                f"stall_onset ({self.stall_onset}) must satisfy 0 < stall_onset < stall_end ({self.stall_end})"
            )

    @classmethod
    def none(cls) -> "Corrections":
        """The plain inviscid, incompressible lattice (for validation against potential flow)."""
        return cls(prandtl_glauert=False, viscous=False, stall=False)


def smootherstep_down(x, x0, x1):
    """1 for x <= x0, 0 for x >= x1, quintic (C2) in between."""
    u = jnp.clip((x - x0) / (x1 - x0), 0.0, 1.0)
    return 1.0 - u * u * u * (u * (6.0 * u - 15.0) + 10.0)


def _normal_to(v, axis):
    return v - jnp.sum(v * axis, axis=-1, keepdims=True) * axis


def apply_strip_corrections(corrections: Corrections, f_inviscid, gamma_strip, v_kinematic,
                            v_effective, span_dir, chord, width, air, coefficients, max_lift,
                            alpha_zero_lift=0.0):
    """Corrected strip forces (..., n, 3) [N] and diagnostics.

    Args:
        f_inviscid: (..., n, 3) inviscid strip force [N] (on the surface).
        gamma_strip: (..., n) strip circulation [m^2/s] (positive = lift on the normal side).
        v_kinematic: (..., n, 3) uninduced velocity of the air relative to the strip [m/s].
        v_effective: (..., n, 3) kinematic + wake-induced velocity at the strip [m/s].
        span_dir: (..., n, 3) unit spanwise direction of each strip.
        chord, width: (n,) strip chord and spanwise width [m].
        air: :class:`proprotor_jax.Atmosphere`.
        coefficients: (alpha, re) -> (cl, cd), arrays shaped like ``gamma_strip``.
        max_lift: re -> cl_max, shaped like ``gamma_strip``.

    Returns (force, info) with info = dict(cl, cd, alpha (the effective angle of attack
    cl_inc / (2 pi) + alpha_zero_lift [rad]), mach, stall_factor, inviscid_scale (the factor
    that multiplies the inviscid force: PG and stall), viscous_force (..., n, 3) [N], the
    drag part of ``force``) per strip, so that a caller can correct moments consistently:
    M = inviscid_scale * M_inviscid + (p x viscous_force).

    ``alpha_zero_lift`` (n,) [rad]: zero-lift angle of the lattice's own camber line (thin
    airfoil theory), added to the thin-airfoil inversion so that a cambered section looks up
    its polar at its geometric angle of attack (0 for flat sections).
    """
    w0_vec = _normal_to(v_kinematic, span_dir)
    w0 = jnp.linalg.norm(w0_vec, axis=-1)
    weff_vec = _normal_to(v_effective, span_dir)
    weff = jnp.linalg.norm(weff_vec, axis=-1)
    mach = w0 / air.speed_of_sound
    cl_inc = 2.0 * gamma_strip / (weff * chord)
    beta = jnp.sqrt(jnp.maximum(1.0 - mach * mach, 1e-4)) if corrections.prandtl_glauert else 1.0
    scale = 1.0 / beta if corrections.prandtl_glauert else jnp.ones_like(cl_inc)
    cl = cl_inc / beta
    reynolds = air.density * w0 * chord / air.viscosity
    stall_factor = jnp.ones_like(cl)
    if corrections.stall:
        ratio = jnp.sqrt(cl * cl + 1e-12) / max_lift(reynolds)
        stall_factor = smootherstep_down(ratio, corrections.stall_onset, corrections.stall_end)
        scale = scale * stall_factor
    cd = jnp.zeros_like(cl)
    alpha_eff = cl_inc / (2.0 * jnp.pi) + alpha_zero_lift
    viscous_force = jnp.zeros_like(f_inviscid)
    if corrections.viscous:
        _, cd = coefficients(alpha_eff, reynolds)
        drag = 0.5 * air.density * weff * chord * cd * width  # |D| / W
        viscous_force = drag[..., None] * weff_vec
    force = f_inviscid * scale[..., None] + viscous_force
    return force, dict(cl=cl, cd=cd, alpha=alpha_eff, mach=mach, stall_factor=stall_factor,
                       inviscid_scale=scale, viscous_force=viscous_force)


__all__ = ["Corrections", "apply_strip_corrections", "smootherstep_down"]
