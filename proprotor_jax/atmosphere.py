"""Ambient air properties.

Everything is SI: density in kg/m^3, speed of sound in m/s, dynamic viscosity in Pa s.
"""

from __future__ import annotations

import math

import equinox as eqx

from .validation import check_positive_finite


class Atmosphere(eqx.Module):
    """Uniform ambient air.

    The defaults are ISA sea level as used by the reference study: density 1.225 kg/m^3,
    speed of sound 340.294 m/s, dynamic viscosity 1.7894e-5 Pa s.

    Fields are plain floats or JAX scalars, so an ``Atmosphere`` is a pytree that can be
    passed through ``jit`` and differentiated (e.g. with respect to density).
    """

    density: float = 1.225
    speed_of_sound: float = 340.294
    viscosity: float = 1.7894e-5

    def __check_init__(self):
        for name in ("density", "speed_of_sound", "viscosity"):
            check_positive_finite(getattr(self, name), name)

    @property
    def kinematic_viscosity(self):
        """nu = mu / rho [m^2/s]."""
        return self.viscosity / self.density

    def reynolds(self, speed, length):
        """Reynolds number rho V L / mu for a speed [m/s] and a length [m]."""
        return self.density * speed * length / self.viscosity

    def mach(self, speed):
        """Mach number V / c0."""
        return speed / self.speed_of_sound


def isa_sea_level() -> Atmosphere:
    """The study's ISA sea-level air."""
    return Atmosphere()


def isa_atmosphere(altitude) -> Atmosphere:
    """The International Standard Atmosphere's air at a geopotential ``altitude`` [m] in the
    troposphere, 0 <= altitude <= 11000 (ISO 2533 / U.S. Standard Atmosphere 1976):
    T = 288.15 K - 0.0065 K/m h, p = 101325 Pa (T / 288.15 K)^(g0 / (R L)), rho = p / (R T),
    c0 = sqrt(1.4 R T), mu from Sutherland's law (1.458e-6 T^1.5 / (T + 110.4) Pa s), with
    g0 = 9.80665 m/s^2, R = 287.05287 J/(kg K), L = 0.0065 K/m. At 0 m it is the study's air
    (1.225 kg/m^3, 340.294 m/s, 1.7894e-5 Pa s, to the digits given).

    Raises:
        ValueError: naming ``altitude`` when it is not a finite number in [0, 11000] m.
    """
    if isinstance(altitude, bool) or not isinstance(altitude, (int, float)) or not math.isfinite(altitude) \
            or not 0.0 <= altitude <= 11000.0:
        raise ValueError(f"altitude must be a number in [0, 11000] m (the ISA troposphere), got {altitude!r}")
    gas, lapse, g0 = 287.05287, 0.0065, 9.80665
    temperature = 288.15 - lapse * altitude
    pressure = 101325.0 * (temperature / 288.15) ** (g0 / (gas * lapse))
    return Atmosphere(density=pressure / (gas * temperature),
                      speed_of_sound=math.sqrt(1.4 * gas * temperature),
                      viscosity=1.458e-6 * temperature**1.5 / (temperature + 110.4))


__all__ = ["Atmosphere", "isa_atmosphere", "isa_sea_level"]
