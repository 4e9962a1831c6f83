"""Sweep files: what a study varies around one case, read from TOML into typed, frozen objects.

A sweep file names a base config (a single-point case or a multi-point study) and what varies;
every combination is one task, one optimization with its own folder. Sections (unknown
sections and keys are an error):

``[sweep]``
    ``base`` (required): the config, a path relative to the sweep file or a case name of
    ``experiments/`` ("case1"); ``name`` (default: the file's stem); ``description``;
    ``combine``: "grid" (default, every combination of the ``[vary]`` lists) or "zip" (the
    lists side by side, all of one length).
``[settings]``
    settings fixed for every task (e.g. ``maxiter = 100``), over the base config: the keys of
    :mod:`proprotor_jax.sweeps.bases` (CaseSettings fields for a case; for a multi-point
    study its own fields, ``objective.weights`` and ``<point>.<field>``).
``[vary]``
    the same keys, each with a non-empty list of values (``oaspl_reduction_db = [8.0,
    12.0]``; a tuple setting takes a list of lists: ``rpm_bounds = [[3000.0, 9000.0], [4000.0,
    9000.0]]``, ``objective.weights = [[0.9, 0.1], [0.5, 0.5]]``).
``[starts]``
    start points of the optimizer in the scaled design box [0, 1]^N (N: the length of the
    base's design vector; for a case 1 + 2 n_cp, rpm and the n_cp chord and n_cp twist control
    points, each scaled by its bounds, 13 for the study; for a multi-point study also an rpm
    and a collective per point where it has them): ``random`` seeded uniform points (``seed``, default 0) in
    ``[low, high]^N`` (default [0, 1]), ``points`` listed points,
    ``include_initial`` (default false) the case's initial design first. Without ``[starts]``
    every task starts from the case's initial design.

Tasks are the ``[vary]`` combinations (outer) times the starts (inner), named ``t<index>``
with the varied values and the start appended (``t003_oaspl_reduction_db-16``,
``t002_start2``). Values of the settings are checked when a task runs (a value the settings
reject makes that task fail, recorded, while the others go on); the file's structure, its
key names and the start points are checked here: ValueError naming the file and the key.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import pathlib
import re

import numpy as np

from ..problem import experiments_dir
from ..settings import json_compatible, read_toml
from .bases import PATH_FIELDS, SweepBase, read_base

_SECTIONS = {
    "sweep": ("base", "name", "description", "combine"),
    "settings": None,  # settings of the base config (proprotor_jax.sweeps.bases)
    "vary": None,
    "starts": ("random", "seed", "low", "high", "points", "include_initial"),
}


@dataclasses.dataclass(frozen=True)
class StartPoints:
    """Where the optimizer starts: ``random`` seeded uniform points in
    ``[low, high]^num_variables``, then the listed ``points`` (each ``num_variables`` scaled
    values in [0, 1]), after the case's initial design where ``include_initial``.
    ``num_variables`` is the length of the base case's design vector (1 + 2 n_cp)."""

    random: int = 0
    seed: int = 0
    low: float = 0.0
    high: float = 1.0
    points: tuple = ()
    include_initial: bool = False
    num_variables: int | None = None

    def resolve(self) -> tuple:
        """The start points in order: None for the case's initial design, else a tuple of
        ``num_variables`` floats. The random points depend only on (random, seed, low, high,
        num_variables). ValueError when random points are asked for without num_variables."""
        if self.random and self.num_variables is None:
            raise ValueError("starts: random start points need num_variables (the design vector's length)")
        rng = np.random.default_rng(self.seed)
        drawn = rng.uniform(self.low, self.high, size=(self.random, self.num_variables or 0))
        starts = [None] if self.include_initial else []
        starts += [tuple(float(v) for v in row) for row in drawn]
        return tuple(starts) + tuple(self.points)


