"""Ambient air properties.

Everything is SI: density in kg/m^3, speed of sound in m/s, dynamic viscosity in Pa s.
"""

from __future__ import annotations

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


__all__ = ["Atmosphere", "isa_sea_level"]
