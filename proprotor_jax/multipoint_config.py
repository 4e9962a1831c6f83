"""Typed, validated configuration of a multi-point BEMT design study (a TOML config with
``[[operating_point]]`` entries; docs/howto.md, "A multi-point study").

Three frozen dataclasses, each validated on construction (ValueError naming the key):

* :class:`OperatingPoint`: one flight condition (speed, air), its own rpm design variable and
  optional collective pitch design variable, its thrust requirement, an optional helical tip
  Mach limit and optional observers (tonal OASPL, limited or only reported).
* :class:`ObjectiveTerm` and :class:`Objective`: efficiency, figure of merit or power at a named
  point, or a weighted sum of such terms.
* :class:`MultipointSettings`: the shared blade (``[rotor]``, ``[design]``), the points, the
  objective, the concavity forms, the BEMT corrections and the optimizer options.

:func:`read_multipoint_config` reads a file and names the file and the key in every error.

Compilation: :meth:`MultipointSettings.compile_key` holds only what the traced function reads
(the rotor, the stations, the concavity aggregation, and per point the flight speed, the air,
the observers, whether it has a collective variable and whether its OASPL is differentiated).
Names, descriptions, bounds, thrust and noise targets, the objective and the optimizer options
are applied on the host, so a sweep over objective weights compiles once.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np

from .atmosphere import isa_atmosphere
from .observer_sets import observers_from_config
from .settings import INCH, RotorConfig, read_toml

THRUST_KINDS = ("equal", "at_least")
OBJECTIVE_KINDS = ("efficiency", "figure_of_merit", "power")


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _check_bounds(value, key: str, positive: bool = False) -> tuple:
    """(lower, upper) floats of a two-number list with lower < upper; ValueError naming key."""
    if not (isinstance(value, (list, tuple)) and len(value) == 2 and all(_is_number(v) for v in value)):
        raise ValueError(f"{key} must be [lower, upper], two finite numbers, got {value!r}")
    lo, hi = float(value[0]), float(value[1])
    if not lo < hi:
        raise ValueError(f"{key}: bounds crossed or equal, lower {lo} must be < upper {hi}")
    if positive and not lo > 0:
        raise ValueError(f"{key}: lower bound must be > 0, got {lo}")
    return lo, hi


def _check_positive(value, key: str) -> None:
    if not (_is_number(value) and value > 0):
        raise ValueError(f"{key} must be a positive finite number, got {value!r}")


@dataclasses.dataclass(frozen=True)
class OperatingPoint:
    """One operating point of a multi-point study (SI units; rpm; degrees where named _deg).

    Fields:
        name: unique label (objective terms name it).
        v_inf: axial flight speed [m/s], >= 0 (0: hover), free stream toward +x (rotor frame).
        density [kg/m^3], speed_of_sound [m/s], viscosity [Pa s]: the air, each > 0 (a
            config may give ``altitude_m`` instead: the ISA troposphere's air there,
            :func:`~proprotor_jax.atmosphere.isa_atmosphere`).
        rpm_bounds: (lower, upper) [rev/min] of this point's rpm design variable, 0 < lower < upper.
        initial_rpm: start value [rev/min], within rpm_bounds.
        collective_bounds_deg: None (no collective variable: the blade's own twist) or
            (lower, upper) [deg] of a collective pitch added to every station's twist.
        initial_collective_deg: start value [deg] (0 without a collective variable).
        thrust_kind: "equal" (T = thrust_N) or "at_least" (T >= thrust_N).
        thrust_N: required thrust [N] > 0, or "baseline": the baseline blade's thrust at
            initial_rpm and zero collective, as the same model predicts it.
        tip_mach_limit: None or the limit of the helical tip Mach sqrt((Omega R)^2 + V^2) / c0.
        alpha_limit_deg: None or a stall margin: the KS max over stations of |section angle
            of attack| [deg] (rho = 10 / deg, at most ln(2 n) / 10 deg above the true max)
            must stay below it. Why: near stall the BEMT residual of a station can have several
            roots, and the solver's bracket switching between them makes the loads jump.
        observers: None or ((x, y, z), ...) [m], rotor frame at t = 0: the tonal OASPL
            (compact F1A of the BEMT loads; KS max over observers with noise_ks_rho [1/dB]) is
            reported, and limited when oaspl_limit_db is set.
        observer_moves_with_rotor: True: the observers move with the hub (wind tunnel);
            False: fixed in the air.
        oaspl_limit_db: None or the OASPL limit [dB]; needs observers.
        noise_ks_rho: KS parameter [1/dB] > 0 of the max over observers.
        description: free text.
    """

    name: str
    v_inf: float
    rpm_bounds: tuple
    initial_rpm: float
    thrust_kind: str
    thrust_N: float | str
    density: float = 1.225
    speed_of_sound: float = 340.294
    viscosity: float = 1.7894e-5
    collective_bounds_deg: tuple | None = None
    initial_collective_deg: float = 0.0
    tip_mach_limit: float | None = None
    alpha_limit_deg: float | None = None
    observers: tuple | None = None
    observer_moves_with_rotor: bool = True
    oaspl_limit_db: float | None = None
    noise_ks_rho: float = 10.0
    description: str = ""

    KEYS = ("name", "v_inf", "density", "speed_of_sound", "viscosity", "rpm_bounds", "initial_rpm",
            "collective_bounds_deg", "initial_collective_deg", "thrust_kind", "thrust_N",
            "tip_mach_limit", "alpha_limit_deg", "observers", "observer_moves_with_rotor", "oaspl_limit_db",
            "noise_ks_rho", "description")
    REQUIRED = ("name", "v_inf", "rpm_bounds", "initial_rpm", "thrust_kind", "thrust_N")

    def __post_init__(self):
        if not (isinstance(self.name, str) and self.name):
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")
        if not isinstance(self.description, str):
            raise ValueError(f"description must be a string, got {self.description!r}")  # noqa: TRY004
        if not (_is_number(self.v_inf) and self.v_inf >= 0):
            raise ValueError(f"v_inf must be a finite number >= 0 [m/s] (0: hover), got {self.v_inf!r}")
        for key in ("density", "speed_of_sound", "viscosity", "noise_ks_rho"):
            _check_positive(getattr(self, key), key)
        if not self.v_inf < self.speed_of_sound:
            raise ValueError(f"v_inf ({self.v_inf} m/s) must be subsonic (< speed_of_sound)")
        lo, hi = _check_bounds(self.rpm_bounds, "rpm_bounds", positive=True)
        if not (_is_number(self.initial_rpm) and lo <= self.initial_rpm <= hi):
            raise ValueError(f"initial_rpm must be a number within rpm_bounds {[lo, hi]}, got {self.initial_rpm!r}")
        if self.collective_bounds_deg is not None:
            clo, chi = _check_bounds(self.collective_bounds_deg, "collective_bounds_deg")
            if not (_is_number(self.initial_collective_deg) and clo <= self.initial_collective_deg <= chi):
                raise ValueError(f"initial_collective_deg must be within collective_bounds_deg "
                                 f"{[clo, chi]}, got {self.initial_collective_deg!r}")
        elif self.initial_collective_deg != 0.0:
            raise ValueError("initial_collective_deg needs collective_bounds_deg (a collective variable)")
        if self.thrust_kind not in THRUST_KINDS:
            raise ValueError(f"thrust_kind must be one of {THRUST_KINDS}, got {self.thrust_kind!r}")
        if not (self.thrust_N == "baseline" or (_is_number(self.thrust_N) and self.thrust_N > 0)):
            raise ValueError(f"thrust_N must be a thrust > 0 [N] or \"baseline\", got {self.thrust_N!r}")
        if self.tip_mach_limit is not None and not (_is_number(self.tip_mach_limit) and 0 < self.tip_mach_limit < 1):
            raise ValueError(f"tip_mach_limit must be a number in (0, 1), got {self.tip_mach_limit!r}")
        if self.alpha_limit_deg is not None and not (_is_number(self.alpha_limit_deg) and 0 < self.alpha_limit_deg < 90):
            raise ValueError(f"alpha_limit_deg must be a number in (0, 90) [deg], got {self.alpha_limit_deg!r}")
        if not isinstance(self.observer_moves_with_rotor, bool):
            raise ValueError(f"observer_moves_with_rotor must be true or false, "  # noqa: TRY004
                             f"got {self.observer_moves_with_rotor!r}")
        self._check_observers()

    def _check_observers(self):
        obs = self.observers
        if obs is not None and not (isinstance(obs, tuple) and obs and all(
                isinstance(o, tuple) and len(o) == 3 and all(_is_number(v) for v in o) for o in obs)):
            raise ValueError(f"observers must be a non-empty list of [x, y, z] positions [m], got {obs!r}")
        if self.oaspl_limit_db is not None:
            if not _is_number(self.oaspl_limit_db):
                raise ValueError(f"oaspl_limit_db must be a finite number [dB], got {self.oaspl_limit_db!r}")
            if obs is None:
                raise ValueError("oaspl_limit_db needs observers")

    @property
    def has_collective(self) -> bool:
        return self.collective_bounds_deg is not None

    @property
    def oaspl_constrained(self) -> bool:
        return self.oaspl_limit_db is not None

    def physics_key(self) -> tuple:
        """What the traced function reads of this point (see the module docstring)."""
        return (self.v_inf, self.density, self.speed_of_sound, self.viscosity, self.observers,
                self.observer_moves_with_rotor, self.noise_ks_rho, self.has_collective,
                self.oaspl_constrained, self.alpha_limit_deg is not None)

    def check_observers_outside_disk(self, tip_radius: float) -> None:
        """ValueError naming ``observers`` when one lies inside the rotor disk (within
        1e-3 R_tip of the rotation plane and no farther than R_tip from the axis), where the
        compact source model is singular."""
        for k, (x, y, z) in enumerate(self.observers or ()):
            if abs(x) <= 1e-3 * tip_radius and math.hypot(y, z) <= tip_radius:
                raise ValueError(f"observers[{k}] = {[x, y, z]} lies inside the rotor disk "
                                 f"(|x| <= 1e-3 R_tip, sqrt(y^2 + z^2) <= R_tip = {tip_radius} m)")


@dataclasses.dataclass(frozen=True)
class ObjectiveTerm:
    """One term of the objective: ``kind`` ("efficiency" (propulsive, needs v_inf > 0),
    "figure_of_merit" T^1.5 / (sqrt(2 rho A) P), or "power" [W]) at the operating point named
    ``point``, times ``weight`` (>= 0), divided by ``reference`` (> 0; its unit is the term's:
    -, -, W). Efficiency and figure of merit are maximized, power minimized."""

    kind: str
    point: str
    weight: float = 1.0
    reference: float = 1.0

    KEYS = ("kind", "point", "weight", "reference")

    def __post_init__(self):
        if self.kind not in OBJECTIVE_KINDS:
            raise ValueError(f"kind must be one of {OBJECTIVE_KINDS}, got {self.kind!r}")
        if not (isinstance(self.point, str) and self.point):
            raise ValueError(f"point must name an operating point, got {self.point!r}")
        if not (_is_number(self.weight) and self.weight >= 0):
            raise ValueError(f"weight must be a finite number >= 0, got {self.weight!r}")
        _check_positive(self.reference, "reference")


@dataclasses.dataclass(frozen=True)
class Objective:
    """The minimized objective f = sum_i weight_i s_i q_i / reference_i over ``terms``, with
    s = -1 for efficiency and figure of merit (maximized) and +1 for power. ``kind`` is
    "weighted" for a sum, else the one term's kind."""

    kind: str
    terms: tuple

    def __post_init__(self):
        if not (self.terms and all(isinstance(t, ObjectiveTerm) for t in self.terms)):
            raise ValueError("terms must be a non-empty tuple of ObjectiveTerm")
        if self.kind != "weighted" and (len(self.terms) != 1 or self.terms[0].kind != self.kind):
            raise ValueError(f"kind {self.kind!r} needs exactly one term of that kind")
        if not sum(t.weight for t in self.terms) > 0:
            raise ValueError("weight: at least one objective term needs a weight > 0")

    def with_weights(self, weights) -> "Objective":
        """The same terms with new weights (>= 0 each, one per term, not all 0)."""
        if len(weights) != len(self.terms):
            raise ValueError(f"weights: need {len(self.terms)}, got {len(weights)}")
        return Objective(self.kind, tuple(dataclasses.replace(t, weight=float(w))
                                          for t, w in zip(self.terms, weights)))


#: MultipointSettings fields the compiled function reads (the rest are host-only)
TRACED_FIELDS = ("rotor", "num_stations", "mach_correction", "ks_rho", "ks_side")


@dataclasses.dataclass(frozen=True)
class MultipointSettings:
    """A multi-point BEMT design study: shared blade, operating points, objective.

    Fields (SI; twist bounds in degrees):
        name, description: labels.
        rotor: the shared blade's :class:`~proprotor_jax.settings.RotorConfig`.
        num_stations: BEMT stations (>= 3).
        chord_bounds [m], twist_bounds_deg [deg]: box of every chord and twist control point.
        points: tuple of :class:`OperatingPoint`, unique names.
        objective: :class:`Objective`.
        concavity: add the concavity constraints (chord concave down, twist concave up).
        concavity_form: "ks" (one KS row per curve) or "stations" (one row per interior station).
        ks_rho: KS parameter on the normalized curvatures; ks_side "conservative" or "permissive"
            (as in :class:`~proprotor_jax.settings.CaseSettings`).
        mach_correction: Prandtl-Glauert in the BEMT.
        method ("slsqp" or "auglag"), maxiter, stationarity_tol, feasibility_tol: the
            optimizer's options.

    Raises ValueError naming the key: bounds crossed, duplicate point names, an objective
    term naming a missing point, efficiency at a hover point, an observer inside the disk.
    """

    rotor: RotorConfig
    points: tuple
    objective: Objective
    name: str = "multipoint"
    description: str = ""
    num_stations: int = 20
    chord_bounds: tuple = (1.0 * INCH, 5.0 * INCH)
    twist_bounds_deg: tuple = (5.0, 85.0)
    concavity: bool = False
    concavity_form: str = "ks"
    ks_rho: float = 100.0
    ks_side: str = "conservative"
    mach_correction: bool = False
    method: str = "slsqp"
    maxiter: int = 300
    stationarity_tol: float = 1e-6
    feasibility_tol: float = 1e-8

    def __post_init__(self):
        if not isinstance(self.rotor, RotorConfig):
            raise ValueError(f"rotor must be a RotorConfig, got {type(self.rotor)}")  # noqa: TRY004
        if self.rotor.precone_deg != 0:
            raise ValueError("rotor.precone_deg must be 0 (the acoustics has no coned blades)")
        if isinstance(self.num_stations, bool) or not isinstance(self.num_stations, int) or self.num_stations < 3:
            raise ValueError(f"num_stations must be an integer >= 3, got {self.num_stations!r}")
        _check_bounds(self.chord_bounds, "chord_bounds", positive=True)
        _check_bounds(self.twist_bounds_deg, "twist_bounds_deg")
        for key in ("concavity", "mach_correction"):
            if not isinstance(getattr(self, key), bool):
                raise ValueError(f"{key} must be true or false, got {getattr(self, key)!r}")  # noqa: TRY004
        if self.concavity_form not in ("ks", "stations"):
            raise ValueError(f"concavity_form must be 'ks' or 'stations', got {self.concavity_form!r}")
        if self.ks_side not in ("conservative", "permissive"):
            raise ValueError(f"ks_side must be 'conservative' or 'permissive', got {self.ks_side!r}")
        _check_positive(self.ks_rho, "ks_rho")
        if self.method not in ("slsqp", "auglag"):
            raise ValueError(f"method must be 'slsqp' or 'auglag', got {self.method!r}")
        _check_positive(self.stationarity_tol, "stationarity_tol")
        _check_positive(self.feasibility_tol, "feasibility_tol")
        self._check_points()

    def _check_points(self):
        if not (self.points and all(isinstance(p, OperatingPoint) for p in self.points)):
            raise ValueError("operating_point: give at least one [[operating_point]]")
        names = [p.name for p in self.points]
        if len(set(names)) != len(names):
            raise ValueError(f"operating_point.name: names must be unique, got {names}")
        for k, p in enumerate(self.points):
            try:
                p.check_observers_outside_disk(self.rotor.tip_radius)
            except ValueError as exc:
                raise ValueError(f"operating_point[{k}].{exc}") from exc
        if not isinstance(self.objective, Objective):
            raise ValueError(f"objective must be an Objective, got {type(self.objective)}")  # noqa: TRY004
        for k, term in enumerate(self.objective.terms):
            key = "objective.point" if self.objective.kind != "weighted" else f"objective.term[{k}].point"
            if term.point not in names:
                raise ValueError(f"{key}: no operating point named {term.point!r} (points: {names})")
            if term.kind == "efficiency" and self.point(term.point).v_inf == 0:
                raise ValueError(f"{key}: efficiency needs a flight speed, but point {term.point!r} "
                                 "is a hover point (v_inf = 0); use figure_of_merit or power there")

    def point(self, name: str) -> OperatingPoint:
        """The operating point called ``name``; ValueError if there is none."""
        for p in self.points:
            if p.name == name:
                return p
        raise ValueError(f"point: no operating point named {name!r}")

    @property
    def twist_bounds(self) -> tuple:
        """(lower, upper) [rad]."""
        return tuple(float(v) for v in np.deg2rad(self.twist_bounds_deg))

    def compile_key(self) -> tuple:
        """Hashable: the fields the compiled function reads (see the module docstring)."""
        return tuple(getattr(self, f) for f in TRACED_FIELDS) + tuple(p.physics_key() for p in self.points)

    def replace(self, **changes) -> "MultipointSettings":
        return dataclasses.replace(self, **changes)


# ---- reading a TOML config ----------------------------------------------------------------

SECTIONS = ("case", "rotor", "design", "constraints", "corrections", "operating_point", "objective",
            "optimizer")
SECTION_KEYS = {
    "case": {"name": str, "description": str, "model": str},
    "design": {"num_stations": int, "chord_bounds": list, "twist_bounds_deg": list},
    "constraints": {"concavity": bool, "concavity_form": str, "ks_rho": float, "ks_side": str},
    "corrections": {"mach_correction": bool},
    "optimizer": {"method": str, "maxiter": int, "stationarity_tol": float, "feasibility_tol": float},
}
POINT_TYPES = {"name": str, "v_inf": float, "altitude_m": float, "density": float, "speed_of_sound": float,
               "viscosity": float, "rpm_bounds": list, "initial_rpm": float,
               "collective_bounds_deg": list, "initial_collective_deg": float, "thrust_kind": str,
               "thrust_N": (float, str), "tip_mach_limit": float, "alpha_limit_deg": float, "observers": (list, dict),
               "observer_moves_with_rotor": bool, "oaspl_limit_db": float, "noise_ks_rho": float,
               "description": str}
TERM_TYPES = {"kind": str, "point": str, "weight": float, "reference": float}


def _check_type(value, expected, key: str):
    """value converted (int -> float where a float is expected); ValueError naming key."""
    kinds = expected if isinstance(expected, tuple) else (expected,)
    for kind in kinds:
        if kind is float and _is_number(value):
            return float(value)
        if kind is int and isinstance(value, int) and not isinstance(value, bool):
            return value
        if kind in (str, bool, list, dict) and isinstance(value, kind):
            return value
    names = " or ".join(k.__name__ for k in kinds)
    raise ValueError(f"{key} must be a {names}, got {value!r}")


def _typed_table(table, types: dict, where: str) -> dict:
    """The entries of a TOML table checked against ``types``; ValueError naming where.key."""
    if not isinstance(table, dict):
        raise ValueError(f"{where} must be a table")  # noqa: TRY004
    unknown = sorted(set(table) - set(types))
    if unknown:
        raise ValueError(f"{where}: unknown keys {unknown} (known: {sorted(types)})")
    return {k: _check_type(v, types[k], f"{where}.{k}") for k, v in table.items()}


def _operating_point(table, k: int) -> OperatingPoint:
    where = f"operating_point[{k}]"
    values = _typed_table(table, POINT_TYPES, where)
    missing = [key for key in OperatingPoint.REQUIRED if key not in values]
    if missing:
        raise ValueError(f"{where}: missing keys {missing}")
    if "altitude_m" in values:  # ISA air instead of explicit air
        given = [k for k in ("density", "speed_of_sound", "viscosity") if k in values]
        if given:
            raise ValueError(f"{where}.altitude_m: give the ISA altitude or the air ({given}), not both")
        try:
            air = isa_atmosphere(values.pop("altitude_m"))
        except ValueError as exc:
            raise ValueError(f"{where}.altitude_m: {exc}") from exc
        values.update(density=float(air.density), speed_of_sound=float(air.speed_of_sound),
                      viscosity=float(air.viscosity))
    for key in ("rpm_bounds", "collective_bounds_deg"):
        if key in values:
            values[key] = tuple(values[key])
    if "observers" in values:  # a list or a set (arc, hemisphere, ground grid)
        values["observers"] = observers_from_config(values["observers"], f"{where}.observers")
    try:
        return OperatingPoint(**values)
    except ValueError as exc:
        raise ValueError(f"{where}.{exc}") from exc


def _objective(table) -> Objective:
    if not isinstance(table, dict):
        raise ValueError("objective must be an [objective] table")  # noqa: TRY004
    kind = _check_type(table.get("kind"), str, "objective.kind")
    if kind == "weighted":
        unknown = sorted(set(table) - {"kind", "term"})
        if unknown:
            raise ValueError(f"objective: unknown keys {unknown} (a weighted objective: kind, [[objective.term]])")
        rows = table.get("term")
        if not (isinstance(rows, list) and rows):
            raise ValueError("objective.term: a weighted objective needs [[objective.term]] entries")
        terms = []
        for k, row in enumerate(rows):
            values = _typed_table(row, TERM_TYPES, f"objective.term[{k}]")
            missing = [key for key in ("kind", "point", "weight", "reference") if key not in values]
            if missing:
                raise ValueError(f"objective.term[{k}]: missing keys {missing}")
            try:
                terms.append(ObjectiveTerm(**values))
            except ValueError as exc:
                raise ValueError(f"objective.term[{k}].{exc}") from exc
        return Objective("weighted", tuple(terms))
    if kind not in OBJECTIVE_KINDS:
        raise ValueError(f"objective.kind must be one of {OBJECTIVE_KINDS + ('weighted',)}, got {kind!r}")
    values = _typed_table(table, TERM_TYPES, "objective")
    if "point" not in values:
        raise ValueError("objective: missing key point")
    try:
        return Objective(kind, (ObjectiveTerm(**values),))
    except ValueError as exc:
        raise ValueError(f"objective.{exc}") from exc


def _settings_from_data(data: dict, folder: pathlib.Path) -> MultipointSettings:
    unknown = sorted(set(data) - set(SECTIONS))
    if unknown:
        raise ValueError(f"unknown sections {unknown} (known: {list(SECTIONS)})")
    for key in ("rotor", "operating_point", "objective"):
        if key not in data:
            raise ValueError(f"missing section [{key}]" if key != "operating_point"
                             else "operating_point: give at least one [[operating_point]]")
    flat = {}
    for section, types in SECTION_KEYS.items():
        flat.update(_typed_table(data.get(section, {}), types, section))
    if flat.pop("model", "bemt") != "bemt":
        raise ValueError("case.model must be 'bemt' (the multi-point problem runs the BEMT)")
    for key in ("chord_bounds", "twist_bounds_deg"):
        if key in flat:
            flat[key] = _check_bounds(flat[key], f"design.{key}")
    rows = data["operating_point"]
    if not isinstance(rows, list):
        raise ValueError("operating_point must be an array of tables, [[operating_point]]")  # noqa: TRY004
    points = tuple(_operating_point(row, k) for k, row in enumerate(rows))
    rotor = RotorConfig.from_mapping(data["rotor"], folder)
    return MultipointSettings(rotor=rotor, points=points, objective=_objective(data["objective"]), **flat)


def read_multipoint_config(path) -> MultipointSettings:
    """The :class:`MultipointSettings` of the TOML config at ``path`` (the polar path relative
    to the file). Nothing is compiled.

    Raises:
        ValueError: "config '<path>': <key>: <what is wrong>" for a missing file, invalid TOML,
            an unknown section or key, a wrong type, crossed bounds, an unknown thrust kind, an
            objective naming a missing point, efficiency at a hover point, an observer inside
            the rotor disk, or any other failed check.
    """
    path = pathlib.Path(path)
    data = read_toml(path)
    try:
        return _settings_from_data(data, path.parent)
    except ValueError as exc:
        raise ValueError(f"config {str(path)!r}: {exc}") from exc


__all__ = ["MultipointSettings", "Objective", "ObjectiveTerm", "OperatingPoint", "read_multipoint_config"]