@dataclasses.dataclass(frozen=True)
class SweepTask:
    """One optimization of a sweep.

    Fields: index (position in the sweep), name (its folder's name), overrides (setting key
    -> value over the base config, the fixed ``[settings]`` and this task's varied
    values), varied (the ``[vary]`` values of this task, in the file's key order), start (index
    of its start point, None without ``[starts]``) and x0 (the scaled start point, None for the
    case's initial design).
    """

    index: int
    name: str
    overrides: tuple  # ((field, value), ...)
    varied: tuple  # ((field, value), ...)
    start: int | None = None
    x0: tuple | None = None

    def as_json(self) -> dict:
        """The task as JSON-compatible values (task.json; compared on --resume)."""
        return json_compatible({"index": self.index, "name": self.name,
                                "overrides": dict(self.overrides), "varied": dict(self.varied),
                                "start": self.start, "x0": self.x0})


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A sweep file, read and checked (:meth:`from_toml`).

    Fields: path (the sweep file), name, description, base (the resolved config path),
    settings (fixed overrides), vary ((key, values) pairs), combine ("grid" or "zip"), starts
    (StartPoints, or None: every task starts at the base's initial design) and base_kind
    ("case" or "multipoint").
    """

    path: str
    name: str
    base: str
    description: str = ""
    settings: tuple = ()
    vary: tuple = ()
    combine: str = "grid"
    starts: StartPoints | None = None
    base_kind: str = "case"

    def __post_init__(self):
        where = f"sweep {self.path!r}"
        if self.combine not in ("grid", "zip"):
            raise ValueError(f"{where}: sweep.combine must be 'grid' or 'zip', got {self.combine!r}")
        if not self.vary and self.starts is None:
            raise ValueError(f"{where}: nothing varies: give [vary] values or [starts]")
        if self.combine == "zip" and len({len(v) for _, v in self.vary}) > 1:
            lengths = {k: len(v) for k, v in self.vary}
            raise ValueError(f"{where}: vary: with combine = 'zip' every list needs one length, "
                             f"got {lengths}")
        if self.starts is not None and not self.starts.resolve():
            raise ValueError(f"{where}: starts: no start points (random = 0 and no points)")

    @classmethod
    def from_toml(cls, path) -> SweepSpec:
        """Read and check a sweep file (ValueError naming the file and the key)."""
        path = pathlib.Path(path)
        where = f"sweep {str(path)!r}"
        data = read_toml(path, kind="sweep")
        head = data.get("sweep", {})
        if not isinstance(head, dict) or "base" not in head:
            raise ValueError(f"{where}: sweep.base is required (a case config path or case name)")
        base = _resolve_base(head["base"], path, where)
        for section in ("settings", "vary"):
            if isinstance(data.get(section), dict):
                data[section] = _dotted(data[section])
        _check_layout(data, where, base)
        for key in ("name", "description", "combine"):
            if key in head and not isinstance(head[key], str):
                raise ValueError(f"{where}: sweep.{key} must be a string, got {head[key]!r}")
        settings = tuple((k, _setting_value(v, k, "settings", path, base))
                         for k, v in data.get("settings", {}).items())
        vary = []
        for key, values in data.get("vary", {}).items():
            if not isinstance(values, list) or not values:
                raise ValueError(f"{where}: vary.{key} must be a non-empty list of values, "
                                 f"got {values!r}")
            vary.append((key, tuple(_setting_value(v, key, "vary", path, base) for v in values)))
        overlap = sorted({k for k, _ in settings} & {k for k, _ in vary})
        if overlap:
            raise ValueError(f"{where}: {overlap} both fixed in [settings] and varied in [vary]")
        starts = _read_starts(data["starts"], where, base.num_variables) if "starts" in data else None
        return cls(path=str(path), name=head.get("name", path.stem), base=base.path,
                   description=head.get("description", ""), settings=settings, vary=tuple(vary),
                   combine=head.get("combine", "grid"), starts=starts, base_kind=base.kind)

    def tasks(self) -> tuple:
        """Every task of the sweep (SweepTask), in order: combinations outer, starts inner."""
        keys = [k for k, _ in self.vary]
        lists = [v for _, v in self.vary]
        combos = list(zip(*lists) if self.combine == "zip" else itertools.product(*lists))
        starts = self.starts.resolve() if self.starts is not None else (None,)
        tasks = []
        for combo in combos:
            varied = tuple(zip(keys, combo))
            for j, x0 in enumerate(starts):
                index = len(tasks)
                parts = [f"t{index:03d}"] + [f"{k}-{_label(v, k in PATH_FIELDS)}" for k, v in varied]
                if self.starts is not None:
                    parts.append(f"start{j}")
                tasks.append(SweepTask(index=index, name=_safe("_".join(parts)),
                                       overrides=self.settings + varied, varied=varied,
                                       start=None if self.starts is None else j, x0=x0))
        return tuple(tasks)


def _dotted(table: dict, prefix: str = "") -> dict:
    """A TOML table with its dotted keys (nested tables: ``hover.thrust_N = ...``) as flat
    "a.b" keys."""
    flat = {}
    for key, value in table.items():
        if isinstance(value, dict):
            flat.update(_dotted(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def _check_layout(data: dict, where: str, base: SweepBase) -> None:
    unknown = sorted(set(data) - set(_SECTIONS))
    if unknown:
        raise ValueError(f"{where}: unknown sections or keys {unknown} (sections: {list(_SECTIONS)})")
    settable = base.key_kinds
    for section, allowed in _SECTIONS.items():
        if section not in data:
            continue
        if not isinstance(data[section], dict):
            # ValueError throughout: the CLI reports those as input errors (exit 2)
            raise ValueError(f"{where}: {section} must be a [{section}] table")  # noqa: TRY004
        keys = set(data[section])
        if allowed is None:
            bad = sorted(keys - set(settable))
            if bad:
                what = ("CaseSettings fields" if base.kind == "case" else
                        "settings of the multi-point study: its fields, objective.weights and "
                        "<point>.<field>")
                raise ValueError(f"{where}: {section}: {bad} are not settings a sweep may set "
                                 f"({what}, other than {list(base.fixed_keys())}); "
                                 f"known: {sorted(settable)}")
        elif keys - set(allowed):
            raise ValueError(f"{where}: {section}: unknown keys {sorted(keys - set(allowed))} "
                             f"(known: {list(allowed)})")


def _resolve_base(base, path: pathlib.Path, where: str) -> SweepBase:
    """The base config: a path (with a suffix) relative to the sweep file, or (in a source
    checkout) a case name of experiments/; read once here so that a broken base config fails
    before any task runs, naming its file."""
    if not isinstance(base, str) or not base:
        raise ValueError(f"{where}: sweep.base must be a config path or case name, got {base!r}")
    p = pathlib.Path(base)
    candidate = (path.parent / p).resolve() if p.suffix else experiments_dir() / f"{base}.toml"
    if not candidate.is_file():
        raise ValueError(f"{where}: sweep.base: no config at {str(candidate)!r}")
    return read_base(candidate)


def _setting_value(value, key: str, section: str, path: pathlib.Path, base: SweepBase):
    """A TOML value as a settings value, checked against the key's kind (ValueError
    naming the file and key): arrays as (nested) tuples for the tuple fields, numbers for the
    float fields, design paths resolved relative to the sweep file. The value's range is the
    settings' own check, when the task runs."""
    where = f"sweep {str(path)!r}: {section}.{key}"
    kind = base.key_kinds[key]  # "float | None" is "float": None has no TOML spelling
    if kind == "tuple":
        if not isinstance(value, list):
            what = "a list of lists, one per task" if section == "vary" else "a list"
            raise ValueError(f"{where}: a tuple setting; give {what}, got {value!r}")
        return _as_tuple(value, where)
    expected = {"float": (int, float), "int": (int,), "bool": (bool,), "str": (str,)}[kind]
    if isinstance(value, bool) != (kind == "bool") or not isinstance(value, expected):
        raise ValueError(f"{where}: a {kind} setting, got {value!r}")
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{where}: {value} is not finite")
    if base.kind == "case" and key in PATH_FIELDS and value != "baseline":
        p = pathlib.Path(value)
        return str(p if p.is_absolute() else (path.parent / p).resolve())
    return value


