"""Airfoil self-noise of a blade section: Brooks-Pope-Marcolini (NASA RP-1218), in JAX.

T. F. Brooks, D. S. Pope, M. A. Marcolini, *Airfoil Self-Noise and Prediction*, NASA RP-1218
(1989). Five mechanisms, each a 1/3-octave band level at the band centre frequency:
turbulent boundary layer - trailing edge (suction and pressure side), separation / deep stall
(the angle term), laminar boundary layer - vortex shedding (untripped boundary layers only),
trailing-edge bluntness vortex shedding, and tip vortex formation. Modules:
``bpm_boundary_layer`` (thicknesses), ``bpm_shapes`` (scaling and shape functions,
directivity), ``bpm_mechanisms`` (band mean squares); this module holds the options, the
input checks and the entry points.

Conventions: SI units, angles in radians at this interface. The observer is given in the
RP-1218 Appendix B frame at the trailing edge: ``x_e`` along the chord toward the wake (the
flow direction), ``y_e`` along the span, ``z_e`` normal to the chord; ``theta`` is measured
from ``x_e``, ``phi`` from ``y_e`` in the ``y_e``-``z_e`` plane; ``observer_distance`` is the
(retarded) distance r_e. The source and the observer are at rest relative to each other (a
wind tunnel: no Doppler shift; rotors: :mod:`proprotor_jax.acoustics.rotor_broadband`).
Levels are in dB re 20 uPa; a mechanism that does not apply is reported at -100 dB.

Derivatives: see :mod:`bpm_mechanisms` for the switches in alpha* (exact by default, the
derivative of the branch the point lies on; blended over ``BPMOptions.transition_width``
when that is > 0). Everything else is continuous in the inputs; at alpha* = 0 the
derivative is that of alpha* > 0 (the model is even in alpha*: the sides swap).

Errors: bad concrete input raises ``ValueError`` naming the argument before any tracing
(negative or zero chord, span, speed, distance; NaN or inf; Mach >= 1; unknown tip kind).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..atmosphere import Atmosphere
from ..validation import as_concrete_array, check_finite, check_positive_finite
from .bpm_boundary_layer import boundary_layer
from .bpm_mechanisms import bluntness, lbl_vs, tbl_te, tip_vortex
from .bpm_shapes import directivity_high, directivity_low
from .metrics import P_REF

#: Levels of mechanisms that do not apply, and the floor of every reported level [dB].
FLOOR_DB = -100.0
#: Default trailing-edge solid angle Psi [rad] (14 deg, the report's NACA 0012).
DEFAULT_TE_ANGLE = float(np.deg2rad(14.0))


def default_frequencies():
    """(21,) exact base-2 1/3-octave centres 1000 * 2^(k/3) [Hz], k = -7..13 (198 Hz-20.2 kHz)."""
    return 1000.0 * 2.0 ** (np.arange(-7, 14) / 3.0)


class TipVortex(eqx.Module):
    """Tip-vortex formation noise of a blade tip (RP-1218 §5.3).

    Fields:
        kind: "round" (rounded tip, vortex size l/c = 0.008 alpha'_TIP) or "flat"
            (flat / square tip), static.
        alpha_correction: alpha'_TIP / alpha_TIP, the ratio of the tip's spanwise loading
            gradient to that of the report's reference planform (RP-1218 eq. 66); 0.71 is the
            value for the report's tip model, the default of its code.
    """

    kind: str = eqx.field(static=True, default="round")
    alpha_correction: float = 0.71

    def __check_init__(self):
        if self.kind not in ("round", "flat"):
            raise ValueError(f"tip must be None, 'round' or 'flat', got {self.kind!r}")
        check_positive_finite(self.alpha_correction, "tip.alpha_correction")


class BPMOptions(eqx.Module):
    """Model options of the BPM section model (static).

    Fields:
        transition_width: width [rad] of the logistic blends across the alpha* switches of
            RP-1218 (K_2's switch-on at gamma0 - gamma, deep stall); 0 (default) keeps the
            report's hard switches.
        convection_ratio: M_c / M in D_h (RP-1218: 0.8).
    """

    transition_width: float = eqx.field(static=True, default=0.0, converter=float)
    convection_ratio: float = eqx.field(static=True, default=0.8, converter=float)

    def __check_init__(self):
        w = self.transition_width
        if not (np.isfinite(w) and w >= 0.0):
            raise ValueError(f"transition_width must be a float >= 0 [rad], got {w!r}")
        c = self.convection_ratio
        if not (np.isfinite(c) and c >= 0.0):
            raise ValueError(f"convection_ratio must be a float >= 0, got {c!r}")


DEFAULT_OPTIONS = BPMOptions()


class BPMMeanSquares(eqx.Module):
    """Band mean-square pressures [Pa^2] per mechanism, shape ``S + (num_frequencies,)``."""

    tbl_te_suction: jnp.ndarray
    tbl_te_pressure: jnp.ndarray
    separation: jnp.ndarray
    lbl_vs: jnp.ndarray
    bluntness: jnp.ndarray
    tip: jnp.ndarray

    @property
    def total(self):
        return (
            self.tbl_te_suction
            + self.tbl_te_pressure
            + self.separation
            + self.lbl_vs
            + self.bluntness
            + self.tip
        )


class BPMSpectrum(eqx.Module):
    """1/3-octave band levels [dB re 20 uPa] of a section (or a batch), per mechanism.

    Fields: frequencies (num_frequencies,) band centres [Hz]; tbl_te_suction,
    tbl_te_pressure, separation, lbl_vs, bluntness, tip, total: shape
    ``S + (num_frequencies,)`` with ``S`` the broadcast shape of the section inputs. Levels
    are floored at -100 dB (a mechanism that does not apply).
    """

    frequencies: jnp.ndarray
    tbl_te_suction: jnp.ndarray
    tbl_te_pressure: jnp.ndarray
    separation: jnp.ndarray
    lbl_vs: jnp.ndarray
    bluntness: jnp.ndarray
    tip: jnp.ndarray
    total: jnp.ndarray


def level_db(mean_square):
    """10 log10(ms / p_ref^2) [dB], floored at ``FLOOR_DB``."""
    floor = P_REF**2 * 10.0 ** (FLOOR_DB / 10.0)
    return 10.0 * jnp.log10(jnp.maximum(mean_square, floor) / P_REF**2)


def section_mean_squares(
    freq,
    chord,
    span,
    speed,
    mach,
    alpha_star,
    distance,
    cos_theta,
    sin2_phi,
    nu,
    *,
    tripped: bool,
    te_thickness=0.0,
    te_angle=DEFAULT_TE_ANGLE,
    tip: TipVortex | None = None,
    options: BPMOptions = DEFAULT_OPTIONS,
) -> BPMMeanSquares:
    """Band mean squares [Pa^2] of BPM sections (no input checks: the traced core).

    Args:
        freq: (nf,) or ``S + (nf,)`` frequencies [Hz] in the source frame.
        chord, span [m], speed U [m/s], mach U/c0, alpha_star [rad], distance r_e [m],
        cos_theta (cos Theta_e), sin2_phi (sin^2 Phi_e), nu [m^2/s], te_thickness h [m],
        te_angle Psi [rad]: shape ``S`` (broadcast).
        tripped, tip, options: static (see :func:`bpm_spectrum`).
    """
    alpha_deg = jnp.rad2deg(alpha_star)
    reynolds = speed * chord / nu
    bl = boundary_layer(chord, reynolds, alpha_deg, tripped)
    d_h = directivity_high(cos_theta, sin2_phi, mach, options.convection_ratio * mach)
    d_l = directivity_low(cos_theta, sin2_phi, mach)
    width = float(np.rad2deg(options.transition_width))
    freq = jnp.asarray(freq)
    s, p, sep = tbl_te(
        freq, speed, mach, span, distance, d_h, d_l, bl, reynolds, alpha_deg, nu, width
    )
    zero = jnp.zeros_like(s)
    lam = (
        zero if tripped else lbl_vs(freq, speed, mach, span, distance, d_h, bl, reynolds, alpha_deg)
    )
    blunt = bluntness(
        freq, speed, mach, span, distance, d_h, bl, te_thickness, jnp.rad2deg(te_angle)
    )
    tip_ms = zero
    if tip is not None:
        tip_ms = tip_vortex(
            freq,
            speed,
            mach,
            chord,
            distance,
            d_h,
            tip.alpha_correction * alpha_deg,
            tip.kind == "round",
        )
    shape = jnp.broadcast_shapes(s.shape, blunt.shape, tip_ms.shape, lam.shape)
    out = [jnp.broadcast_to(P_REF**2 * x, shape) for x in (s, p, sep, lam, blunt, tip_ms)]
    return BPMMeanSquares(*out)


# --- validation -------------------------------------------------------------------------------


def as_tip(tip) -> TipVortex | None:
    """None, "round", "flat" or a :class:`TipVortex` -> ``TipVortex | None`` (ValueError else)."""
    if tip is None or isinstance(tip, TipVortex):
        return tip
    if isinstance(tip, str) and tip in ("round", "flat"):
        return TipVortex(kind=tip)
    raise ValueError(f"tip must be None, 'round', 'flat' or a TipVortex, got {tip!r}")


def check_mach(mach, name="mach"):
    """ValueError unless 0 < mach < 1 (concrete values only)."""
    arr = as_concrete_array(mach, name)
    if arr is None:
        return
    check_positive_finite(arr, name)
    if np.any(arr >= 1.0):
        raise ValueError(f"{name} must be subsonic (< 1): BPM is a low-Mach model, got {arr}")


def _check_section(
    chord,
    span,
    speed,
    alpha_star,
    observer_distance,
    theta,
    phi,
    tripped,
    te_thickness,
    te_angle,
    frequencies,
):
    for name, v in (
        ("chord", chord),
        ("span", span),
        ("speed", speed),
        ("observer_distance", observer_distance),
    ):
        check_positive_finite(v, name)
    for name, v in (
        ("alpha_star", alpha_star),
        ("theta", theta),
        ("phi", phi),
        ("te_angle", te_angle),
    ):
        check_finite(v, name)
    check_finite(te_thickness, "te_thickness")
    h = as_concrete_array(te_thickness, "te_thickness")
    if h is not None and np.any(h < 0.0):
        raise ValueError(f"te_thickness must be >= 0, got {h}")
    if not isinstance(tripped, (bool, np.bool_)):
        raise ValueError(f"tripped must be a bool, got {tripped!r}")  # noqa: TRY004
    if frequencies is not None:
        check_positive_finite(frequencies, "frequencies")
        if np.ndim(frequencies) != 1:
            raise ValueError(f"frequencies must be 1-D, got shape {np.shape(frequencies)}")
    try:
        np.broadcast_shapes(
            *(
                np.shape(v)
                for v in (
                    chord,
                    span,
                    speed,
                    alpha_star,
                    observer_distance,
                    theta,
                    phi,
                    te_thickness,
                    te_angle,
                )
            )
        )
    except ValueError as exc:
        raise ValueError(f"section inputs must broadcast together: {exc}") from exc


@eqx.filter_jit
def _spectrum(
    freq,
    chord,
    span,
    speed,
    mach,
    alpha_star,
    distance,
    theta,
    phi,
    nu,
    tripped,
    te_thickness,
    te_angle,
    tip,
    options,
):
    ms = section_mean_squares(
        freq,
        chord,
        span,
        speed,
        mach,
        alpha_star,
        distance,
        jnp.cos(theta),
        jnp.sin(phi) ** 2,
        nu,
        tripped=tripped,
        te_thickness=te_thickness,
        te_angle=te_angle,
        tip=tip,
        options=options,
    )
    return BPMSpectrum(
        freq,
        *(
            level_db(x)
            for x in (
                ms.tbl_te_suction,
                ms.tbl_te_pressure,
                ms.separation,
                ms.lbl_vs,
                ms.bluntness,
                ms.tip,
                ms.total,
            )
        ),
    )


def bpm_spectrum(
    chord,
    span,
    speed,
    alpha_star,
    observer_distance,
    theta,
    phi,
    *,
    tripped=True,
    mach=None,
    air=None,
    te_thickness=0.0,
    te_angle=DEFAULT_TE_ANGLE,
    tip=None,
    frequencies=None,
    options: BPMOptions | None = None,
) -> BPMSpectrum:
    """BPM airfoil self-noise of a section: 1/3-octave band levels per mechanism.

    Args:
        chord: chord c [m] (> 0).
        span: wetted span L [m] (> 0).
        speed: free-stream speed U past the section [m/s] (> 0).
        alpha_star: effective angle of attack alpha* [rad] (sign: the suction side is the
            upper side for alpha* > 0; the levels are even in alpha*).
        observer_distance: r_e [m] (> 0) from the trailing edge.
        theta, phi: RP-1218 Appendix B angles Theta_e, Phi_e [rad] (module docstring).
        tripped: True (default): tripped ("heavy trip") boundary layer, no LBL-VS; False:
            natural transition, with LBL-VS.
        mach: U/c0 (default ``speed / air.speed_of_sound``), in (0, 1).
        air: :class:`proprotor_jax.Atmosphere` (default ISA sea level): kinematic viscosity
            (and c0 when ``mach`` is None).
        te_thickness: trailing-edge thickness h [m] (>= 0; 0: no bluntness noise).
        te_angle: trailing-edge solid angle Psi [rad] (default 14 deg).
        tip: None (no tip term), "round", "flat" or a :class:`TipVortex`; the tip angle is
            alpha_star (times the tip's alpha_correction, default 0.71).
        frequencies: (nf,) band centres [Hz] (default :func:`default_frequencies`).
        options: :class:`BPMOptions` (default: RP-1218's hard switches).
    Arrays broadcast together to a section shape ``S``.
    Returns:
        :class:`BPMSpectrum` with levels of shape ``S + (nf,)``.
    Raises:
        ValueError: bad input (named), before any tracing.
    """
    _check_section(
        chord,
        span,
        speed,
        alpha_star,
        observer_distance,
        theta,
        phi,
        tripped,
        te_thickness,
        te_angle,
        frequencies,
    )
    air = Atmosphere() if air is None else air
    if not isinstance(air, Atmosphere):
        raise ValueError(f"air must be a proprotor_jax.Atmosphere, got {type(air)}")  # noqa: TRY004
    tip = as_tip(tip)
    options = BPMOptions() if options is None else options
    if not isinstance(options, BPMOptions):
        raise ValueError(f"options must be a BPMOptions, got {type(options)}")  # noqa: TRY004
    def as_f(v):
        return jnp.asarray(v, dtype=jnp.float64)
    if mach is None:
        mach = as_f(speed) / air.speed_of_sound
        check_mach(mach, "mach (speed / air.speed_of_sound)")
    else:
        check_mach(mach)
    freq = default_frequencies() if frequencies is None else frequencies
    return _spectrum(
        as_f(freq),
        as_f(chord),
        as_f(span),
        as_f(speed),
        as_f(mach),
        as_f(alpha_star),
        as_f(observer_distance),
        as_f(theta),
        as_f(phi),
        as_f(air.kinematic_viscosity),
        bool(tripped),
        as_f(te_thickness),
        as_f(te_angle),
        tip,
        options,
    )


__all__ = [
    "DEFAULT_OPTIONS",
    "DEFAULT_TE_ANGLE",
    "FLOOR_DB",
    "BPMMeanSquares",
    "BPMOptions",
    "BPMSpectrum",
    "TipVortex",
    "as_tip",
    "bpm_spectrum",
    "check_mach",
    "default_frequencies",
    "level_db",
    "section_mean_squares",
]
