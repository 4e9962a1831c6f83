"""Observer sets in a config: a list of points, or a table that names a standard set (an arc, a
hemisphere, a ground grid), expanded to its points when the config is read.

In TOML (rotor frame: x along the axis, downstream; lengths in m, angles in degrees)::

    noise_observers = [[4.3456, 2.2735, 2.7095], [0.0, 5.0, 0.0]]       # a list

    [acoustics.noise_observers]                                          # or a set
    kind = "arc"            # observer_arc: angles from +x toward the plane's second axis
    radius = 5.0
    angles_deg = [30.0, 60.0, 90.0, 120.0]
    plane = "xz"            # "xy" (default) or "xz"

    kind = "hemisphere"     # hemisphere_observers: radius, num_polar (7), num_azimuthal (24),
                            # side (+1 downstream / -1 upstream), centre ([0, 0, 0])
    kind = "ground_grid"    # ground_grid_observers: height, x_range, lateral_range,
                            # num_x (21), num_lateral (21), down_axis (2: ground at z = -height)

The expanded points are what the settings hold (and settings.json records): the compiled
functions and the resume checks see a list of points either way.
"""

from __future__ import annotations

import math

import numpy as np


class _Required:
    """The marker of a key without a default (its repr keeps generated docs reproducible)."""

    def __repr__(self) -> str:
        return "REQUIRED"


#: per kind: {key: (type, default or REQUIRED)}
REQUIRED = _Required()
SET_KEYS = {
    "arc": {"radius": (float, REQUIRED), "angles_deg": (list, REQUIRED), "plane": (str, "xy"),
            "centre": (list, [0.0, 0.0, 0.0])},
    "hemisphere": {"radius": (float, REQUIRED), "num_polar": (int, 7), "num_azimuthal": (int, 24),
                   "side": (int, 1), "centre": (list, [0.0, 0.0, 0.0])},
    "ground_grid": {"height": (float, REQUIRED), "x_range": (list, REQUIRED), "lateral_range": (list, REQUIRED),
                    "num_x": (int, 21), "num_lateral": (int, 21), "down_axis": (int, 2)},
}


def _typed(value, kind, key: str):
    if kind is float and isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
        return float(value)
    if kind is int and isinstance(value, int) and not isinstance(value, bool):
        return value
    if kind is list and isinstance(value, list) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value):
        return [float(v) for v in value]
    if kind is str and isinstance(value, str):
        return value
    what = {float: "finite number", int: "integer", list: "list of finite numbers", str: "string"}[kind]
    raise ValueError(f"{key} must be a {what}, got {value!r}")


def _points(kind: str, o: dict) -> np.ndarray:
    from .acoustics import ground_grid_observers, hemisphere_observers
    from .acoustics.rotor import observer_arc

    for name in ("centre", "x_range", "lateral_range"):
        expected = 3 if name == "centre" else 2
        if name in o and len(o[name]) != expected:
            raise ValueError(f"{name} must have {expected} entries, got {o[name]}")
    if kind == "arc":
        if not o["angles_deg"]:
            raise ValueError("angles_deg must not be empty")
        if not o["radius"] > 0:
            raise ValueError(f"radius must be > 0, got {o['radius']}")
        return np.asarray(observer_arc(o["radius"], np.deg2rad(o["angles_deg"]), o["plane"], o["centre"]))
    if kind == "hemisphere":
        for name in ("num_polar", "num_azimuthal"):
            if o[name] < 1:
                raise ValueError(f"{name} must be >= 1, got {o[name]}")
        return hemisphere_observers(o["radius"], o["num_polar"], o["num_azimuthal"], o["centre"], o["side"])[0]
    for name in ("num_x", "num_lateral"):
        if o[name] < 1:
            raise ValueError(f"{name} must be >= 1, got {o[name]}")
    return ground_grid_observers(o["height"], o["x_range"], o["lateral_range"], o["num_x"], o["num_lateral"],
                                 o["down_axis"])[0]


def observers_from_config(value, key: str) -> tuple:
    """The observers of a config entry ``key``: a list of [x, y, z] [m] (returned as tuples;
    the settings check them) or a table with ``kind`` "arc", "hemisphere" or "ground_grid"
    (module docstring), expanded to ((x, y, z), ...) [m].

    Raises:
        ValueError naming ``key`` (and the table's key): not a list or table, an unknown kind,
        an unknown or missing key, a wrong type, a value the set's generator refuses.
    """
    if isinstance(value, (list, tuple)):
        return tuple(tuple(o) if isinstance(o, list) else o for o in value)
    if not isinstance(value, dict):
        raise ValueError(f"{key} must be a list of [x, y, z] positions or a table with a kind "  # noqa: TRY004
                         f"({sorted(SET_KEYS)}), got {value!r}")
    kind = value.get("kind")
    if not isinstance(kind, str) or kind not in SET_KEYS:
        raise ValueError(f"{key}.kind must be one of {sorted(SET_KEYS)}, got {kind!r}")
    spec = SET_KEYS[kind]
    unknown = sorted(set(value) - set(spec) - {"kind"})
    if unknown:
        raise ValueError(f"{key}: unknown keys {unknown} for kind {kind!r} (known: {sorted(spec)})")
    missing = sorted(k for k, (_, default) in spec.items() if default is REQUIRED and k not in value)
    if missing:
        raise ValueError(f"{key}: missing keys {missing} for kind {kind!r}")
    options = {k: _typed(value[k], t, f"{key}.{k}") if k in value else default for k, (t, default) in spec.items()}
    try:
        points = _points(kind, options)
    except ValueError as exc:
        raise ValueError(f"{key}: {exc}") from exc
    return tuple(tuple(float(v) for v in p) for p in np.asarray(points, dtype=np.float64).reshape(-1, 3))


__all__ = ["observers_from_config", "SET_KEYS"]
