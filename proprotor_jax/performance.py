"""Rotor performance measures shared by every model (BEMT, vortex lattice, lifting line, the
design problem)."""

from __future__ import annotations

import jax.numpy as jnp


def propulsive_efficiency(thrust, torque, omega, v_inf):
    """Propulsive efficiency eta = T V / (Q Omega) [-] (docs/theory.md §2).

    Args:
        thrust: T [N], > 0 toward -x (the rotor frame's flight direction).
        torque: Q [N m], > 0 when the shaft supplies it.
        omega: rotation speed Omega [rad/s].
        v_inf: flight speed V [m/s].

    Arrays broadcast. Defined as 0 where T <= 0 or the shaft power Q Omega <= 0 (no propulsion,
    or a windmilling rotor); the inner ``where`` keeps the gradient of the unused branch finite,
    so the function is differentiable everywhere except on the switching set.
    """
    power = torque * omega
    ok = (thrust > 0) & (power > 0)
    return jnp.where(ok, thrust * v_inf / jnp.where(ok, power, 1.0), 0.0)


__all__ = ["propulsive_efficiency"]
