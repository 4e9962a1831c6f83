"""Noise maps: total (tonal + broadband) OASPL and dBA on observer surfaces.

Observer surfaces are plain arrays of positions ``(..., 3)`` [m] in the rotor frame at t = 0
(rotor axis x, free stream toward +x; see :mod:`proprotor_jax.acoustics.rotor`):

- :func:`hemisphere_observers`: a hemisphere of radius R around the hub on one side of the
  rotor plane (polar angle from the rotor axis, azimuth about it);
- :func:`ground_grid_observers`: a rectangular grid on a plane ``height`` below the hub (the
  ground under a rotor in flight; observers there are fixed in the air).

:func:`noise_map` evaluates a BEMT solution at all of them at once (the tonal model vmapped,
the broadband model mapped in batches) and returns levels shaped like the surface.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..validation import check_positive_finite
from .rotor_broadband import RotorBroadbandOptions
from .total_noise import bemt_total_noise


def hemisphere_observers(radius, num_polar=7, num_azimuthal=24, centre=(0.0, 0.0, 0.0), side=1):
    """Observers on a hemisphere around the hub.

    Args:
        radius: hemisphere radius [m] (> 0; keep it outside the blade tips).
        num_polar: polar angles from the rotor axis, evenly from 5 deg to 90 deg (the rotor
            plane); num_azimuthal: azimuths about the axis, evenly over [0, 2 pi) from +y
            toward +z.
        centre: (3,) hemisphere centre [m]; side: +1 (downstream half, +x: below a hovering
            rotor) or -1 (upstream half).
    Returns:
        (points (num_polar, num_azimuthal, 3) [m], polar (num_polar,) [rad],
        azimuth (num_azimuthal,) [rad]).
    """
    check_positive_finite(radius, "radius")
    if side not in (1, -1):
        raise ValueError(f"side must be +1 or -1, got {side!r}")
    polar = np.deg2rad(np.linspace(5.0, 90.0, int(num_polar)))
    azimuth = 2.0 * np.pi * np.arange(int(num_azimuthal)) / int(num_azimuthal)
    p, a = np.meshgrid(polar, azimuth, indexing="ij")
    pts = np.stack([side * np.cos(p), np.sin(p) * np.cos(a), np.sin(p) * np.sin(a)], axis=-1)
    return radius * pts + np.asarray(centre, dtype=np.float64), polar, azimuth


def ground_grid_observers(height, x_range, lateral_range, num_x=21, num_lateral=21, down_axis=2):
    """Observers on a ground plane ``height`` below the hub.

    Args:
        height: distance of the plane from the hub [m] (> 0).
        x_range: (min, max) along the flight axis x [m] (the rotor flies toward -x).
        lateral_range: (min, max) along the lateral axis [m] (y for down_axis = 2, z for 1).
        num_x, num_lateral: grid sizes.
        down_axis: 2 (ground at z = -height) or 1 (at y = -height).
    Returns:
        (points (num_lateral, num_x, 3) [m], x (num_x,), lateral (num_lateral,)).
    """
    check_positive_finite(height, "height")
    if down_axis not in (1, 2):
        raise ValueError(f"down_axis must be 1 or 2, got {down_axis!r}")
    x = np.linspace(*x_range, int(num_x))
    lat = np.linspace(*lateral_range, int(num_lateral))
    gx, gl = np.meshgrid(x, lat)
    down = np.full_like(gx, -float(height))
    cols = [gx, gl, down] if down_axis == 2 else [gx, down, gl]
    return np.stack(cols, axis=-1), x, lat


class NoiseMap(eqx.Module):
    """Levels on an observer surface (all fields shaped like the surface, ``S``).

    Fields: observers ``S + (3,)`` [m]; oaspl, oaspl_a_weighted (total, dB / dBA);
    oaspl_tonal, oaspl_broadband, dba_tonal, dba_broadband (the components).
    """

    observers: jnp.ndarray
    oaspl: jnp.ndarray
    oaspl_a_weighted: jnp.ndarray
    oaspl_tonal: jnp.ndarray
    oaspl_broadband: jnp.ndarray
    dba_tonal: jnp.ndarray
    dba_broadband: jnp.ndarray


def noise_map(
    rotor,
    bemt_solution,
    omega,
    v_inf,
    observers,
    air=None,
    *,
    observer_moves_with_rotor=True,
    broadband_options: RotorBroadbandOptions | None = None,
    **tonal_options,
) -> NoiseMap:
    """Total-noise map of a BEMT solution at observers ``(..., 3)``.

    Arguments as :func:`bemt_total_noise`; returns a :class:`NoiseMap` shaped like the
    observers' leading axes.
    """
    observers = jnp.asarray(observers, dtype=jnp.float64)
    if observers.ndim < 1 or observers.shape[-1] != 3:
        raise ValueError(f"observers must have shape (..., 3), got {observers.shape}")
    shape = observers.shape[:-1]
    flat = observers.reshape(-1, 3)
    tot = bemt_total_noise(
        rotor,
        bemt_solution,
        omega,
        v_inf,
        flat,
        air,
        observer_moves_with_rotor=observer_moves_with_rotor,
        broadband_options=broadband_options,
        **tonal_options,
    )
    comp = tot.components()
    def r(a):
        return a.reshape(shape)
    return NoiseMap(
        observers,
        r(comp["total"][0]),
        r(comp["total"][1]),
        r(comp["tonal"][0]),
        r(comp["broadband"][0]),
        r(comp["tonal"][1]),
        r(comp["broadband"][1]),
    )


__all__ = ["NoiseMap", "ground_grid_observers", "hemisphere_observers", "noise_map"]
