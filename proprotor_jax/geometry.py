"""Blade geometry: the design parameterization (PCHIP control points) and the rotor at stations.

Frames and conventions (docs/theory.md §1-2): radii are measured from the rotation axis [m];
twist theta is measured from the plane of rotation to the chord line [rad], positive nose
toward the oncoming axial flow (a propeller's usual pitch). Chord is in metres.

Station placement used by :func:`rotor_from_design`: ``num_stations`` midpoints of equal
segments between hub and tip, r_i = R_hub + (i + 1/2)(R_tip - R_hub)/n. They lie strictly
inside (R_hub, R_tip) as the Prandtl loss factor needs, the segment interfaces (first = R_hub,
last = R_tip) are exactly the compact-acoustics element boundaries, and the spacing is uniform
so the curvature constraints use the plain three-point formula.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .airfoil import Polar, naca0012, station_coefficients, station_max_lift
from .spline import pchip
from .validation import as_concrete_array, check_count, is_concrete

# The reference study's propeller (docs/studies.md), a documented example: a study's rotor is
# described by its config ([rotor], proprotor_jax.settings.RotorConfig). These numbers are the
# defaults of RotorConfig (the rotor of CaseSettings() and of a config without [rotor]) and of
# the public helpers that build the study's propeller without a config (baseline_design,
# rotor_from_design's defaults, Design without cp_radii).
TIP_RADIUS = 0.3048  # m (24 in diameter)
HUB_RADIUS = 0.06096  # m (0.2 R_tip)
BASELINE_CHORD = 0.0381  # m (1.5 in)
GEOMETRIC_PITCH = 0.4064  # m (16 in)
NUM_BLADES = 3
BASELINE_RPM = 7000.0
NACA0012_AREA_PER_CHORD2 = 0.08217849
CONTROL_POINT_FRACTIONS = (0.2, 0.36, 0.52, 0.68, 0.84, 1.0)  # r / R_tip


def rpm_to_omega(rpm):
    """rev/min -> rad/s."""
    return rpm * (2.0 * np.pi / 60.0)


def omega_to_rpm(omega):
    """rad/s -> rev/min."""
    return omega * (60.0 / (2.0 * np.pi))


class Design(eqx.Module):
    """The 13 physical design variables.

    Fields:
        omega: rotation rate [rad/s], scalar.
        chord_cp: (n_cp,) chord control points [m] at ``cp_radii``.
        twist_cp: (n_cp,) twist control points [rad] at ``cp_radii``.
        cp_radii: (n_cp,) control-point radii [m], strictly increasing, hub to tip.
    """

    omega: jnp.ndarray
    chord_cp: jnp.ndarray
    twist_cp: jnp.ndarray
    cp_radii: jnp.ndarray

    def __init__(self, omega, chord_cp, twist_cp, cp_radii=None):
        self.omega = jnp.asarray(omega, dtype=jnp.float64)
        self.chord_cp = jnp.asarray(chord_cp, dtype=jnp.float64)
        self.twist_cp = jnp.asarray(twist_cp, dtype=jnp.float64)
        if cp_radii is None:
            cp_radii = TIP_RADIUS * np.asarray(CONTROL_POINT_FRACTIONS[: self.chord_cp.shape[0]])
            if self.chord_cp.shape[0] != len(CONTROL_POINT_FRACTIONS):
                cp_radii = np.linspace(HUB_RADIUS, TIP_RADIUS, self.chord_cp.shape[0])
        self.cp_radii = jnp.asarray(cp_radii, dtype=jnp.float64)

    def __check_init__(self):
        if self.chord_cp.ndim != 1 or self.chord_cp.shape[0] < 2:
            raise ValueError(f"chord_cp must be 1-D with >= 2 entries, got shape {self.chord_cp.shape}")
        if self.twist_cp.shape != self.chord_cp.shape:
            raise ValueError(
                f"twist_cp must have the shape of chord_cp {self.chord_cp.shape}, got {self.twist_cp.shape}"
            )
        if self.cp_radii.shape != self.chord_cp.shape:
            raise ValueError(f"cp_radii must have shape {self.chord_cp.shape}, got {self.cp_radii.shape}")
        if is_concrete((self.omega, self.chord_cp, self.twist_cp, self.cp_radii)):
            for name in ("omega", "chord_cp", "twist_cp", "cp_radii"):
                if not np.all(np.isfinite(np.asarray(getattr(self, name)))):
                    raise ValueError(f"{name} must be finite (no NaN or inf)")
            if not float(self.omega) > 0:
                raise ValueError(f"omega must be > 0 rad/s, got {float(self.omega)}")
            if not np.all(np.asarray(self.chord_cp) > 0):
                raise ValueError(f"chord_cp must be > 0, got {np.asarray(self.chord_cp)}")
            if not np.all(np.diff(np.asarray(self.cp_radii)) > 0):
                raise ValueError("cp_radii must be strictly increasing")

    @property
    def rpm(self):
        return omega_to_rpm(self.omega)


def baseline_twist(radii):
    """The study's baseline twist theta(r) = atan(P / (2 pi r)) [rad] for pitch P = 16 in."""
    return jnp.arctan(GEOMETRIC_PITCH / (2.0 * jnp.pi * jnp.asarray(radii)))


