"""Broadband (BPM) self-noise of a rotor: every blade section a moving source.

Frame and conventions as :mod:`proprotor_jax.acoustics.rotor`: rotor axis x, free stream
toward +x (the rotor flies toward -x at ``v_inf``), rotation about -x, blade 1 along +y at
t = 0, blade k starting ``2 pi k / B`` ahead in the sense of rotation; the fluid-at-rest frame
is the rotor frame at t = 0. Observers are given at t = 0 in the rotor frame and either move
with the hub or stay fixed in the air.

Method (the compact-source approach of Brooks & Burley for rotors, as AcousticAnalogies.jl and
BPM.jl use it): one revolution is sampled at ``num_azimuths`` equally spaced emission times
``tau_j``. At each, every blade section is a BPM source (:mod:`broadband`) with

- its flow: the relative speed W and the effective angle of attack alpha* from the
  aerodynamic model (so induction is included), Mach number W/c0;
- its frame (RP-1218 Appendix B): ``x_e`` along the relative flow past the section (from the
  leading edge to the wake: ``sin(phi) x - cos(phi) e_m``, phi the inflow angle from the
  rotor plane, e_m the direction of blade motion), ``y_e`` radial, ``z_e = x_e x y_e``;
- the retarded geometry: the reception time t from the closed form of
  :mod:`advanced_time`, the emission-to-reception vector ``x_obs(t) - y(tau)`` giving r_e and,
  in the section frame, Theta_e and Phi_e;
- the Doppler factor D = (1 - M_obs . r^)/(1 - M_src . r^) (source velocity through the still
  air): the observer's band at f receives the source's band at f / D (1/3-octave bands map
  onto 1/3-octave bands, so the BPM law is evaluated at f / D).

The band mean squares are averaged over the revolution in observer time (each emission
sample is heard for dtau / D; the weights are 1/D normalised per source), then summed in
energy over sections and blades. The tip-vortex term is the outermost station's (its W,
alpha*, chord and position).

Everything is pure JAX and reverse-differentiable with respect to the section arrays, omega,
v_inf, the air and the observers. Bad concrete input raises ``ValueError`` naming the
argument before tracing.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..atmosphere import Atmosphere
from ..validation import as_concrete_array, check_count, check_finite, check_positive_finite
from .advanced_time import ConstantVelocityObserver, doppler_factor
from .broadband import (
    DEFAULT_OPTIONS,
    DEFAULT_TE_ANGLE,
    BPMOptions,
    BPMSpectrum,
    TipVortex,
    level_db,
    section_mean_squares,
)
from .metrics import P_REF, a_weighting, third_octave_centres
from .rotor import SENSE

#: Default bands: base-2 1/3-octave centres 1000 * 2^(k/3) Hz, k = -17..13 (19.7 Hz-20.2 kHz).
ROTOR_FREQUENCIES = tuple(float(f) for f in third_octave_centres(20.0, 20000.0))
MECHANISMS = ("tbl_te_suction", "tbl_te_pressure", "separation", "lbl_vs", "bluntness", "tip")


class BladeSections(eqx.Module):
    """The aerodynamic state of the blade sections, as the aero model gives it.

    Fields (per station, hub to tip; shape (n,) unless stated):
        radii: station radius [m].
        chord: chord [m].
        span: spanwise width of the element around the station [m].
        speed: relative speed W [m/s] (with induction).
        alpha: effective angle of attack alpha* [rad] (NACA 0012: from the chord line).
        inflow_angle: angle phi of the relative flow from the rotor plane [rad] (> 0 for a
            propeller's inflow from upstream).
    ``speed``, ``alpha`` and ``inflow_angle`` may also be (num_azimuths, num_blades, n) for
    loads that vary over the revolution (sample j at blade-1 azimuth 2 pi j / num_azimuths).
    """

    radii: jnp.ndarray
    chord: jnp.ndarray
    span: jnp.ndarray
    speed: jnp.ndarray
    alpha: jnp.ndarray
    inflow_angle: jnp.ndarray


class RotorBroadbandOptions(eqx.Module):
    """Options of the rotor broadband model.

    Fields:
        num_azimuths: emission samples per revolution (static, >= 4).
        tripped: boundary-layer state of every section (static; False adds LBL-VS).
        te_thickness: trailing-edge thickness h [m], scalar or (n,) (0: no bluntness noise).
        te_angle: trailing-edge solid angle Psi [rad].
        tip: :class:`TipVortex` of the blade tip, or None (no tip term).
        bpm: :class:`BPMOptions` (switch blending).
        frequencies: observer band centres [Hz] (static tuple; default 19.7 Hz-20.2 kHz).
    """

    num_azimuths: int = eqx.field(static=True, default=32)
    tripped: bool = eqx.field(static=True, default=True)
    te_thickness: float = 0.0
    te_angle: float = DEFAULT_TE_ANGLE
    tip: TipVortex | None = TipVortex("round")
    bpm: BPMOptions = DEFAULT_OPTIONS
    frequencies: tuple = eqx.field(
        static=True,
        default=ROTOR_FREQUENCIES,
        converter=lambda f: tuple(float(x) for x in np.ravel(f)),
    )

    def __check_init__(self):
        check_count(self.num_azimuths, "num_azimuths", 4)
        if not isinstance(self.tripped, (bool, np.bool_)):
            raise ValueError(f"tripped must be a bool, got {self.tripped!r}")  # noqa: TRY004
        if self.tip is not None and not isinstance(self.tip, TipVortex):
            raise ValueError(f"tip must be a TipVortex or None, got {self.tip!r}")
        if not isinstance(self.bpm, BPMOptions):
            raise ValueError(f"bpm must be a BPMOptions, got {self.bpm!r}")  # noqa: TRY004
        check_positive_finite(np.asarray(self.frequencies), "frequencies")
        check_finite(self.te_thickness, "te_thickness")
        check_finite(self.te_angle, "te_angle")
        h = as_concrete_array(self.te_thickness, "te_thickness")
        if h is not None and np.any(h < 0.0):
            raise ValueError(f"te_thickness must be >= 0, got {h}")


class RotorBroadband(eqx.Module):
    """Revolution-averaged band mean squares [Pa^2] at the observers, per mechanism.

    Fields: frequencies (nf,) band centres [Hz] (static tuple); tbl_te_suction,
    tbl_te_pressure, separation, lbl_vs, bluntness, tip: ``O + (nf,)`` (``O`` the observer
    batch shape), summed over all blades and sections.
    """

    frequencies: tuple = eqx.field(static=True)
    tbl_te_suction: jnp.ndarray
    tbl_te_pressure: jnp.ndarray
    separation: jnp.ndarray
    lbl_vs: jnp.ndarray
    bluntness: jnp.ndarray
    tip: jnp.ndarray

    @property
    def total(self):
        """Band mean square of all mechanisms [Pa^2]."""
        return sum(getattr(self, m) for m in MECHANISMS)

    def levels(self) -> BPMSpectrum:
        """Band levels [dB re 20 uPa] per mechanism (floored at -100 dB)."""
        return BPMSpectrum(
            jnp.asarray(self.frequencies),
            *(level_db(getattr(self, m)) for m in MECHANISMS),
            level_db(self.total),
        )

    @property
    def oaspl(self):
        """Overall level of the bands [dB]."""
        return 10.0 * jnp.log10(jnp.sum(self.total, axis=-1) / P_REF**2)

    @property
    def oaspl_a_weighted(self):
        """A-weighted overall level of the bands [dBA] (A-weighting at the band centres)."""
        w = 10.0 ** (a_weighting(np.asarray(self.frequencies)) / 10.0)
        return 10.0 * jnp.log10(jnp.sum(self.total * w, axis=-1) / P_REF**2)


# --- kinematics -----------------------------------------------------------------------------


def source_kinematics(radii, inflow_angle, omega, v_inf, tau, azimuths):
    """Positions, velocities and BPM section frames of all sources, global frame.

    Args:
        radii (n,), inflow_angle (n,) or (N, B, n) [rad], omega [rad/s], v_inf [m/s],
        tau (N,) emission times [s], azimuths (B,) start azimuths [rad].
    Returns:
        (y, v, x_e, y_e, z_e), each (N, B, n, 3): position [m], velocity through the still air
        [m/s] and the unit vectors of the RP-1218 section frame.
    """
    phi = SENSE * (omega * tau[:, None, None] + azimuths[None, :, None])  # (N, B, 1)
    c, s = jnp.cos(phi), jnp.sin(phi)
    zero, one = jnp.zeros_like(c), jnp.ones_like(c)
    e_x = jnp.stack([one, zero, zero], axis=-1)
    e_r = jnp.stack([zero, c, s], axis=-1)
    e_m = SENSE * jnp.stack([zero, -s, c], axis=-1)  # direction of blade motion
    r = jnp.asarray(radii)[None, None, :, None]
    hub_v = jnp.stack([-v_inf, 0.0 * v_inf, 0.0 * v_inf])
    shape = jnp.broadcast_shapes(phi.shape[:2] + (r.shape[2],), jnp.shape(inflow_angle))
    y = r * e_r + tau[:, None, None, None] * hub_v
    v = r * omega * e_m + hub_v
    pin = jnp.broadcast_to(inflow_angle, shape)[..., None]
    x_e = jnp.sin(pin) * e_x - jnp.cos(pin) * e_m
    y_e = jnp.broadcast_to(e_r, shape + (3,))
    z_e = jnp.cross(x_e, y_e)
    def bc(a):
        return jnp.broadcast_to(a, shape + (3,))
    return bc(y), bc(v), bc(x_e), y_e, bc(z_e)


def observer_geometry(observer, y, v, tau, c0):
    """Retarded geometry of sources (y, v at tau) seen by ``observer``.

    Returns (r_hat (..., 3) emission-to-reception unit vector, r_e (...) [m], Doppler factor
    (...) f_obs / f_src).
    """
    t = observer.advanced_time(tau, y, c0)
    rv = observer.position(t) - y
    dist = jnp.linalg.norm(rv, axis=-1)
    d = doppler_factor(v, observer.velocity, y, tau, observer, t, c0)
    return rv / dist[..., None], dist, d


def section_angles(r_hat, x_e, y_e, z_e):
    """(cos Theta_e, sin^2 Phi_e) of the RP-1218 section frame for unit vectors r_hat."""
    cos_theta = jnp.sum(r_hat * x_e, axis=-1)
    py, pz = jnp.sum(r_hat * y_e, axis=-1), jnp.sum(r_hat * z_e, axis=-1)
    q = py**2 + pz**2
    ok = q > 1e-24  # along x_e Phi_e is undefined; D_h and D_l vanish there anyway
    sin2_phi = jnp.where(ok, pz**2 / jnp.where(ok, q, 1.0), 1.0)
    return cos_theta, sin2_phi


# --- core -----------------------------------------------------------------------------------


def _observe(x0, v_obs, kin, tau, sections, air, options, tip_mask):
    """Six (nf,) band mean squares [Pa^2] at one observer (x0 at t = 0, velocity v_obs)."""
    y, v, x_e, y_e, z_e = kin
    tau = jnp.broadcast_to(tau[:, None, None], y.shape[:3])
    obs = ConstantVelocityObserver(x0, v_obs, 0.0)
    r_hat, dist, dop = observer_geometry(obs, y, v, tau, air.speed_of_sound)
    cos_theta, sin2_phi = section_angles(r_hat, x_e, y_e, z_e)
    freq = jnp.asarray(options.frequencies) / dop[..., None]
    w = sections.speed
    ms = section_mean_squares(
        freq,
        sections.chord,
        sections.span,
        w,
        w / air.speed_of_sound,
        sections.alpha,
        dist,
        cos_theta,
        sin2_phi,
        air.kinematic_viscosity,
        tripped=options.tripped,
        te_thickness=options.te_thickness,
        te_angle=options.te_angle,
        tip=options.tip,
        options=options.bpm,
    )
    weight = (1.0 / dop) / jnp.sum(1.0 / dop, axis=0, keepdims=True)  # observer-time shares

    def average(x, mask=1.0):
        return jnp.sum(weight[..., None] * x * mask, axis=(0, 1, 2))

    out = [average(getattr(ms, m)) for m in MECHANISMS[:-1]]
    return out + [average(ms.tip, tip_mask[:, None])]


@eqx.filter_jit
def _rotor_broadband(sections, omega, v_inf, observers, moves, air, options, azimuths):
    n = sections.radii.shape[0]
    tau = jnp.arange(options.num_azimuths) * (2.0 * jnp.pi / omega / options.num_azimuths)
    kin = source_kinematics(sections.radii, sections.inflow_angle, omega, v_inf, tau, azimuths)
    tip_mask = jnp.zeros(n).at[n - 1].set(1.0)
    hub_v = jnp.stack([-v_inf, 0.0 * v_inf, 0.0 * v_inf])
    v_obs = jnp.where(moves, 1.0, 0.0) * hub_v  # moves: traced 0/1, one compile for both

    def one(x0):
        return jnp.stack(_observe(x0, v_obs, kin, tau, sections, air, options, tip_mask))

    flat = observers.reshape(-1, 3)
    out = jax.lax.map(one, flat, batch_size=min(16, flat.shape[0]))  # (M, 6, nf)
    out = out.reshape(observers.shape[:-1] + out.shape[1:])
    return RotorBroadband(options.frequencies, *(out[..., k, :] for k in range(len(MECHANISMS))))


# --- validation and entry points ------------------------------------------------------------


def _check_sections(sections, num_azimuths, num_blades):
    if not isinstance(sections, BladeSections):
        raise ValueError(f"sections must be a BladeSections, got {type(sections)}")  # noqa: TRY004
    n = np.shape(sections.radii)
    if len(n) != 1 or n[0] < 1:
        raise ValueError(f"sections.radii must be 1-D, got shape {n}")
    for name in ("radii", "chord", "span", "speed"):
        check_positive_finite(getattr(sections, name), f"sections.{name}")
    for name in ("chord", "span"):
        if np.shape(getattr(sections, name)) != n:
            raise ValueError(
                f"sections.{name} must have shape {n}, got {np.shape(getattr(sections, name))}"
            )
    for name in ("speed", "alpha", "inflow_angle"):
        check_finite(getattr(sections, name), f"sections.{name}")
        if np.shape(getattr(sections, name)) not in (n, (num_azimuths, num_blades) + n):
            raise ValueError(
                f"sections.{name} must have shape {n} or "
                f"{(num_azimuths, num_blades) + n}, got {np.shape(getattr(sections, name))}"
            )


def _check_operating_point(sections, omega, v_inf, num_blades, observers, moves, air):
    check_count(num_blades, "num_blades")
    if not isinstance(air, Atmosphere):
        raise ValueError(f"air must be a proprotor_jax.Atmosphere, got {type(air)}")  # noqa: TRY004
    check_positive_finite(omega, "omega")
    check_finite(v_inf, "v_inf")
    check_finite(observers, "observers")
    if len(np.shape(observers)) < 1 or np.shape(observers)[-1] != 3:
        raise ValueError(f"observers must have shape (..., 3), got {np.shape(observers)}")
    om, v = as_concrete_array(omega, "omega"), as_concrete_array(v_inf, "v_inf")
    c0 = as_concrete_array(air.speed_of_sound, "air.speed_of_sound")
    radii, w = (
        as_concrete_array(sections.radii, "radii"),
        as_concrete_array(sections.speed, "speed"),
    )
    if c0 is None:
        return
    if w is not None and np.any(w >= c0):
        raise ValueError(f"sections.speed must be subsonic: max W/c0 = {np.max(w) / c0:.3f}")
    if om is not None and v is not None and radii is not None:
        tip_mach = np.hypot(om * radii.max(), v) / c0
        if tip_mach >= 1.0:
            raise ValueError(
                f"supersonic source: helical tip Mach {tip_mach:.4f} >= 1 (omega, v_inf)"
            )
        x = as_concrete_array(observers, "observers")
        if x is not None:
            _check_observer_distance(x.reshape(-1, 3), radii, om, v, moves)


def _check_observer_distance(x, radii, omega, v_inf, moves):
    """ValueError when an observer comes within 1e-3 R of the blades' swept annulus."""
    rho, xs = np.hypot(x[:, 1], x[:, 2]), x[:, 0]
    if not moves:  # relative path x0 + v tau over the revolution
        span = v_inf * 2.0 * np.pi / omega
        lo, hi = np.minimum(xs, xs + span), np.maximum(xs, xs + span)
        xs = np.where((lo <= 0) & (hi >= 0), 0.0, np.minimum(abs(lo), abs(hi)))
    d_rad = np.maximum(np.maximum(radii.min() - rho, rho - radii.max()), 0.0)
    if np.any(np.hypot(xs, d_rad) <= 1e-3 * radii.max()):
        raise ValueError("observers must not lie on the blades' swept annulus (within 1e-3 R)")


def rotor_broadband_noise(
    sections: BladeSections,
    omega,
    v_inf,
    num_blades: int,
    observers,
    observer_moves_with_rotor=True,
    air=None,
    options: RotorBroadbandOptions | None = None,
) -> RotorBroadband:
    """Revolution-averaged BPM broadband noise of a rotor at one or many observers.

    Args:
        sections: :class:`BladeSections` (one blade; all blades alike).
        omega: rotation rate [rad/s] (> 0; about -x).
        v_inf: flight speed [m/s] (free stream toward +x).
        num_blades: B (blades equally spaced, blade 1 along +y at t = 0).
        observers: (..., 3) observer positions at t = 0, rotor frame [m].
        observer_moves_with_rotor: True: moving with the hub (wind tunnel / flyover
            microphone attached to the rotor); False: fixed in the air.
        air: :class:`proprotor_jax.Atmosphere` (default ISA sea level).
        options: :class:`RotorBroadbandOptions`.
    Returns:
        :class:`RotorBroadband` with band mean squares of shape ``observers.shape[:-1] + (nf,)``.
    Raises:
        ValueError: bad input (named), supersonic sources, observers on the swept annulus.
    """
    air = Atmosphere() if air is None else air
    options = RotorBroadbandOptions() if options is None else options
    if not isinstance(options, RotorBroadbandOptions):
        raise ValueError(f"options must be a RotorBroadbandOptions, got {type(options)}")  # noqa: TRY004
    _check_sections(sections, options.num_azimuths, num_blades)
    _check_operating_point(
        sections, omega, v_inf, num_blades, observers, bool(observer_moves_with_rotor), air
    )
    def as_f(a):
        return jnp.asarray(a, dtype=jnp.float64)
    sections = jax.tree_util.tree_map(as_f, sections)
    azimuths = as_f(2.0 * np.pi * np.arange(num_blades) / num_blades)
    return _rotor_broadband(
        sections,
        as_f(omega),
        as_f(v_inf),
        as_f(observers),
        jnp.asarray(bool(observer_moves_with_rotor)),
        air,
        options,
        azimuths,
    )


def bemt_sections(rotor, bemt_solution) -> BladeSections:
    """:class:`BladeSections` from a :class:`proprotor_jax.Rotor` and its ``pj.bemt.solve``
    solution (W, alpha from the chord line, phi; element widths from the rotor's segments)."""
    return BladeSections(
        radii=rotor.radii,
        chord=rotor.chord,
        span=rotor.segment_lengths(),
        speed=bemt_solution.W,
        alpha=bemt_solution.alpha,
        inflow_angle=bemt_solution.phi,
    )


def lattice_sections(rotor, result) -> BladeSections:
    """:class:`BladeSections` of a vortex-lattice run (a ``pj.uvlm.simulate`` result), from
    the mean of its last revolution over time and the stored blades.

    The lattice gives per strip the effective angle of attack alpha (``rotor_alpha``, from the
    chord line: cl / (2 pi) plus the camber line's thin-airfoil zero-lift angle) and the bound
    circulation Gamma (``rotor_gamma``). The inflow angle is phi = twist - alpha (with the axial
    induction, since alpha is the lattice's own); the relative speed is rebuilt as
    W = (Omega r - B Gamma / (4 pi r)) / cos(phi): the tangential speed less the swirl at the
    rotor plane (half the far wake's B Gamma / (2 pi r), Kutta-Joukowski with the angular
    momentum of the wake), the axial part following from phi. Why this and not
    W = 2 Gamma / (cl c): it stays smooth where cl passes through 0. On the DJI 9443 in hover it
    agrees with 2 Gamma / (cl c) to 0.6 % outboard of r/R = 0.3 (4-17 % at the four innermost
    stations, where W is lowest; experiments/validate_dji9443_noise.py).

    The sections are the rotor's stations. Where the lattice's strips are not at the stations
    (``LatticeNumerics(span_spacing="tip_cosine")``, or another strip count), the strips' mean
    alpha and Gamma are interpolated linearly in radius to the stations (held constant beyond
    the outermost strips); where they are, the interpolation returns the strips' values.

    Args:
        rotor: the :class:`proprotor_jax.Rotor` the lattice ran.
        result: the run's :class:`proprotor_jax.uvlm.UVLMResult` (``rotor_alpha``,
            ``rotor_gamma`` (N, S, n_strips), ``strip_radii`` (n_strips,), ``omega``,
            ``steps_per_revolution``).
    Returns:
        :class:`BladeSections` with (n,) arrays at the n stations (element widths from the
        rotor's segments).
    Raises:
        ValueError: the run has no rotor, or its strip radii do not match its strips.
    """
    s = int(result.steps_per_revolution)
    if s <= 0 or np.ndim(result.rotor_alpha) != 3:
        raise ValueError("result: lattice_sections needs a rotor run (rotor_alpha (N, S, n))")
    strips = jnp.asarray(result.strip_radii)
    if strips.shape != np.shape(result.rotor_alpha)[-1:]:
        raise ValueError(f"result: strip_radii has shape {strips.shape}, the run has "
                         f"{np.shape(result.rotor_alpha)[-1]} strips")
    # the mean over the last revolution and the stored blades, per strip, then at the stations
    # (the tip-clustered strips of the converged lattice mesh are not at the stations: without
    # this their values would be paired with other radii, chords and spans)
    alpha = jnp.interp(rotor.radii, strips, jnp.mean(result.rotor_alpha[-s:], axis=(0, 1)))
    gamma = jnp.interp(rotor.radii, strips, jnp.mean(result.rotor_gamma[-s:], axis=(0, 1)))
    phi = rotor.twist - alpha
    swirl = rotor.num_blades * gamma / (4.0 * jnp.pi * rotor.radii)
    speed = (result.omega * rotor.radii - swirl) / jnp.cos(phi)
    return BladeSections(
        radii=rotor.radii,
        chord=rotor.chord,
        span=rotor.segment_lengths(),
        speed=speed,
        alpha=alpha,
        inflow_angle=phi,
    )


def bemt_rotor_broadband(
    rotor,
    bemt_solution,
    omega,
    v_inf,
    observers,
    air=None,
    *,
    observer_moves_with_rotor=True,
    options: RotorBroadbandOptions | None = None,
) -> RotorBroadband:
    """:func:`rotor_broadband_noise` fed by a BEMT solution (``pj.bemt.solve`` outputs).

    ``bemt_solution.alpha`` is measured from the chord line, which for the symmetric NACA 0012
    is BPM's alpha*. Other arguments as :func:`rotor_broadband_noise`.
    """
    return rotor_broadband_noise(
        bemt_sections(rotor, bemt_solution),
        omega,
        v_inf,
        rotor.num_blades,
        observers,
        observer_moves_with_rotor,
        air,
        options,
    )


__all__ = [
    "MECHANISMS",
    "ROTOR_FREQUENCIES",
    "BladeSections",
    "RotorBroadband",
    "RotorBroadbandOptions",
    "bemt_rotor_broadband",
    "bemt_sections",
    "lattice_sections",
    "observer_geometry",
    "rotor_broadband_noise",
    "section_angles",
    "source_kinematics",
]