def _as_tuple(value, where: str):
    if isinstance(value, list):
        return tuple(_as_tuple(v, where) for v in value)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{where}: tuple settings hold finite numbers, got {value!r}")
    return float(value)


def _read_starts(table: dict, where: str, num_variables: int) -> StartPoints:
    def number(key, default, kind):
        v = table.get(key, default)
        if isinstance(v, bool) or not isinstance(v, kind):
            what = "an integer" if kind is int else "a number"
            raise ValueError(f"{where}: starts.{key} must be {what}, got {v!r}")  # noqa: TRY004
        return v

    random, seed = number("random", 0, int), number("seed", 0, int)
    low, high = float(number("low", 0.0, (int, float))), float(number("high", 1.0, (int, float)))
    if random < 0:
        raise ValueError(f"{where}: starts.random must be >= 0, got {random}")
    if not 0.0 <= low < high <= 1.0:
        raise ValueError(f"{where}: starts.low, starts.high must satisfy 0 <= low < high <= 1, "
                         f"got {low}, {high}")
    include = table.get("include_initial", False)
    if not isinstance(include, bool):
        raise ValueError(f"{where}: starts.include_initial must be true or false, "  # noqa: TRY004
                         f"got {include!r}")
    raw = table.get("points", [])
    if not isinstance(raw, list):
        raise ValueError(f"{where}: starts.points must be a list of points, "  # noqa: TRY004
                         f"got {raw!r}")
    points = []
    for i, p in enumerate(raw):
        ok = (isinstance(p, list) and len(p) == num_variables and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and 0.0 <= v <= 1.0 for v in p))
        if not ok:
            raise ValueError(f"{where}: starts.points[{i}] must be {num_variables} numbers in "
                             f"[0, 1] (the scaled design vector), got {p!r}")
        points.append(tuple(float(v) for v in p))
    return StartPoints(random=random, seed=seed, low=low, high=high, points=tuple(points),
                       include_initial=include, num_variables=num_variables)


def _label(value, is_path: bool = False) -> str:
    """A value as it appears in a task's name; a design file by its name (a results folder's
    result.json by its folder: "case1"), not its whole path."""
    if is_path and isinstance(value, str) and value != "baseline":
        path = pathlib.Path(value)
        return path.parent.name if path.name == "result.json" else path.stem
    if isinstance(value, tuple):
        return "-".join(_label(v) for v in value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _safe(name: str) -> str:
    """A folder name: letters, digits and ``._-`` only."""
    return re.sub(r"[^A-Za-z0-9._-]+", "-", name)
