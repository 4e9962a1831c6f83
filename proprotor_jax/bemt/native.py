"""Optional native CPU root finder for the BEMT inflow angles (an XLA FFI target).

The source is ``_bemt_root.cc`` next to this module, built on first use by
:func:`proprotor_jax.native_build.build_library`. It finds phi* of every station in one call
(bracket, subdivision and Brent refinement, the residual of residual.py in double precision);
the derivatives still come from the JAX residual by the implicit function theorem
(root.solve_stations), so only the forward root finding changes.

Why: the pure-JAX root finding is a chain of small dependent XLA computations (bracket loop,
subdivision, Newton loop), each dominated by per-operation overhead on CPU; one native call
does the same work in a few microseconds. See experiments/benchmarks/bemt.py.

Used when the library builds and loads, the rotor has one shared Polar (not one per station)
with at most 64 Reynolds rows (either rule between them), and ``PROPROTOR_JAX_NATIVE`` is not 0; otherwise root.py runs
its JAX path (same roots to round-off: tests/test_bemt_native.py).
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from ..airfoil import Polar
from ..native_build import NativeLibrary, num_threads
from . import corrections

_SOURCE = Path(__file__).with_name("_bemt_root.cc")
TARGET = "proprotor_bemt_solve"
COLUMNS = 11
_TIP_MODES = {corrections.NO_LOSS: 0, corrections.TIP_ONLY: 1, corrections.TIP_HUB: 2}

_LIBRARY = NativeLibrary(_SOURCE, "bemt_root", {TARGET: "ProprotorBemtSolve"})


def available() -> bool:
    """True when the native root finder is built and registered (builds it on first call)."""
    return _LIBRARY.available()


def unavailable_reason() -> str | None:
    return _LIBRARY.unavailable_reason()


def supports(inp) -> bool:
    """Whether the native path handles these station inputs (static checks only)."""
    polar = inp.rotor.polar
    return isinstance(polar, Polar) and polar.num_reynolds <= 64 and available()


def station_table(inp, cfg):
    """(n, 11) per-station inputs of the native residual (see _bemt_root.cc), each computed
    with the same JAX expressions residual.evaluate uses, and cut from differentiation."""
    from .residual import uninduced_speed

    rotor, air = inp.rotor, inp.air
    r, chord = rotor.radii, rotor.chord
    w0 = uninduced_speed(inp)
    reynolds = air.density * w0 * chord / air.viscosity
    if cfg.reynolds is not None:
        ok = reynolds > 0
        ratio = cfg.reynolds.reference_reynolds / jnp.where(ok, reynolds, 1.0)
        cd_factor = jnp.where(ok, ratio**cfg.reynolds.exponent, 1.0)
    else:
        cd_factor = jnp.ones_like(r)
    mach = w0 / air.speed_of_sound * inp.mach_factor
    pg_divisor = jnp.sqrt(jnp.maximum(1.0 - mach**2, 1e-12))
    half_b = 0.5 * rotor.num_blades
    tip_c = half_b * (rotor.tip_radius / r - 1.0)
    has_hub = rotor.hub_radius > 0
    rh = jnp.where(has_hub, rotor.hub_radius, 1.0)
    hub_c = half_b * (r / rh - 1.0)
    theta = rotor.twist + inp.pitch
    n = r.shape[0]
    cols = [r, chord, theta, inp.vx, inp.vy, reynolds, cd_factor, pg_divisor, tip_c, hub_c,
            jnp.broadcast_to(has_hub.astype(r.dtype), (n,))]
    return jax.lax.stop_gradient(jnp.stack([jnp.broadcast_to(c, (n,)) for c in cols], axis=1))


def _call(stations, alpha, coefficients, log10_reynolds, slope_coefficients, attrs):
    shape = jax.ShapeDtypeStruct(stations.shape[:-1] + (2,), stations.dtype)
    return jax.ffi.ffi_call(TARGET, shape, vmap_method="sequential")(
        stations, alpha, coefficients, log10_reynolds, slope_coefficients, **attrs)


def _batched_call(attrs):
    """The FFI call with a vmap rule: stations are independent, so a batch of station tables
    against one polar is one call on the stacked rows (B * n, 11)."""

    @jax.custom_batching.custom_vmap
    def call(stations, alpha, coefficients, log10_reynolds, slope_coefficients):
        return _call(stations, alpha, coefficients, log10_reynolds, slope_coefficients, attrs)

    @call.def_vmap
    def _rule(axis_size, in_batched, stations, alpha, coefficients, log10_reynolds, slope_coefficients):
        s_b, *table_b = in_batched
        tables = (alpha, coefficients, log10_reynolds, slope_coefficients)
        if any(table_b):  # a batch of polars: one call per member
            out = jax.lax.map(lambda a: call(*a), (
                stations if s_b else jnp.broadcast_to(stations, (axis_size,) + stations.shape),
                *(t if b else jnp.broadcast_to(t, (axis_size,) + t.shape)
                  for t, b in zip(tables, table_b))))
            return out, True
        flat = stations.reshape((-1, COLUMNS))
        out = call(flat, *tables)
        return out.reshape(stations.shape[:-1] + (2,)), True

    return call


def solve_phi(cfg, inp):
    """(phi (n,) [rad], found (n,) bool) of every station from the native root finder."""
    if not available():  # also registers the FFI target before the first call is traced
        raise RuntimeError(f"the native BEMT root finder is unavailable: {unavailable_reason()}")
    polar = inp.rotor.polar
    attrs = dict(num_blades=np.int64(inp.rotor.num_blades), turbine=np.int64(bool(cfg.turbine)),
                 tip_mode=np.int64(_TIP_MODES[cfg.tip]), bracket_points=np.int64(cfg.bracket_points),
                 subdivisions=np.int64(cfg.subdivisions), iterations=np.int64(cfg.iterations),
                 threads=np.int64(num_threads()),
                 tensor=np.int64(polar.reynolds_slope_coefficients is not None))
    # the "pchip" rule reads no slope table: the value table stands in for the argument
    slopes = polar.coefficients if polar.reynolds_slope_coefficients is None else polar.reynolds_slope_coefficients
    out = _batched_call(attrs)(station_table(inp, cfg), polar.alpha, polar.coefficients,
                               polar.log10_reynolds, slopes)
    return out[:, 0], out[:, 1] > 0.5


__all__ = ["available", "unavailable_reason", "supports", "solve_phi", "station_table"]
