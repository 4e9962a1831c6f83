"""Design sweeps without optimization: one vmapped evaluation of many designs (or operating
points), its batch sharded over the available JAX devices.

:func:`sharded_vmap` maps a per-item function over the leading axis of its arguments with
``jax.vmap`` inside ``jax.shard_map`` on a one-axis :class:`jax.sharding.Mesh`: each device
evaluates its own slice of the batch (on CPU the native BEMT root finder, an XLA FFI call,
runs once per device on its slice), and the batch is padded to a multiple of the device
count by repeating its last item (the padding is cut from the results). On one device it is
a plain ``jit(vmap(fn))``. A CPU has one device unless XLA is told otherwise before JAX
starts: ``XLA_FLAGS=--xla_force_host_platform_device_count=N`` splits it into N.

:func:`evaluate_designs` is the case's analysis (``proprotor_jax.problem.analyze``: efficiency,
thrust, torque, power, OASPL, curvature measures) of a batch of scaled design vectors.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from ..geometry import Design, rpm_to_omega
from ..problem import OUTPUT_NAMES, DesignProblem, acoustics_available, analyze
from ..settings import CaseSettings, CompileKey

#: name of the mesh axis the batch is split along
BATCH_AXIS = "batch"


def device_mesh(devices=None) -> Mesh:
    """A one-axis mesh (``BATCH_AXIS``) over ``devices`` (default: all of ``jax.devices()``)."""
    devices = jax.devices() if devices is None else list(devices)
    if not devices:
        raise ValueError("devices: need at least one device")
    return Mesh(np.array(devices), (BATCH_AXIS,))


def sharded_vmap(fn, *args, mesh: Mesh | None = None):
    """``vmap(fn)(*args)`` with the batch split over the devices of ``mesh``.

    Args:
        fn: maps one item (the arguments without their leading axis) to a pytree of arrays;
            traceable (jit, vmap).
        args: arrays with a common leading (batch) length n >= 1.
        mesh: a one-axis mesh (default :func:`device_mesh`).
    Returns:
        The pytree of fn's outputs with a leading axis n, as numpy arrays.
    """
    mesh = device_mesh() if mesh is None else mesh
    if len(mesh.axis_names) != 1:
        raise ValueError(f"mesh: need a one-axis mesh, got axes {mesh.axis_names}")
    arrays = [np.asarray(a) for a in args]
    if not arrays or any(a.ndim == 0 for a in arrays):
        raise ValueError("args: need at least one array, each with a leading batch axis")
    n = arrays[0].shape[0]
    if n < 1 or any(a.shape[0] != n for a in arrays):
        raise ValueError(f"args: need one batch length >= 1, got {[a.shape[0] for a in arrays]}")
    size = mesh.devices.size
    pad = (-n) % size
    if pad:  # repeat the last item: a valid input, unlike zeros (a zero rpm, a zero chord)
        arrays = [np.concatenate([a, np.repeat(a[-1:], pad, axis=0)]) for a in arrays]
    sharding = NamedSharding(mesh, PartitionSpec(mesh.axis_names[0]))
    placed = [jax.device_put(a, sharding) for a in arrays]
    out = _compiled(fn, mesh)(*placed)
    return jax.tree_util.tree_map(lambda a: np.asarray(a)[:n], out)


@functools.lru_cache(maxsize=32)
def _compiled(fn, mesh: Mesh):
    """jit of the sharded vmap of fn, one per (fn, mesh), so that repeated sweeps of one
    function reuse its compilation."""
    spec = PartitionSpec(mesh.axis_names[0])
    if mesh.devices.size == 1:
        return jax.jit(jax.vmap(fn))
    return jax.jit(jax.shard_map(jax.vmap(fn), mesh=mesh, in_specs=spec, out_specs=spec))


def evaluate_designs(case, xs, mesh: Mesh | None = None) -> dict:
    """The analysis of many designs of one case, sharded over the devices of ``mesh``.

    Args:
        case: CaseSettings, a DesignProblem (its settings) or a case name / config path.
        xs: (n, 1 + 2 n_cp) scaled design vectors (rpm, the n_cp chord and n_cp twist control
            points of the case's rotor, each scaled by the case's bounds to [0, 1]; values
            outside extrapolate the bounds linearly; 13 columns for the study).
        mesh: a one-axis mesh (default: every device).
    Returns:
        {name: (n,) array} of ``OUTPUT_NAMES`` (efficiency [-], thrust [N], torque [N m],
        power [W], oaspl [dB] (NaN where the acoustics package is absent), chord_curvature,
        twist_curvature) and rpm.
    """
    settings = _settings_of(case)
    xs = np.asarray(xs, dtype=np.float64)
    num_variables = 1 + 2 * settings.rotor.num_control_points
    if xs.ndim != 2 or xs.shape[1] != num_variables or not np.all(np.isfinite(xs)):
        raise ValueError(f"xs: need finite scaled design vectors of shape (n, {num_variables}), "
                         f"got shape {xs.shape}")
    out = sharded_vmap(_design_analysis(settings.compile_key()), xs, mesh=mesh)
    if not acoustics_available():
        out["oaspl"] = np.full(xs.shape[0], np.nan)
    return out


@functools.lru_cache(maxsize=32)
def _design_analysis(key: CompileKey):
    """x (1 + 2 n_cp,) -> outputs of one design (one function per compile key of the
    settings, so that _compiled's cache holds one compilation per model)."""
    settings = key.settings
    lower, span = (jnp.asarray(a) for a in physical_bounds(settings))
    cp_radii = jnp.asarray(settings.rotor.cp_radii)
    n = settings.rotor.num_control_points
    with_oaspl = acoustics_available()

    def one(x):
        p = lower + span * x
        design = Design(rpm_to_omega(p[0]), p[1:1 + n], p[1 + n:], cp_radii=cp_radii)
        out = analyze(design, settings, with_oaspl=with_oaspl)
        return dict({k: out[k] for k in OUTPUT_NAMES}, rpm=p[0])

    return one


def physical_bounds(settings: CaseSettings):
    """(lower, upper - lower) of the 1 + 2 n_cp physical design variables (rpm, chord control
    points [m], twist control points [rad]): the scaling of DesignProblem's x, without
    building (compiling) the problem. tests/test_sweeps.py checks it against DesignProblem."""
    n = settings.rotor.num_control_points
    lo = np.concatenate([[settings.rpm_bounds[0]], np.full(n, settings.chord_bounds[0]),
                         np.full(n, settings.twist_bounds[0])])
    hi = np.concatenate([[settings.rpm_bounds[1]], np.full(n, settings.chord_bounds[1]),
                         np.full(n, settings.twist_bounds[1])])
    return lo, hi - lo


def _settings_of(case) -> CaseSettings:
    if isinstance(case, CaseSettings):
        return case
    if isinstance(case, DesignProblem):
        return case.settings
    if isinstance(case, str):
        from ..problem import case_settings

        return case_settings(case)
    raise ValueError(f"case: need CaseSettings, a DesignProblem or a case name, got {type(case)}")
