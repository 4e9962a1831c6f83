"""Tonal noise of a rotor in the problem's frame: steady and unsteady blade loads.

Frame (docs/theory.md §1): the rotor frame has x along the rotation axis, the free
stream flows toward +x (the rotor flies toward -x at ``v_inf``), the rotor turns about -x and
blade 1 starts along +y at t = 0. Blade k (0-based) starts at azimuth ``2 pi k / B`` measured
from +y in the sense of rotation (override with ``blade_azimuths``). The fluid-at-rest frame
coincides with the rotor frame at t = 0; there the hub moves as ``(-v_inf t, 0, 0)``.

Loads are per unit span, per blade, ON THE BLADE, as an aero model gives them: ``Np > 0`` is
thrust (force on the blade toward -x), ``Tp > 0`` opposes the rotation. The acoustics uses the
load on the fluid: ``+Np`` along +x and ``+Tp`` along the blade's motion.

The observer position is given at t = 0 in the rotor frame; it either moves with the rotor
(wind-tunnel microphone, ``observer_moves_with_rotor=True``) or stays fixed in the air.

Discretization (static): ``num_src_times`` emission times over ``src_revolutions`` revolutions
(end-inclusive, as AcousticAnalogies.jl), ``num_obs_times`` observer times over
``obs_revolutions`` revolutions (not end-inclusive) starting at the KS max (hardness
``ks_hardness``/window) of the first reception times. Everything is pure and jit-able, and
reverse-differentiable with respect to the loads, the rotor's arrays, omega, v_inf, the air and
the observer position.

Errors: bad concrete input raises ``ValueError`` naming the argument before any tracing; under
jit the history carries ``max_mach_r`` and ``window_margin`` and, with ``check=True``,
``eqx.error_if`` stops a run with a supersonic source (Mr >= 1) or an observer window that would
extrapolate a source.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..atmosphere import Atmosphere
from ..geometry import NACA0012_AREA_PER_CHORD2, Rotor
from ..validation import as_concrete_array, check_count
from .advanced_time import ConstantVelocityObserver
from .combine import combine
from .f1a import f1a
from .metrics import oaspl
from .sources import (
    fluid_loads_from_blade_loads,
    fourier_weights,
    periodic_akima,
    rotor_source_elements,
)

SENSE = -1  # the problem's rotor turns about -x
THRUST_DIRECTION_X = -1.0  # and flies (thrusts) toward -x


class NoiseHistory(eqx.Module):
    """Acoustic pressure at one observer (or a batch) on a uniform observer-time grid.

    Fields (leading batch shape ``O`` = observer batch, () for one observer):
        t: ``O + (n,)`` observer times [s] (fluid-at-rest frame, absolute: emission starts
            at tau = 0).
        p_thickness, p_loading: ``O + (n,)`` thickness and loading acoustic pressure [Pa].
        max_mach_r: ``O`` largest source Mach number toward the observer (valid if < 1).
        window_margin: ``O`` [s] how far the grid stays inside every source's reception
            window (>= 0: no extrapolation).
    """

    t: jnp.ndarray
    p_thickness: jnp.ndarray
    p_loading: jnp.ndarray
    max_mach_r: jnp.ndarray
    window_margin: jnp.ndarray

    @property
    def p(self):
        """Total acoustic pressure [Pa]."""
        return self.p_thickness + self.p_loading

    @property
    def valid(self):
        """True where the sources are subsonic toward the observer and nothing extrapolates."""
        dt = self.t[..., 1] - self.t[..., 0]
        return (self.max_mach_r < 1.0) & (self.window_margin >= -1e-9 * dt)


# --- validation (concrete inputs only) ------------------------------------------------------

def _scalar(value, name, positive=False):
    arr = as_concrete_array(value, name)
    if arr is None:
        return None
    if arr.shape != ():
        raise ValueError(f"{name} must be a scalar, got shape {arr.shape}")
    if not np.isfinite(arr):
        raise ValueError(f"{name} must be finite (no NaN or inf), got {arr}")
    if positive and not arr > 0:
        raise ValueError(f"{name} must be > 0, got {float(arr)}")
    return float(arr)


def _check_static(num_src_times, src_revolutions, num_obs_times, obs_revolutions, interpolation,
                  ks_hardness):
    for name, v, lo in (("num_src_times", num_src_times, 4), ("num_obs_times", num_obs_times, 2)):
        check_count(v, name, lo)
    for name, v in (("src_revolutions", src_revolutions), ("obs_revolutions", obs_revolutions),
                    ("ks_hardness", ks_hardness)):
        if not (isinstance(v, (int, float, np.floating)) and np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive float, got {v!r}")
    if not src_revolutions > obs_revolutions:
        raise ValueError(
            f"src_revolutions ({src_revolutions}) must exceed obs_revolutions ({obs_revolutions}) "
            "so the observer window fits inside every source's reception window")
    if interpolation not in ("akima", "linear"):
        raise ValueError(f"interpolation must be 'akima' or 'linear', got {interpolation!r}")


def _check_inputs(rotor, omega, v_inf, observer, moves, air, area_per_chord2, blade_azimuths,
                  src_revolutions):
    if not isinstance(rotor, Rotor):
        raise ValueError(f"rotor must be a proprotor_jax.Rotor, got {type(rotor)}")
    if not isinstance(air, Atmosphere):
        raise ValueError(f"air must be a proprotor_jax.Atmosphere, got {type(air)}")
    om = _scalar(omega, "omega", positive=True)
    v = _scalar(v_inf, "v_inf")
    _scalar(area_per_chord2, "area_per_chord2", positive=True)
    obs = np.shape(observer)
    if len(obs) not in (1, 2) or obs[-1] != 3:
        raise ValueError(f"observer must have shape (3,) or (num_observers, 3), got {obs}")
    pre = as_concrete_array(rotor.precone, "precone")
    if pre is not None and np.any(pre != 0.0):
        raise ValueError("rotor.precone must be 0: coned blades are not implemented in the acoustics")
    if blade_azimuths is not None and np.shape(blade_azimuths) != (rotor.num_blades,):
        raise ValueError(
            f"blade_azimuths must have shape ({rotor.num_blades},), got {np.shape(blade_azimuths)}")
    if blade_azimuths is not None:
        az = as_concrete_array(blade_azimuths, "blade_azimuths")
        if az is not None and not np.all(np.isfinite(az)):
            raise ValueError("blade_azimuths must be finite (no NaN or inf)")
    x = as_concrete_array(observer, "observer")
    if x is not None and not np.all(np.isfinite(x)):
        raise ValueError(f"observer must be finite (no NaN or inf), got {x}")
    c0 = as_concrete_array(air.speed_of_sound, "air.speed_of_sound")
    rt = as_concrete_array(rotor.tip_radius, "tip_radius")
    rh = as_concrete_array(rotor.hub_radius, "hub_radius")
    if c0 is not None and v is not None:
        if not abs(v) < c0:
            raise ValueError(f"v_inf must be subsonic: |v_inf| = {abs(v)} >= c0 = {float(c0)}")
        if om is not None and rt is not None:
            mach = np.hypot(om * float(rt), v) / float(c0)
            if mach >= 1.0:
                raise ValueError(f"supersonic source: helical tip Mach {mach:.4f} >= 1 (omega, v_inf); "
                                 "compact F1A needs subsonic sources")
    if x is not None and rt is not None and rh is not None:
        # distance of the observer path (relative to the rotor) from the swept annulus
        pts = np.atleast_2d(x)
        rho = np.hypot(pts[:, 1], pts[:, 2])
        xs = pts[:, 0]
        if not moves and v is not None and om is not None:
            span = v * src_revolutions * 2 * np.pi / om  # relative path x0 + v tau, tau in [0, S]
            lo, hi = np.minimum(xs, xs + span), np.maximum(xs, xs + span)
            xs = np.where((lo <= 0) & (hi >= 0), 0.0, np.minimum(abs(lo), abs(hi)))
        d_rad = np.maximum(np.maximum(float(rh) - rho, rho - float(rt)), 0.0)
        dist = np.hypot(xs, d_rad)
        if np.any(dist <= 1e-3 * float(rt)):
            raise ValueError(
                "observer lies on the rotor disk (within 1e-3 R_tip of the swept blade annulus): "
                f"observer = {x}")


def _check_loads(value, shape, name):
    got = np.shape(value)
    if tuple(got) != tuple(shape):
        raise ValueError(f"{name} must have shape {tuple(shape)}, got {tuple(got)}")
    arr = as_concrete_array(value, name)
    if arr is not None and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")


# --- core -----------------------------------------------------------------------------------

def _check_mode(check):
    if check == "nan" or isinstance(check, bool):
        return check
    raise ValueError(f"check must be True, False or 'nan', got {check!r}")


def _default_azimuths(num_blades):
    return 2.0 * np.pi * np.arange(num_blades) / num_blades


def _observe(sources, x0, v_obs, air, period, num_obs_times, interpolation, ks_hardness, check):
    """Pressure history of ``sources`` at one observer (x0 at t = 0, velocity v_obs).

    A fixed observer is the constant-velocity one with v_obs = 0: the closed form then reduces
    exactly to t = tau + |x - y|/c0, so both cases share one compiled function.
    """
    obs = ConstantVelocityObserver(x0, v_obs, 0.0)
    t, p_t, p_l, mr = f1a(sources, obs, air.density, air.speed_of_sound)
    t_c, pt_c, pl_c, margin = combine(t, p_t, p_l, period, num_obs_times, interpolation, ks_hardness)
    max_mr = jnp.max(mr)
    invalid_mach = max_mr >= 1.0
    invalid_window = margin < -1e-9 * (t_c[1] - t_c[0])
    if check == "nan":
        # poison instead of raising: no host callback in the program (so it can be kept in the
        # persistent compilation cache); the caller must test the result for NaN
        bad = invalid_mach | invalid_window
        pt_c, pl_c = jnp.where(bad, jnp.nan, pt_c), jnp.where(bad, jnp.nan, pl_c)
    elif check:
        pt_c = eqx.error_if(pt_c, invalid_mach,
                            "supersonic source: Mr >= 1 toward the observer (compact F1A invalid)")
        pl_c = eqx.error_if(pl_c, invalid_window,
                            "observer window extrapolates a source: increase src_revolutions")
    return NoiseHistory(t_c, pt_c, pl_c, max_mr, margin)


@eqx.filter_jit
def _rotor_noise(rotor, loads, loads_dot, omega, v_inf, observer, air, area_per_chord2,
                 azimuths, tau, moves, *, period, num_obs_times, interpolation, ks_hardness, check):
    dr = rotor.segment_lengths()
    area = area_per_chord2 * rotor.chord**2
    sources = rotor_source_elements(
        rotor.radii, dr, area, loads, omega, tau, azimuths, sense=SENSE, loads_dot=loads_dot,
        hub_velocity=jnp.stack([-v_inf, 0.0 * v_inf, 0.0 * v_inf]))
    hub_v = jnp.stack([-v_inf, 0.0 * v_inf, 0.0 * v_inf])
    v_obs = jnp.where(moves, 1.0, 0.0) * hub_v  # moves: a traced 0/1 flag, one compile for both
    run = lambda x0: _observe(sources, x0, v_obs, air, period, num_obs_times,  # noqa: E731
                              interpolation, ks_hardness, check)
    if observer.ndim == 1:
        return run(observer)
    return jax.vmap(run)(observer)


def _prepare(rotor, omega, v_inf, observer, observer_moves_with_rotor, air, area_per_chord2,
             blade_azimuths, num_src_times, src_revolutions, num_obs_times, obs_revolutions,
             interpolation, ks_hardness):
    _check_static(num_src_times, src_revolutions, num_obs_times, obs_revolutions, interpolation,
                  ks_hardness)
    _check_inputs(rotor, omega, v_inf, observer, observer_moves_with_rotor, air, area_per_chord2,
                  blade_azimuths, src_revolutions)
    omega = jnp.asarray(omega, dtype=jnp.float64)
    v_inf = jnp.asarray(v_inf, dtype=jnp.float64)
    observer = jnp.asarray(observer, dtype=jnp.float64)
    az = (jnp.asarray(_default_azimuths(rotor.num_blades)) if blade_azimuths is None
          else jnp.asarray(blade_azimuths, dtype=jnp.float64))
    rev = 2.0 * jnp.pi / omega
    tau = jnp.arange(num_src_times) * (src_revolutions * rev / (num_src_times - 1))
    return omega, v_inf, observer, az, tau, obs_revolutions * rev


def steady_rotor_noise(rotor, Np, Tp, omega, v_inf, observer, observer_moves_with_rotor=True,
                       air=Atmosphere(), area_per_chord2=NACA0012_AREA_PER_CHORD2, *,
                       num_src_times=128, src_revolutions=2.0, num_obs_times=128,
                       obs_revolutions=1.0, interpolation="akima", blade_azimuths=None,
                       ks_hardness=30.0, check=True) -> NoiseHistory:
    """Compact-F1A thickness and loading noise of a rotor with blade-frame-steady loads.

    Args:
        rotor: :class:`proprotor_jax.Rotor` (radii, chord, hub/tip radius, num_blades; the
            element spans are the segments between midpoints, first = hub, last = tip).
        Np, Tp: (n,) loads per unit span per blade ON THE BLADE [N/m] (Np > 0 thrust, Tp > 0
            opposes rotation), e.g. ``pj.bemt.solve(...).Np``.
        omega: rotation rate [rad/s] (> 0; the rotor turns about -x).
        v_inf: flight speed [m/s] (free stream toward +x in the rotor frame).
        observer: (3,) or (M, 3) observer position(s) at t = 0, rotor frame [m].
        observer_moves_with_rotor: True: wind-tunnel microphone moving with the hub;
            False: fixed in the air.
        air: :class:`proprotor_jax.Atmosphere` (density, speed of sound).
        area_per_chord2: section cross-section area / chord^2 (NACA 0012: 0.08217849).
        num_src_times, src_revolutions, num_obs_times, obs_revolutions, interpolation,
        ks_hardness: discretization (static), see the module docstring.
        blade_azimuths: (B,) start azimuths [rad] from +y in the sense of rotation
            (default 2 pi k / B).
        check: True: raise (``eqx.error_if``) under jit on Mr >= 1 or window extrapolation;
            "nan": return NaN pressures instead (no host callback: the compiled program can be
            kept in the persistent cache; the caller must test for NaN); False: no check.
    Returns:
        :class:`NoiseHistory` (``t``, ``p_thickness``, ``p_loading``, ``p``), batched over
        observers if ``observer`` is (M, 3).
    """
    n = rotor.num_stations if isinstance(rotor, Rotor) else None
    if n is not None:
        _check_loads(Np, (n,), "Np")
        _check_loads(Tp, (n,), "Tp")
    omega, v_inf, observer, az, tau, period = _prepare(
        rotor, omega, v_inf, observer, observer_moves_with_rotor, air, area_per_chord2,
        blade_azimuths, num_src_times, src_revolutions, num_obs_times, obs_revolutions,
        interpolation, ks_hardness)
    loads = fluid_loads_from_blade_loads(jnp.asarray(Np, dtype=jnp.float64),
                                         jnp.asarray(Tp, dtype=jnp.float64), THRUST_DIRECTION_X)
    return _rotor_noise(rotor, loads, None, omega, v_inf, observer, air,
                        jnp.asarray(area_per_chord2, dtype=jnp.float64), az, tau,
                        jnp.asarray(bool(observer_moves_with_rotor)), period=period,
                        num_obs_times=int(num_obs_times), interpolation=interpolation,
                        ks_hardness=float(ks_hardness), check=_check_mode(check))


def resample_periodic_loads(values, omega, tau, first_sample_azimuth=0.0, method="fourier"):
    """Loads sampled uniformly over one revolution, evaluated (with d/dtau) at source times.

    Args:
        values: (N, ...) samples; sample i is taken when blade 1 has turned by
            ``first_sample_azimuth + 2 pi i / N`` from +y (i.e. at time
            ``(first_sample_azimuth + 2 pi i/N)/omega``).
        omega: rotation rate [rad/s]; tau: (nt,) source times [s].
        method: "fourier" (trigonometric interpolation: exact for loads band-limited below
            N/2 harmonics per revolution; the derivative is the exact spectral derivative of
            the interpolant) or "akima" (periodic Akima spline, as the reference study).
    Returns:
        (f (nt, ...), df/dtau (nt, ...)).
    """
    values = jnp.asarray(values)
    N = values.shape[0]
    phase = omega * tau - first_sample_azimuth
    if method == "fourier":
        W, dW = fourier_weights(N, phase)
        f = jnp.tensordot(W, values, axes=(-1, 0))
        df = omega * jnp.tensordot(dW, values, axes=(-1, 0))
        return f, df
    if method == "akima":
        f, df = periodic_akima(N, values, phase)
        return f, omega * df
    raise ValueError(f"load_interpolation must be 'fourier' or 'akima', got {method!r}")


def unsteady_rotor_noise(rotor, Np_t, Tp_t, omega, v_inf, observer, observer_moves_with_rotor=True,
                         air=Atmosphere(), area_per_chord2=NACA0012_AREA_PER_CHORD2, *,
                         first_sample_azimuth=0.0, load_interpolation="fourier",
                         num_src_times=128, src_revolutions=2.0, num_obs_times=128,
                         obs_revolutions=1.0, interpolation="akima", blade_azimuths=None,
                         ks_hardness=30.0, check=True) -> NoiseHistory:
    """Compact-F1A noise of a rotor whose blade loads vary periodically in time.

    Args:
        Np_t, Tp_t: (steps, B, n) loads per unit span ON THE BLADE [N/m] over one revolution
            (e.g. the last revolution of a UVLM run), sampled uniformly in time: sample i when
            blade 1 is at azimuth ``first_sample_azimuth + 2 pi i/steps`` (from +y, in the sense
            of rotation). Blade index k as in ``blade_azimuths`` (default: blade k starts at
            2 pi k/B ahead of blade 1 in the sense of rotation).
        load_interpolation: "fourier" (default: spectral, exact derivative) or "akima".
        Other arguments as :func:`steady_rotor_noise`.
    Loads are periodic with one revolution, so the default ``obs_revolutions=1`` window is a
    whole period of the received signal.
    """
    if isinstance(rotor, Rotor):
        shape = np.shape(Np_t)
        if len(shape) != 3 or shape[1:] != (rotor.num_blades, rotor.num_stations) or shape[0] < 3:
            raise ValueError(
                f"Np_t must have shape (steps >= 3, {rotor.num_blades}, {rotor.num_stations}), got {shape}")
        _check_loads(Np_t, shape, "Np_t")
        _check_loads(Tp_t, shape, "Tp_t")
    if load_interpolation not in ("fourier", "akima"):
        raise ValueError(f"load_interpolation must be 'fourier' or 'akima', got {load_interpolation!r}")
    _scalar(first_sample_azimuth, "first_sample_azimuth")
    omega, v_inf, observer, az, tau, period = _prepare(
        rotor, omega, v_inf, observer, observer_moves_with_rotor, air, area_per_chord2,
        blade_azimuths, num_src_times, src_revolutions, num_obs_times, obs_revolutions,
        interpolation, ks_hardness)
    samples = fluid_loads_from_blade_loads(jnp.asarray(Np_t, dtype=jnp.float64),
                                           jnp.asarray(Tp_t, dtype=jnp.float64), THRUST_DIRECTION_X)
    loads, loads_dot = resample_periodic_loads(samples, omega, tau,
                                               jnp.asarray(first_sample_azimuth, dtype=jnp.float64),
                                               load_interpolation)
    return _rotor_noise(rotor, loads, loads_dot, omega, v_inf, observer, air,
                        jnp.asarray(area_per_chord2, dtype=jnp.float64), az, tau,
                        jnp.asarray(bool(observer_moves_with_rotor)), period=period,
                        num_obs_times=int(num_obs_times), interpolation=interpolation,
                        ks_hardness=float(ks_hardness), check=_check_mode(check))


def rotor_oaspl(rotor, Np, Tp, omega, v_inf, observer, air=Atmosphere(),
                observer_moves_with_rotor=True, area_per_chord2=NACA0012_AREA_PER_CHORD2, **kw):
    """OASPL [dB re 20 uPa] of :func:`steady_rotor_noise` (batched if observer is (M, 3))."""
    return oaspl(steady_rotor_noise(rotor, Np, Tp, omega, v_inf, observer, observer_moves_with_rotor,
                                    air, area_per_chord2, **kw))


def unsteady_rotor_oaspl(rotor, Np_t, Tp_t, omega, v_inf, observer, air=Atmosphere(),
                         observer_moves_with_rotor=True, area_per_chord2=NACA0012_AREA_PER_CHORD2,
                         **kw):
    """OASPL [dB re 20 uPa] of :func:`unsteady_rotor_noise` (batched if observer is (M, 3))."""
    return oaspl(unsteady_rotor_noise(rotor, Np_t, Tp_t, omega, v_inf, observer,
                                      observer_moves_with_rotor, air, area_per_chord2, **kw))


def observer_arc(radius, angles, plane="xy", centre=(0.0, 0.0, 0.0)):
    """(M, 3) observers on a circular arc [m] for directivity studies.

    ``angles`` [rad] are measured from the +x axis (the rotation axis, downstream) toward the
    second axis of ``plane`` ("xy" or "xz"); angle pi/2 is in the rotor plane.
    """
    a = jnp.asarray(angles, dtype=jnp.float64)
    zero = jnp.zeros_like(a)
    if plane == "xy":
        pts = jnp.stack([jnp.cos(a), jnp.sin(a), zero], axis=-1)
    elif plane == "xz":
        pts = jnp.stack([jnp.cos(a), zero, jnp.sin(a)], axis=-1)
    else:
        raise ValueError(f"plane must be 'xy' or 'xz', got {plane!r}")
    return radius * pts + jnp.asarray(centre)


def directivity(rotor, Np, Tp, omega, v_inf, observers, air=Atmosphere(), **kw):
    """OASPL [dB] at each of ``observers`` (M, 3) (one vmapped evaluation)."""
    return rotor_oaspl(rotor, Np, Tp, omega, v_inf, observers, air, **kw)


__all__ = [
    "NoiseHistory",
    "steady_rotor_noise",
    "unsteady_rotor_noise",
    "rotor_oaspl",
    "unsteady_rotor_oaspl",
    "resample_periodic_loads",
    "observer_arc",
    "directivity",
]
