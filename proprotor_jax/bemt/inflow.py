"""Uninduced inflow at the blade stations (CCBlade.jl's simple_op and windturbine_op).

Both return (vx, vy), each (n,) [m/s], in the BEMT's blade frame: vx along the rotor axis
(toward the rotor for a propeller, downwind for a turbine), vy in the plane of rotation.
Feed them to :func:`proprotor_jax.bemt.solve_inflow`.
"""

from __future__ import annotations

import jax.numpy as jnp

from ..geometry import Rotor


def simple_inflow(rotor: Rotor, v_inf, omega):
    """Uniform axial inflow: vx = V cos(precone), vy = Omega r cos(precone)."""
    cc = jnp.cos(rotor.precone)
    vx = jnp.asarray(v_inf, dtype=jnp.float64) * cc * jnp.ones_like(rotor.radii)
    vy = jnp.asarray(omega, dtype=jnp.float64) * rotor.radii * cc
    return vx, vy


def windturbine_inflow(rotor: Rotor, v_hub, omega, *, yaw=0.0, tilt=0.0, azimuth=0.0,
                       hub_height=1.0, shear_exponent=0.0):
    """Wind-turbine inflow with power-law shear, precone, yaw, tilt and azimuth.

    Follows CCBlade.jl's ``windturbine_op`` (no presweep): the station at blade length r sits at
    x_az = -r sin(precone), z_az = r cos(precone) in the azimuthal frame; its height above the
    hub is z_az cos(azimuth) cos(tilt) - x_az sin(tilt); the wind speed there is
    V = v_hub (1 + height / hub_height)^shear_exponent, and

        vx = V ((cos yaw sin tilt cos az + sin yaw sin az) sin(precone)
                + cos yaw cos tilt cos(precone)),
        vy = V (cos yaw sin tilt sin az - sin yaw cos az) + Omega z_az.

    Args: v_hub [m/s], omega [rad/s], angles [rad], hub_height [m]; scalars (vmap for sweeps).
    """
    r = rotor.radii
    sy, cy = jnp.sin(yaw), jnp.cos(yaw)
    st, ct = jnp.sin(tilt), jnp.cos(tilt)
    sa, ca = jnp.sin(azimuth), jnp.cos(azimuth)
    sc, cc = jnp.sin(rotor.precone), jnp.cos(rotor.precone)
    x_az = -r * sc
    z_az = r * cc
    height = z_az * ca * ct - x_az * st
    speed = v_hub * (1.0 + height / hub_height) ** shear_exponent
    vx = speed * ((cy * st * ca + sy * sa) * sc + cy * ct * cc)
    vy = speed * (cy * st * sa - sy * ca) + omega * z_az
    return vx, vy


__all__ = ["simple_inflow", "windturbine_inflow"]
