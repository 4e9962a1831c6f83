"""Section-coefficient and loss corrections used by the BEMT residual (CCBlade.jl v1.0 forms).

* Prandtl-Glauert compressibility: cl / sqrt(1 - M^2), cd unchanged.
* Skin-friction Reynolds correction: cd (Re0 / Re)^p (p = 0.5 laminar, 0.2 turbulent).
* Prandtl tip (and hub) loss factor F = (2/pi) arccos(exp(-f)),
  f_tip = (B/2)(R_tip/r - 1)/|sin phi|, f_hub = (B/2)(r/R_hub - 1)/|sin phi|.

All functions are elementwise, NaN-free in value and gradient for the arguments the solver
passes (guarded divisions use the double-``where`` pattern).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax.numpy as jnp

# Tip-loss model names accepted by the solver (after normalization in ``tip_loss_mode``).
TIP_HUB = "prandtl_tip_hub"
TIP_ONLY = "prandtl_tip"
NO_LOSS = "none"


def tip_loss_mode(tip_loss) -> str:
    """Normalize the user's ``tip_loss`` argument to one of the model names.

    True, "prandtl", "prandtl_tip_hub" -> Prandtl tip and hub loss (CCBlade's default);
    "prandtl_tip" -> tip loss only; False, None, "none" -> F = 1.
    """
    if tip_loss is True or tip_loss in ("prandtl", TIP_HUB):
        return TIP_HUB
    if tip_loss == TIP_ONLY:
        return TIP_ONLY
    if tip_loss is False or tip_loss is None or tip_loss == NO_LOSS:
        return NO_LOSS
    raise ValueError(
        "tip_loss must be True/'prandtl'/'prandtl_tip_hub', 'prandtl_tip', or False/None/'none', "
        f"got {tip_loss!r}"
    )


class SkinFriction(NamedTuple):
    """Reynolds-number correction cd -> cd (reference_reynolds / Re)^exponent (static config)."""

    reference_reynolds: float
    exponent: float


def laminar_skin_friction(reference_reynolds: float) -> SkinFriction:
    """Blasius laminar flat-plate scaling, exponent 0.5."""
    return SkinFriction(float(reference_reynolds), 0.5)


def turbulent_skin_friction(reference_reynolds: float) -> SkinFriction:
    """Turbulent flat-plate scaling, exponent 0.2 (CCBlade.jl's TurbulentSkinFriction)."""
    return SkinFriction(float(reference_reynolds), 0.2)


def check_reynolds_correction(correction) -> SkinFriction | None:
    """Validate the ``reynolds_correction`` argument (None or a :class:`SkinFriction`)."""
    if correction is None:
        return None
    if isinstance(correction, tuple) and len(correction) == 2:
        re0, p = float(correction[0]), float(correction[1])
        if not (re0 > 0 and math.isfinite(re0) and math.isfinite(p)):
            raise ValueError(f"reynolds_correction needs a finite reference Re > 0, got {correction!r}")
        return SkinFriction(re0, p)
    raise ValueError(
        "reynolds_correction must be None or a SkinFriction(reference_reynolds, exponent), "
        f"got {correction!r}"
    )


def skin_friction(cl, cd, reynolds, correction: SkinFriction):
    """(cl, cd (Re0/Re)^p); Re <= 0 (still air) leaves cd unchanged."""
    ok = reynolds > 0
    ratio = correction.reference_reynolds / jnp.where(ok, reynolds, 1.0)
    return cl, jnp.where(ok, cd * ratio**correction.exponent, cd)


def prandtl_glauert(cl, cd, mach):
    """(cl / sqrt(1 - M^2), cd). The caller guarantees M < 1 (checked before tracing)."""
    beta2 = jnp.maximum(1.0 - mach**2, 1e-12)
    return cl / jnp.sqrt(beta2), cd


def _prandtl(factor):
    # factor -> +inf (phi -> 0 or a far hub/tip) gives exp(-f) = 0 and F = 1 with a zero
    # derivative; factor -> 0 (station at the tip) is excluded by the Rotor's validation.
    return (2.0 / jnp.pi) * jnp.arccos(jnp.exp(-factor))


def loss_factor(mode: str, r, hub_radius, tip_radius, abs_sin_phi, num_blades: int):
    """Prandtl loss factor F (elementwise), for the ``mode`` from :func:`tip_loss_mode`."""
    if mode == NO_LOSS:
        return jnp.ones_like(abs_sin_phi)
    half_b = 0.5 * num_blades
    f = _prandtl(half_b * (tip_radius / r - 1.0) / abs_sin_phi)
    if mode == TIP_HUB:
        # hub_radius = 0 means no hub: F_hub = 1 (and no 1/0 in the gradient)
        has_hub = hub_radius > 0
        rh = jnp.where(has_hub, hub_radius, 1.0)
        f_hub = jnp.where(has_hub, _prandtl(half_b * (r / rh - 1.0) / abs_sin_phi), 1.0)
        f = f * f_hub
    return f


__all__ = [
    "SkinFriction",
    "laminar_skin_friction",
    "turbulent_skin_friction",
    "prandtl_glauert",
    "skin_friction",
    "loss_factor",
    "tip_loss_mode",
]
