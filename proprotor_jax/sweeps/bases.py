"""The base config of a sweep: a single-point case or a multi-point study, what a sweep file may
set on it, and the settings of one task.

A sweep sets values over its base config by key. What the keys are depends on the base:

- a single-point case (a config with one ``[operating_point]`` table): the fields of
  :class:`~proprotor_jax.settings.CaseSettings` other than ``name`` and ``rotor``
  (``thrust_target``, ``oaspl_reduction_db``, ``initial_design``, ...);
- a multi-point study (``[[operating_point]]`` tables): the fields of
  :class:`~proprotor_jax.multipoint_config.MultipointSettings` other than ``name``, ``rotor``,
  ``points`` and ``objective`` (``num_stations``, ``maxiter``, ...); ``objective.weights``, one
  weight per objective term in the config's order (a Pareto front is a sweep of it); and
  ``<point>.<field>`` for a field of an operating point called ``<point>``
  (``hover.thrust_N``, ``cruise.oaspl_limit_db``, ``hover.rpm_bounds``). In TOML these are
  dotted keys (``hover.thrust_N = [120.0, 147.1]``).

Each key has a kind ("float", "int", "bool", "str", "tuple"); the sweep file's values are
checked against it when the file is read, their ranges by the settings' own checks when a task
runs (a task whose value is rejected fails, recorded, and the others go on).
"""

from __future__ import annotations

import dataclasses
import pathlib

from ..multipoint_config import MultipointSettings, OperatingPoint, read_multipoint_config
from ..multipoint_model import variable_names
from ..multipoint_run import is_multipoint_config
from ..problem import case_settings
from ..settings import CaseSettings

#: settings a sweep may not set: the name identifies the case (result.json "case"); the rotor
#: is the base config's [rotor] table; a multi-point study's points and objective are set
#: through their own keys (``<point>.<field>``, ``objective.weights``)
FIXED_FIELDS = ("name", "rotor")
MULTIPOINT_FIXED_FIELDS = FIXED_FIELDS + ("points", "objective")
#: operating-point fields a sweep may not set: the name identifies the point; the observers
#: are a list of positions or an observer set, not one value
POINT_FIXED_FIELDS = ("name", "observers")
#: settings whose string values are paths (resolved relative to the sweep file)
PATH_FIELDS = ("initial_design", "reference_design")
#: the multi-point key of the objective's weights
WEIGHTS_KEY = "objective.weights"


def _kind(field: dataclasses.Field) -> str:
    """A dataclass field's kind: the first type of its annotation ("float | None" -> "float")."""
    spelled = field.type if isinstance(field.type, str) else getattr(field.type, "__name__", str(field.type))
    return spelled.split(" | ")[0]


@dataclasses.dataclass(frozen=True)
class SweepBase:
    """The base config of a sweep, read and checked.

    Fields: path (the config, resolved), kind ("case" or "multipoint"), keys (key -> kind:
    what ``[settings]`` and ``[vary]`` may set), num_variables (the length of the design
    vector: the start points' dimension).
    """

    path: str
    kind: str
    keys: tuple  # ((key, kind), ...)
    num_variables: int

    @property
    def key_kinds(self) -> dict:
        return dict(self.keys)

    def fixed_keys(self) -> tuple:
        """Keys a sweep may not set (named in the error message of a sweep file that does)."""
        return FIXED_FIELDS if self.kind == "case" else MULTIPOINT_FIXED_FIELDS

    def task_settings(self, overrides):
        """The settings of a task: the base config with ``overrides`` ((key, value) pairs)
        applied. ValueError naming the key for a value the settings reject."""
        overrides = dict(overrides)
        if self.kind == "case":
            return case_settings(self.path, **overrides)
        return multipoint_task_settings(read_multipoint_config(self.path), overrides)


def read_base(path) -> SweepBase:
    """The :class:`SweepBase` of the config at ``path`` (read once, so that a broken base
    fails before any task runs, naming its file)."""
    path = pathlib.Path(path)
    if is_multipoint_config(path):
        settings = read_multipoint_config(path)
        return SweepBase(str(path), "multipoint", tuple(multipoint_keys(settings).items()),
                         len(variable_names(settings)))
    settings = CaseSettings.from_toml(path)
    keys = {f.name: _kind(f) for f in dataclasses.fields(CaseSettings) if f.name not in FIXED_FIELDS}
    return SweepBase(str(path), "case", tuple(keys.items()), 1 + 2 * settings.rotor.num_control_points)


def multipoint_keys(settings: MultipointSettings) -> dict:
    """{key: kind} of what a sweep may set on the multi-point study ``settings``."""
    keys = {f.name: _kind(f) for f in dataclasses.fields(MultipointSettings)
            if f.name not in MULTIPOINT_FIXED_FIELDS}
    keys[WEIGHTS_KEY] = "tuple"
    for point in settings.points:
        keys.update({f"{point.name}.{f.name}": _kind(f) for f in dataclasses.fields(OperatingPoint)
                     if f.name not in POINT_FIXED_FIELDS})
    return keys


def multipoint_task_settings(settings: MultipointSettings, overrides: dict) -> MultipointSettings:
    """``settings`` with ``overrides`` ({key: value}, keys of :func:`multipoint_keys`)
    applied; ValueError naming the key for an unknown key or a value the settings reject."""
    points = {p.name: p for p in settings.points}
    top, objective = {}, settings.objective
    for key, value in overrides.items():
        try:
            if key == WEIGHTS_KEY:
                objective = objective.with_weights(value)
            elif "." in key:
                name, field = key.split(".", 1)
                if name not in points or field in POINT_FIXED_FIELDS:
                    raise ValueError(f"not a setting of an operating point (points: {list(points)})")
                points[name] = dataclasses.replace(points[name], **{field: value})
            else:
                top[key] = value
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{key}: {exc}") from exc
    return settings.replace(points=tuple(points.values()), objective=objective, **top)


__all__ = ["SweepBase", "read_base", "multipoint_keys", "multipoint_task_settings", "FIXED_FIELDS",
           "MULTIPOINT_FIXED_FIELDS", "POINT_FIXED_FIELDS", "PATH_FIELDS", "WEIGHTS_KEY"]