def baseline_design() -> Design:
    """The study's initial propeller: 7000 rpm, 1.5 in chord, 16 in pitch, 6 + 6 control points."""
    cp_radii = TIP_RADIUS * np.asarray(CONTROL_POINT_FRACTIONS)
    return Design(
        omega=rpm_to_omega(BASELINE_RPM),
        chord_cp=np.full(cp_radii.shape, BASELINE_CHORD),
        # NumPy, not baseline_twist's jnp: the baseline is data, also when built under a trace
        twist_cp=np.arctan(GEOMETRIC_PITCH / (2.0 * np.pi * cp_radii)),
        cp_radii=cp_radii,
    )


class Rotor(eqx.Module):
    """A rotor described at discrete blade stations.

    Fields:
        radii: (n,) station radii [m], strictly increasing, strictly inside (hub, tip).
        chord: (n,) chord [m] > 0.
        twist: (n,) twist [rad] from the plane of rotation.
        hub_radius, tip_radius: [m], 0 <= hub < tip.
        num_blades: B >= 1 (static).
        polar: one :class:`Polar` for every station, or a tuple with one per station.
        precone: blade precone angle [rad] (0 for the study's propeller).

    Validation runs at construction on concrete inputs (ValueError naming the argument);
    under ``jit`` the arrays are tracers and were validated where they were built.
    """

    radii: jnp.ndarray
    chord: jnp.ndarray
    twist: jnp.ndarray
    hub_radius: jnp.ndarray
    tip_radius: jnp.ndarray
    polar: Polar | tuple
    precone: jnp.ndarray
    num_blades: int = eqx.field(static=True)

    def __init__(self, radii, chord, twist, hub_radius, tip_radius, num_blades, polar=None, precone=0.0):
        self.num_blades = check_count(num_blades, "num_blades")
        self.radii = jnp.asarray(radii, dtype=jnp.float64)
        self.chord = jnp.asarray(chord, dtype=jnp.float64)
        self.twist = jnp.asarray(twist, dtype=jnp.float64)
        self.hub_radius = jnp.asarray(hub_radius, dtype=jnp.float64)
        self.tip_radius = jnp.asarray(tip_radius, dtype=jnp.float64)
        self.precone = jnp.asarray(precone, dtype=jnp.float64)
        if polar is None:
            polar = naca0012()
        if isinstance(polar, (list, tuple)):
            polar = tuple(polar)
            if len(polar) != self.radii.shape[0]:
                raise ValueError(
                    f"polar: a sequence needs one Polar per station ({self.radii.shape[0]}), got {len(polar)}"
                )
            if not all(isinstance(p, Polar) for p in polar):
                raise ValueError("polar: every entry must be a proprotor_jax.Polar")
        elif not isinstance(polar, Polar):
            raise ValueError(f"polar must be a proprotor_jax.Polar or a sequence of them, got {type(polar)}")
        self.polar = polar
        self._validate()

    def _validate(self):
        if self.radii.ndim != 1 or self.radii.shape[0] < 2:
            raise ValueError(f"radii must be 1-D with >= 2 stations, got shape {self.radii.shape}")
        n = self.radii.shape[0]
        for name in ("chord", "twist"):
            if getattr(self, name).shape != (n,):
                raise ValueError(f"{name} must have shape ({n},) like radii, got {getattr(self, name).shape}")
        values = {k: as_concrete_array(getattr(self, k), k)
                  for k in ("radii", "chord", "twist", "hub_radius", "tip_radius", "precone")}
        for k, v in values.items():
            if v is not None and not np.all(np.isfinite(v)):
                raise ValueError(f"{k} must be finite (no NaN or inf), got {v}")
        r, c = values["radii"], values["chord"]
        rh, rt = values["hub_radius"], values["tip_radius"]
        if c is not None and not np.all(c > 0):
            raise ValueError(f"chord must be > 0 at every station, got {c}")
        if rh is not None and rt is not None:
            if rh < 0:
                raise ValueError(f"hub_radius must be >= 0, got {rh}")
            if not rh < rt:
                raise ValueError(f"hub_radius ({rh}) must be < tip_radius ({rt})")
        if r is not None:
            if not np.all(np.diff(r) > 0):
                raise ValueError("radii must be strictly increasing")
            if rh is not None and rt is not None and not (r[0] > rh and r[-1] < rt):
                raise ValueError(
                    f"radii must lie strictly inside (hub_radius, tip_radius) = ({rh}, {rt}); "
                    f"got {r[0]} .. {r[-1]}"
                )

    @property
    def num_stations(self) -> int:
        return int(self.radii.shape[0])

    @property
    def diameter(self):
        return 2.0 * self.tip_radius

    def segment_edges(self):
        """(n + 1,) element interfaces [m]: R_hub, midpoints between stations, R_tip."""
        mid = 0.5 * (self.radii[1:] + self.radii[:-1])
        return jnp.concatenate([self.hub_radius[None], mid, self.tip_radius[None]])

    def segment_lengths(self):
        """(n,) spanwise length [m] of the element around each station."""
        return jnp.diff(self.segment_edges())

    def section_coefficients(self, alpha, reynolds):
        """(cl, cd) at each station: ``alpha`` [rad] and ``reynolds`` of shape (n, ...).

        With one polar per station each station uses its own table
        (:func:`proprotor_jax.airfoil.station_coefficients`, vectorized over the stations).
        """
        if isinstance(self.polar, Polar):
            return self.polar(alpha, reynolds)
        return station_coefficients(self.polar, alpha, reynolds)

    def max_lift(self, reynolds):
        """(n,) maximum section cl at each station's Reynolds number (for stall limiters)."""
        if isinstance(self.polar, Polar):
            return self.polar.max_lift(reynolds)
        return station_max_lift(self.polar, reynolds)


def default_stations(num_stations: int, hub_radius=HUB_RADIUS, tip_radius=TIP_RADIUS):
    """Midpoints of ``num_stations`` equal segments between hub and tip [m]."""
    check_count(num_stations, "num_stations", 3)
    frac = (np.arange(num_stations) + 0.5) / num_stations
    return hub_radius + frac * (tip_radius - hub_radius)


def rotor_from_design(
    design: Design,
    num_stations: int = 20,
    polar: Polar | None = None,
    hub_radius: float = HUB_RADIUS,
    tip_radius: float = TIP_RADIUS,
    num_blades: int = NUM_BLADES,
    precone: float = 0.0,
) -> Rotor:
    """The rotor of a :class:`Design`: PCHIP chord and twist through the control points,
    evaluated at :func:`default_stations`; ``polar`` (default :func:`naca0012`), radii [m],
    blade count and precone [rad] as :class:`Rotor` takes them (the defaults are the study's
    propeller). Differentiable in the design's arrays."""
    radii = default_stations(num_stations, hub_radius, tip_radius)
    chord = pchip(design.cp_radii, design.chord_cp, radii)
    twist = pchip(design.cp_radii, design.twist_cp, radii)
    return Rotor(radii=radii, chord=chord, twist=twist, hub_radius=hub_radius, tip_radius=tip_radius,
                 num_blades=num_blades, polar=naca0012() if polar is None else polar, precone=precone)


__all__ = [
    "Design",
    "Rotor",
    "baseline_design",
    "baseline_twist",
    "rotor_from_design",
    "default_stations",
    "rpm_to_omega",
    "omega_to_rpm",
    "TIP_RADIUS",
    "HUB_RADIUS",
    "NUM_BLADES",
    "NACA0012_AREA_PER_CHORD2",
]
