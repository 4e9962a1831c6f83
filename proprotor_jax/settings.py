"""Case settings: everything about a design study that is fixed while the optimizer runs.

A :class:`CaseSettings` is a frozen, hashable dataclass (static under ``jit``): the rotor
(:class:`RotorConfig`: blades, radii, airfoil polar, control-point placement, baseline
design), the model choice, the operating point, the air, the constraint switches, the
microphone and the solver discretizations. The design (what is differentiated) lives
separately in the design vector.

``from_toml`` reads a TOML config (see ``experiments/case1.toml`` for every key with its unit
and docs/howto.md for the ``[rotor]`` section); unknown keys are an error so that a typo cannot
be ignored, and every error names the config file and the key.

Compilation: :meth:`CaseSettings.model_key` is the part of the settings that the compiled
functions depend on; the others (:data:`HOST_FIELDS`: labels, design sources, targets applied
on the host, optimizer options) can change without a recompilation.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
import pathlib
import tomllib
from importlib import resources

import numpy as np

from .airfoil import CAMBER_POINTS, REYNOLDS_INTERPOLATIONS, Polar, naca4_camber, naca4_mean_line
from .geometry import (
    BASELINE_CHORD,
    BASELINE_RPM,
    CONTROL_POINT_FRACTIONS,
    GEOMETRIC_PITCH,
    HUB_RADIUS,
    NUM_BLADES,
    TIP_RADIUS,
    Design,
    default_stations,
    rpm_to_omega,
)
from .io.rotor_tables import camber_line, is_section_polar_file, section_polar
from .observer_sets import observers_from_config
from .sections import station_section
from .validation import check_count

INCH = 0.0254

#: Study microphone, rotor frame, metres (docs/theory.md §1): (14.2572, 7.4590, 8.8894) R_tip.
STUDY_MICROPHONE = (4.3456, 2.2735, 2.7095)

#: Noise metrics of the acoustic constraint (see CaseSettings.noise_metric).
NOISE_METRICS = ("tonal_oaspl", "total_oaspl", "total_dba")


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _number_tuple(value, key: str) -> tuple:
    if not (isinstance(value, (list, tuple)) and all(_is_number(v) for v in value)):
        raise ValueError(f"{key} must be a list of finite numbers, got {value!r}")
    return tuple(float(v) for v in value)


@functools.lru_cache(maxsize=64)
def load_polar(path: str, digest: str | None = None, reynolds_interpolation: str = "pchip") -> Polar:
    """The :class:`~proprotor_jax.Polar` of a polar file, read once per (path, ``digest``): a
    ``.csv`` in long format (``alpha_deg, Re, CL, CD``; :meth:`Polar.from_csv`) or with the
    columns ``Alpha, Cl, Cd`` (degrees, one Reynolds number, FLOWUnsteady's section polars:
    :func:`proprotor_jax.io.rotor_tables.section_polar`, extended to +-180 deg), or a
    CCBlade-format file in degrees (:meth:`Polar.from_file`). ``digest`` (the file's SHA-256)
    only keys the cache, so that an edited file is read again. ``reynolds_interpolation``: the
    rule between the Reynolds rows of a long-format table (:class:`~proprotor_jax.Polar`; the
    single-Reynolds formats have none). ValueError naming the path when it is missing or does
    not parse."""
    if path.lower().endswith(".csv"):
        if is_section_polar_file(path):
            return section_polar(path, digest)
        return Polar.from_csv(path, reynolds_interpolation=reynolds_interpolation)
    return Polar.from_file(path, angle_unit="deg")


def read_toml(path, kind: str = "config") -> dict:
    """The tables of the TOML file at ``path`` (a case or multi-point config, a sweep file).

    Raises:
        ValueError: "<kind>: no file at '<path>'" or "<kind> '<path>': not valid TOML: ...".
    """
    path = pathlib.Path(path)
    if not path.is_file():
        raise ValueError(f"{kind}: no file at {str(path)!r}")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{kind} {str(path)!r}: not valid TOML: {exc}") from exc


def file_digest(path: str) -> str:
    """SHA-256 (hex) of a file's bytes."""
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


def _packaged_study_polar() -> str:
    return str(resources.files("proprotor_jax").joinpath("data/naca0012_neuralfoil_360.csv"))


@dataclasses.dataclass(frozen=True)
class SectionConfig:
    """One airfoil section of a rotor: what a ``[[rotor.section]]`` entry of a config gives.

    Fields:
        fraction: the section's radius as a fraction of the tip radius, r / R_tip (the
            convention of ``control_point_fractions``; not FLOWUnsteady's span position
            (r - R_hub) / (R_tip - R_hub)), in [R_hub / R_tip, 1].
        polar: path of the section's polar file (absolute once read from a config), a format
            :func:`load_polar` reads.
        contour: None, or the path of an airfoil coordinate file (x/c, y/c from the trailing
            edge over the upper surface to the leading edge and back;
            :func:`proprotor_jax.io.rotor_tables.camber_line`) giving the lattice's camber line.

    The SHA-256 of the files (``polar_sha256``, ``contour_sha256``, computed at construction)
    stand for them in comparisons and hashes: the paths do not (compare=False), so the same
    tables at another path share a compilation and an edited file does not.
    Raises ValueError naming the field for a missing file, a file that does not parse or a
    fraction that is not a number.
    """

    fraction: float
    polar: str = dataclasses.field(compare=False)
    contour: str | None = dataclasses.field(default=None, compare=False)
    polar_sha256: str = dataclasses.field(init=False, default="")
    contour_sha256: str | None = dataclasses.field(init=False, default=None)

    KEYS = ("fraction", "polar", "contour")

    def __post_init__(self):
        if not _is_number(self.fraction):
            raise ValueError(f"fraction must be a finite number (r / R_tip), got {self.fraction!r}")
        for name in ("polar", "contour"):
            path = getattr(self, name)
            if name == "contour" and path is None:
                continue
            if not isinstance(path, str) or not pathlib.Path(path).is_file():
                raise ValueError(f"{name}: no {name} file at {path!r}")
        object.__setattr__(self, "polar_sha256", file_digest(self.polar))
        if self.contour is not None:
            object.__setattr__(self, "contour_sha256", file_digest(self.contour))
        # parse both now (cached), so that a file that does not parse is named with its key
        # when the config is read, not at the first evaluation
        for name, read in (("polar", self.polar_table), ("contour", self.camber_line)):
            if getattr(self, name) is not None:
                try:
                    read()
                except ValueError as exc:
                    raise ValueError(f"{name}: {exc}") from exc

    def polar_table(self) -> Polar:
        """The section's :class:`~proprotor_jax.Polar` (read once per content)."""
        return load_polar(self.polar, self.polar_sha256)

    def camber_line(self) -> np.ndarray:
        """(CAMBER_POINTS,) the contour's mean camber line (heights / chord at equally spaced
        chord fractions); ValueError where the section has no contour."""
        if self.contour is None:
            raise ValueError("contour: this section has none")
        return camber_line(self.contour)

    @classmethod
    def from_mapping(cls, table, folder: pathlib.Path) -> "SectionConfig":
        """A section from one ``[[rotor.section]]`` table; paths relative to ``folder``.
        ValueError naming the key: unknown or missing key, wrong type, missing file."""
        if not isinstance(table, dict):
            raise ValueError("must be a table with keys fraction, polar[, contour]")  # noqa: TRY004
        unknown = sorted(set(table) - set(cls.KEYS))
        if unknown:
            raise ValueError(f"unknown keys {unknown} (known: {list(cls.KEYS)})")
        missing = [k for k in ("fraction", "polar") if k not in table]
        if missing:
            raise ValueError(f"missing keys {missing}")
        paths = {}
        for key in ("polar", "contour"):
            if key not in table:
                continue
            if not isinstance(table[key], str) or not table[key]:
                raise ValueError(f"{key} must be a path (a string), got {table[key]!r}")
            path = pathlib.Path(table[key])
            paths[key] = str(path if path.is_absolute() else (folder / path).resolve())
        fraction = table["fraction"]
        if not _is_number(fraction):
            raise ValueError(f"fraction must be a finite number (r / R_tip), got {fraction!r}")
        return cls(float(fraction), **paths)


def _station_sections(rotor: "RotorConfig", num_stations: int):
    """(polars, camber (n, K) or None) of the analysis stations of a sectioned rotor."""
    return _cached_station_sections(rotor.sections, rotor.hub_radius, rotor.tip_radius, num_stations)


@functools.lru_cache(maxsize=32)
def _cached_station_sections(sections: tuple, hub: float, tip: float, num_stations: int):
    fractions = [s.fraction for s in sections]
    polars = [s.polar_table() for s in sections]
    with_contour = sections[0].contour is not None
    camber = np.stack([s.camber_line() for s in sections]) if with_contour else None
    out = [station_section(fractions, polars, float(r / tip), camber, name=f"r/R={r / tip:.3f}")
           for r in default_stations(num_stations, hub, tip)]
    station_polars = tuple(p for p, _ in out)
    lines = np.stack([c for _, c in out]) if with_contour else None
    # stations that all share one polar are a one-polar rotor: the vectorized lookup (and the
    # native BEMT root finder) apply, and the values are those of the `polar` key's rotor
    if all(p is station_polars[0] for p in station_polars):
        return station_polars[0], lines
    return station_polars, lines


@dataclasses.dataclass(frozen=True)
class RotorConfig:
    """The rotor of a case: what the ``[rotor]`` section of a config describes (SI units).

    Fields:
        num_blades: B >= 1.
        tip_radius, hub_radius: [m], 0 <= hub < tip.
        precone_deg: blade precone [deg] (BEMT; the lattice needs 0).
        polar: path of the airfoil polar file of every station (absolute once read from a
            config, where it is relative to the config file): a format :func:`load_polar`
            reads; None where ``sections`` are given (the default: the study's polar, filled
            in at construction when ``sections`` is None).
        control_point_fractions: (n_cp,) radii r / R_tip of the chord and twist control
            points (the same for both curves), strictly increasing, within the blade
            (hub / tip <= r / R_tip <= 1); n_cp >= 2 sets the design vector's length 1 + 2 n_cp.
        reference_chord: [m] > 0, the chord that normalizes the chord-curvature constraint
            (c'' R_tip^2 / reference_chord).
        baseline_chord_cp: (n_cp,) chord control points [m] of the baseline design.
        baseline_twist_cp_deg: (n_cp,) twist control points [deg] of the baseline, or None
            where ``baseline_pitch`` gives them.
        baseline_pitch: geometric pitch P [m] of the baseline: twist_cp = atan(P / (2 pi r_cp))
            [rad]; None where ``baseline_twist_cp_deg`` gives them. Exactly one of the two.
        camber: the sections' mean camber line for the vortex lattice, a NACA 4-digit
            designation (``"naca4412"``: :func:`~proprotor_jax.airfoil.naca4_mean_line`, the
            same line at every station), or None (the default): flat sections. A config's
            symmetric designation (``"naca0012"``) reads as None. The BEMT does not use it
            (its polar's lift already has the section's camber); the lattice's lift comes
            from the camber surface, the polar giving its section drag and stall limit only
            (:mod:`proprotor_jax.uvlm.corrections`).
        sections: None, or a tuple of :class:`SectionConfig` (>= 1, fractions strictly
            increasing, on the blade) instead of ``polar``: the polar of a station at r /
            R_tip = f is interpolated linearly in r between the two sections around f (the
            nearest one beyond their range; :mod:`proprotor_jax.sections`), for the BEMT and
            the lattice alike. With contours (all sections or none) they give the lattice's
            camber lines, interpolated likewise; ``camber`` must then be None.
        reynolds_interpolation: the rule between the Reynolds rows of ``polar``, ``"pchip"``
            (the default) or ``"tensor"`` (C1 in the angle of attack as well; the "pchip" rule
            leaves kinks in cl(alpha) on which optimizers stall: :class:`~proprotor_jax.Polar`).

    The baseline's rpm is the case's ``initial_rpm``. Frozen and hashable (part of the
    compile-cache key of the case). Construction validates (ValueError naming the field);
    :meth:`from_mapping` reads a config's ``[rotor]`` table.

    The default instance is the reference study's 24-inch propeller (docs/studies.md), the
    rotor of a config without a ``[rotor]`` section and of ``CaseSettings()``; its polar is the
    package's copy of experiments/data/naca0012_neuralfoil_360.csv.
    """

    num_blades: int = NUM_BLADES
    tip_radius: float = TIP_RADIUS
    hub_radius: float = HUB_RADIUS
    precone_deg: float = 0.0
    polar: str | None = None
    control_point_fractions: tuple = CONTROL_POINT_FRACTIONS
    reference_chord: float = BASELINE_CHORD
    baseline_chord_cp: tuple = (BASELINE_CHORD,) * len(CONTROL_POINT_FRACTIONS)
    baseline_twist_cp_deg: tuple | None = None
    baseline_pitch: float | None = GEOMETRIC_PITCH
    camber: str | None = None
    sections: tuple | None = None
    reynolds_interpolation: str = "pchip"

    #: the keys of a config's [rotor] table (and of its [rotor.baseline] sub-table)
    KEYS = ("num_blades", "tip_radius", "hub_radius", "precone_deg", "polar",
            "control_point_fractions", "num_control_points", "reference_chord", "camber", "baseline", "section",
            "reynolds_interpolation")
    BASELINE_KEYS = ("chord_cp", "twist_cp_deg", "pitch")

    def __post_init__(self):
        if isinstance(self.num_blades, bool) or not isinstance(self.num_blades, int) or self.num_blades < 1:
            raise ValueError(f"num_blades must be an integer >= 1, got {self.num_blades!r}")
        for name in ("tip_radius", "reference_chord"):
            v = getattr(self, name)
            if not (_is_number(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number [m], got {v!r}")
        if not (_is_number(self.hub_radius) and self.hub_radius >= 0):
            raise ValueError(f"hub_radius must be a finite number >= 0 [m], got {self.hub_radius!r}")
        if not self.hub_radius < self.tip_radius:
            raise ValueError(f"hub_radius ({self.hub_radius} m) must be < tip_radius ({self.tip_radius} m)")
        if not (_is_number(self.precone_deg) and abs(self.precone_deg) < 90):
            raise ValueError(f"precone_deg must be a finite number in (-90, 90) [deg], got {self.precone_deg!r}")
        if self.reynolds_interpolation not in REYNOLDS_INTERPOLATIONS:
            raise ValueError(f"reynolds_interpolation must be one of {REYNOLDS_INTERPOLATIONS}, got "
                             f"{self.reynolds_interpolation!r}")
        self._check_polar_and_sections()
        f = _number_tuple(self.control_point_fractions, "control_point_fractions")
        if len(f) < 2 or not all(b > a for a, b in zip(f, f[1:])):
            raise ValueError(f"control_point_fractions must be >= 2 strictly increasing r / R_tip, got {f}")
        lowest = self.hub_radius / self.tip_radius
        if f[0] < lowest - 1e-12 or f[-1] > 1.0 + 1e-12:
            raise ValueError(f"control_point_fractions must lie on the blade, hub_radius / tip_radius = "
                             f"{lowest:.6g} <= r / R_tip <= 1, got {f}")
        chord = _number_tuple(self.baseline_chord_cp, "baseline.chord_cp")
        if len(chord) != len(f) or not all(c > 0 for c in chord):
            raise ValueError(f"baseline.chord_cp must be {len(f)} chords > 0 [m] (one per control point), "
                             f"got {chord}")
        if (self.baseline_twist_cp_deg is None) == (self.baseline_pitch is None):
            raise ValueError("baseline: give exactly one of twist_cp_deg (a list) and pitch [m]")
        if self.baseline_twist_cp_deg is not None:
            twist = _number_tuple(self.baseline_twist_cp_deg, "baseline.twist_cp_deg")
            if len(twist) != len(f):
                raise ValueError(f"baseline.twist_cp_deg must have {len(f)} entries (one per control "
                                 f"point), got {twist}")
        elif not (_is_number(self.baseline_pitch) and self.baseline_pitch > 0):
            raise ValueError(f"baseline.pitch must be a positive finite number [m], got {self.baseline_pitch!r}")
        if self.camber is not None:
            if not isinstance(self.camber, str) or self.camber != self.camber.strip().lower():
                raise ValueError(f"camber must be None or a lower-case NACA 4-digit designation such as "
                                 f"'naca4412', got {self.camber!r}")
            try:
                naca4_camber(self.camber)
            except ValueError as exc:
                raise ValueError(f"camber: {exc}") from exc

    def _check_polar_and_sections(self):
        if self.sections is None:
            if self.polar is None:  # the default rotor's: the study's polar
                object.__setattr__(self, "polar", _packaged_study_polar())
            if not isinstance(self.polar, str) or not pathlib.Path(self.polar).is_file():
                raise ValueError(f"polar: no polar file at {self.polar!r}")
            return
        if self.polar is not None:
            raise ValueError("polar and section are mutually exclusive: give one polar for every "
                             "station or [[rotor.section]] entries, not both")
        sections = self.sections
        if not (isinstance(sections, tuple) and len(sections) >= 1
                and all(isinstance(x, SectionConfig) for x in sections)):
            raise ValueError(f"section must be a tuple of >= 1 SectionConfig ([[rotor.section]] "
                             f"entries), got {sections!r}")
        f = [x.fraction for x in sections]
        if not all(b > a for a, b in zip(f, f[1:])):
            raise ValueError(f"section: fractions must be strictly increasing r / R_tip, got {f}")
        lowest = self.hub_radius / self.tip_radius
        if f[0] < lowest - 1e-12 or f[-1] > 1.0 + 1e-12:
            raise ValueError(f"section: fractions must lie on the blade, hub_radius / tip_radius = "
                             f"{lowest:.6g} <= r / R_tip <= 1, got {f}")
        contours = [x.contour is not None for x in sections]
        if any(contours) and not all(contours):
            k = contours.index(False)
            raise ValueError(f"section[{k}].contour: give a contour for every section or for none")
        if all(contours) and self.camber is not None:
            raise ValueError("camber and section contours are mutually exclusive: the contours "
                             "give the camber lines")

    @property
    def num_control_points(self) -> int:
        return len(self.control_point_fractions)

    @property
    def cp_radii(self) -> np.ndarray:
        """(n_cp,) control-point radii [m]."""
        return self.tip_radius * np.asarray(self.control_point_fractions)

    @property
    def precone(self) -> float:
        """Precone [rad]."""
        return float(np.deg2rad(self.precone_deg))

    def polar_table(self) -> Polar:
        """The :class:`~proprotor_jax.Polar` of ``polar`` (read once per path). ValueError for
        a sectioned rotor (``sections``), whose polars are per station (:meth:`station_polars`)."""
        if self.sections is not None:
            raise ValueError("polar: this rotor has sections, one polar per station (station_polars)")
        return load_polar(self.polar, reynolds_interpolation=self.reynolds_interpolation)

    def station_polars(self, num_stations: int):
        """The polar of the rotor's ``num_stations`` analysis stations (the design's stations,
        :func:`proprotor_jax.geometry.default_stations` between hub and tip): one
        :class:`~proprotor_jax.Polar` shared by all (``polar``, or sections whose stations all
        get one polar), else a tuple with one per station, interpolated between the sections.
        Built once per (sections' content, stations)."""
        if self.sections is None:
            return self.polar_table()
        return _station_sections(self, num_stations)[0]

    def camber_lines(self, num_stations: int):
        """(num_stations, CAMBER_POINTS) mean camber lines (heights / chord at equally spaced
        chord fractions, ``pj.uvlm.simulate(camber=...)``) at the analysis stations: the
        sections' contours interpolated in r, or ``camber``'s NACA line at every station; None
        for flat sections (neither)."""
        if self.sections is not None and self.sections[0].contour is not None:
            return _station_sections(self, num_stations)[1]
        if self.camber is None:
            return None
        return np.tile(naca4_mean_line(self.camber, CAMBER_POINTS), (num_stations, 1))

    def baseline_design(self, rpm: float) -> Design:
        """The baseline design at ``rpm`` [rev/min] on this rotor's control points."""
        cp_radii = self.cp_radii
        if self.baseline_pitch is not None:
            twist = np.arctan(self.baseline_pitch / (2.0 * np.pi * cp_radii))
        else:
            twist = np.deg2rad(np.asarray(self.baseline_twist_cp_deg))
        return Design(rpm_to_omega(rpm), np.asarray(self.baseline_chord_cp), twist, cp_radii)

    def to_json(self) -> dict:
        """The fields as JSON values (lists for tuples), as settings.json stores them."""
        return json_compatible(dataclasses.asdict(self))

    @classmethod
    def from_mapping(cls, table, folder: pathlib.Path) -> "RotorConfig":
        """The rotor of a config's ``[rotor]`` table; ``polar`` (or each ``[[rotor.section]]``'s
        ``polar`` and ``contour``) is resolved relative to ``folder`` (the config's folder).
        ValueError naming ``rotor.<key>`` (``rotor.section[k].<key>``): unknown key, wrong
        type, missing key or file, both or neither of ``polar`` and ``section``, a failed check."""
        if not isinstance(table, dict):
            raise ValueError("rotor must be a [rotor] table")  # noqa: TRY004
        unknown = sorted(set(table) - set(cls.KEYS))
        if unknown:
            raise ValueError(f"unknown keys in [rotor]: {unknown} (known: {list(cls.KEYS)})")
        required = ("num_blades", "tip_radius", "hub_radius", "control_point_fractions",
                    "reference_chord", "baseline")
        missing = [k for k in required if k not in table]
        if missing:
            raise ValueError(f"rotor: missing keys {missing}")
        baseline = table["baseline"]
        if not isinstance(baseline, dict):
            raise ValueError("rotor.baseline must be a [rotor.baseline] table")  # noqa: TRY004
        unknown = sorted(set(baseline) - set(cls.BASELINE_KEYS))
        if unknown:
            raise ValueError(f"unknown keys in [rotor.baseline]: {unknown} (known: {list(cls.BASELINE_KEYS)})")
        if "chord_cp" not in baseline:
            raise ValueError("rotor.baseline: missing key chord_cp")
        for key in ("tip_radius", "hub_radius", "precone_deg", "reference_chord"):
            if key in table and not _is_number(table[key]):
                raise ValueError(f"rotor.{key} must be a finite number, got {table[key]!r}")
        camber = table.get("camber")
        if camber is not None:
            try:
                if not isinstance(camber, str):
                    raise ValueError(f"must be a NACA 4-digit designation (a string), got {camber!r}")
                m, _ = naca4_camber(camber)
            except ValueError as exc:
                raise ValueError(f"rotor.camber: {exc}") from exc
            camber = camber.strip().lower() if m > 0 else None  # symmetric: flat, the default
        polar, sections = cls._polar_or_sections(table, folder)
        fields = {}
        try:
            fractions = _number_tuple(table["control_point_fractions"], "control_point_fractions")
            chord = _number_tuple(baseline["chord_cp"], "baseline.chord_cp")
            twist = (None if "twist_cp_deg" not in baseline
                     else _number_tuple(baseline["twist_cp_deg"], "baseline.twist_cp_deg"))
        except ValueError as exc:
            raise ValueError(f"rotor.{exc}") from exc
        if "num_control_points" in table and table["num_control_points"] != len(fractions):
            raise ValueError(f"rotor.num_control_points ({table['num_control_points']!r}) must equal the "
                             f"number of control_point_fractions ({len(fractions)})")
        fields.update(num_blades=table["num_blades"], tip_radius=float(table["tip_radius"]),
                      hub_radius=float(table["hub_radius"]),
                      precone_deg=float(table.get("precone_deg", 0.0)), polar=polar, sections=sections,
                      control_point_fractions=fractions, reference_chord=float(table["reference_chord"]),
                      baseline_chord_cp=chord, baseline_twist_cp_deg=twist,
                      baseline_pitch=baseline.get("pitch"), camber=camber,
                      reynolds_interpolation=table.get("reynolds_interpolation", "pchip"))
        try:
            return cls(**fields)
        except ValueError as exc:
            raise ValueError(f"rotor.{exc}") from exc

    @staticmethod
    def _polar_or_sections(table, folder: pathlib.Path):
        """(polar path or None, sections or None) of a [rotor] table: exactly one of ``polar``
        and ``section`` (ValueError naming the key otherwise)."""
        if "polar" in table and "section" in table:
            raise ValueError("rotor.polar and rotor.section are mutually exclusive: give one polar for "
                             "every station or [[rotor.section]] entries, not both")
        if "section" in table:
            entries = table["section"]
            if not isinstance(entries, list) or not entries:
                raise ValueError("rotor.section must be one or more [[rotor.section]] tables, got "
                                 f"{entries!r}")
            sections = []
            for k, entry in enumerate(entries):
                try:
                    sections.append(SectionConfig.from_mapping(entry, folder))
                except ValueError as exc:  # name the key where the message starts with one
                    sep = "." if str(exc).startswith(SectionConfig.KEYS) else ": "
                    raise ValueError(f"rotor.section[{k}]{sep}{exc}") from exc
            return None, tuple(sections)
        if "polar" not in table:
            raise ValueError("rotor: missing key polar (or [[rotor.section]] entries)")
        if not isinstance(table["polar"], str) or not table["polar"]:
            raise ValueError(f"rotor.polar must be a path (a string), got {table['polar']!r}")
        polar = pathlib.Path(table["polar"])
        polar = polar if polar.is_absolute() else (folder / polar).resolve()
        if not polar.is_file():
            raise ValueError(f"rotor.polar: no polar file at {str(polar)!r}")
        return str(polar), None


@dataclasses.dataclass(frozen=True)
class WingConfig:
    """The wing of a lattice case with ``wing = true``: what a config's ``[wing]`` table
    describes. A flat rectangular wing (``uvlm.Wing.rectangle``), rotor frame (x downstream
    along the axis, the rotor disk at x = 0):

    Fields:
        span, chord: [m] > 0.
        incidence_deg: [deg], finite, |incidence| < 90.
        tip_leading_edge: (x, y, z) [m] of one tip's leading edge; the span runs from there
            along y on the case's ``wing_side`` (-1: -y, +1: +y).

    The default is the study's case-6 wing (docs/studies.md) behind the study's propeller:
    span 2 R_tip, chord 0.919 R_tip, 5 deg, tip leading edge (R_tip / 4, 0, 0).
    """

    span: float = 2 * TIP_RADIUS
    chord: float = 0.919 * TIP_RADIUS
    incidence_deg: float = 5.0
    tip_leading_edge: tuple = (TIP_RADIUS / 4, 0.0, 0.0)

    KEYS = ("span", "chord", "incidence_deg", "tip_leading_edge")

    def __post_init__(self):
        for name in ("span", "chord"):
            v = getattr(self, name)
            if not (_is_number(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number [m], got {v!r}")
        if not (_is_number(self.incidence_deg) and abs(self.incidence_deg) < 90):
            raise ValueError(f"incidence_deg must be a finite number in (-90, 90) [deg], "
                             f"got {self.incidence_deg!r}")
        edge = _number_tuple(self.tip_leading_edge, "tip_leading_edge")
        if len(edge) != 3:
            raise ValueError(f"tip_leading_edge must be [x, y, z] in metres, got {edge}")

    @classmethod
    def from_mapping(cls, table) -> "WingConfig":
        """The wing of a config's ``[wing]`` table (every key required); ValueError naming
        ``wing.<key>``."""
        if not isinstance(table, dict):
            raise ValueError("wing must be a [wing] table")  # noqa: TRY004
        unknown = sorted(set(table) - set(cls.KEYS))
        if unknown:
            raise ValueError(f"unknown keys in [wing]: {unknown} (known: {list(cls.KEYS)})")
        missing = [k for k in cls.KEYS if k not in table]
        if missing:
            raise ValueError(f"wing: missing keys {missing}")
        try:
            edge = _number_tuple(table["tip_leading_edge"], "tip_leading_edge")
            for key in ("span", "chord", "incidence_deg"):
                if not _is_number(table[key]):
                    raise ValueError(f"{key} must be a finite number, got {table[key]!r}")
            return cls(span=float(table["span"]), chord=float(table["chord"]),
                       incidence_deg=float(table["incidence_deg"]), tip_leading_edge=edge)
        except ValueError as exc:
            raise ValueError(f"wing.{exc}") from exc


def json_compatible(value):
    """Tuples as lists, recursively (what json.dumps of the value reads back as)."""
    if isinstance(value, dict):
        return {k: json_compatible(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_compatible(v) for v in value]
    return value


#: CaseSettings fields that no compiled function reads: labels, where the start and reference
#: designs come from, the targets the host applies to the outputs, the optimizer's options.
#: They are left out of :meth:`CaseSettings.model_key`, so changing them does not recompile.
HOST_FIELDS = ("name", "description", "initial_rpm", "initial_design", "reference_design",
               "thrust_target", "oaspl_reduction_db", "method", "maxiter", "stationarity_tol",
               "feasibility_tol")


@dataclasses.dataclass(frozen=True)
class CaseSettings:
    """Static description of one design case (SI units, angles in radians unless named _deg)."""

    name: str = "case1"
    description: str = ""
    model: str = "bemt"  # "bemt" or "uvlm"
    # the rotor: blades, radii, polar, control points, baseline ([rotor] of a config)
    rotor: RotorConfig = dataclasses.field(default_factory=RotorConfig)
    # operating point and air
    v_inf: float = 0.11 * 340.294  # m/s, axial, toward the rotor
    density: float = 1.225
    speed_of_sound: float = 340.294
    viscosity: float = 1.7894e-5
    # design parameterization and bounds (physical units)
    initial_rpm: float = BASELINE_RPM
    initial_design: str = "baseline"  # "baseline" or a path to a result.json whose final design starts
    # the design whose outputs (same model, same settings) define the thrust target and the
    # OASPL limit: None means the initial design; "baseline" or a result.json path lets a run
    # start elsewhere (a warm start) while solving the study's problem unchanged
    reference_design: str | None = None
    num_stations: int = 20
    rpm_bounds: tuple = (3000.0, 9000.0)
    chord_bounds: tuple = (1.0 * INCH, 5.0 * INCH)  # m
    twist_bounds_deg: tuple = (5.0, 85.0)
    # constraints
    thrust_target: float | None = None  # N; None: the initial design's thrust, same model
    concavity: bool = False
    acoustic: bool = False
    oaspl_reduction_db: float = 4.0  # OASPL <= initial OASPL - this
    ks_rho: float = 100.0  # KS parameter acting on normalized curvatures (see problem.py)
    # which side of the true extreme curvature the KS aggregate lies on: "conservative"
    # (the study's; KS >= max, so exact plateaus are infeasible by up to ln(k)/rho) or
    # "permissive" (shifted by ln(n)/rho; exact on plateaus, may admit curvature up to
    # ln(n)/rho of the wrong sign). See constraints.ks_max and docs/studies.md.
    ks_side: str = "conservative"
    # how the concavity constraints enter: "ks" (the study's: one KS aggregate per curve)
    # or "stations" (the unaggregated constraint: c'' <= 0 and theta'' >= 0 at each interior
    # station, 2 x (num_stations - 2) rows). SLSQP linearizes a sharp KS badly where the
    # extreme station switches; see problem.py and docs/studies.md.
    concavity_form: str = "ks"
    # acoustics
    observer: tuple = STUDY_MICROPHONE  # m, rotor frame, position at t = 0
    observer_moves_with_rotor: bool = True
    track_oaspl: bool = True  # compute OASPL in every evaluation (for reports) if acoustics exists
    # the noise metric of the acoustic constraint and of the reported "oaspl"
    # (proprotor_jax.design_noise): "tonal_oaspl" (compact F1A OASPL [dB], the study's),
    # "total_oaspl" or "total_dba" (tonal + BPM broadband in 1/3-octave bands, OASPL [dB] or
    # A-weighted [dBA]); the default keeps every existing case unchanged
    noise_metric: str = "tonal_oaspl"
    # None: the metric at `observer`; else observers ((x, y, z), ...) [m] (rotor frame, t = 0,
    # moving as observer_moves_with_rotor says), aggregated by KS max with noise_ks_rho [1/dB]
    # (KS exceeds the loudest observer by at most ln(M) / noise_ks_rho dB)
    noise_observers: tuple | None = None
    noise_ks_rho: float = 10.0
    # BPM broadband of the total metrics: boundary layer tripped (True) or not (adds laminar
    # vortex shedding), tip-vortex term of a "round" or "flat" tip or "none", emission samples
    # per revolution of the revolution average, and the width [deg] of the logistic blends
    # across RP-1218's alpha* switches (BPMOptions.transition_width): with 0 the report's hard
    # switches make the level jump where a section's alpha* crosses one, which an optimizer's
    # linearization (and a finite-difference check) trips over
    broadband_tripped: bool = True
    broadband_tip: str = "round"
    broadband_azimuths: int = 32
    broadband_transition_width_deg: float = 0.2
    # Prandtl-Glauert on the section loads, in the BEMT (cl / beta) and in the lattice (strip
    # forces / beta) alike, so that the two models are compared with the same corrections
    mach_correction: bool = False
    # UVLM
    num_revolutions: int = 3
    steps_per_revolution: int = 20
    num_chordwise_panels: int = 4
    # the lattice's spanwise strips, one per analysis station ("stations": at the stations;
    # "tip_cosine": num_stations strips clustered at the tip, see uvlm.LatticeNumerics)
    span_spacing: str = "stations"
    wing: bool = False
    wing_side: int = -1
    # the wing's geometry where wing = true ([wing] of a config; default: the study's)
    wing_geometry: WingConfig = dataclasses.field(default_factory=WingConfig)
    # wake convection: "full" induced velocity, or "axial" (its x component only, VSPAERO's
    # robust rotor-wake option; see uvlm.simulate)
    wake_velocity: str = "full"
    # initial core radius [m] of the lattice's wake segments (uvlm.LatticeNumerics.core_radius);
    # None: the lattice's default, 0.002 x the tip radius. A larger core keeps the free wake's
    # response smooth on fine strips (docs/studies.md, the mesh study); cases compare it with
    # a third of it in experiments/lattice_convergence.py
    wake_core_radius: float | None = None
    # smoothing radius [m] of the free wake's convection (uvlm.LatticeNumerics.convection_core_radius):
    # None, the segments' own cores. Fine tip strips need it for a smooth response (docs/studies.md)
    convection_core_radius: float | None = None
    # recompute each lattice time step in the reverse pass instead of storing its intermediates
    # (uvlm.LatticeNumerics.checkpoint_steps): less memory for gradients, the same values
    checkpoint_steps: bool = False
    # optimizer
    method: str = "slsqp"
    maxiter: int = 300
    stationarity_tol: float = 1e-6
    feasibility_tol: float = 1e-8

    def __post_init__(self):
        if self.model not in ("bemt", "uvlm"):
            raise ValueError(f"model must be 'bemt' or 'uvlm', got {self.model!r}")
        if not isinstance(self.rotor, RotorConfig):
            raise ValueError(f"rotor must be a RotorConfig, got {type(self.rotor)}")  # noqa: TRY004
        if self.model == "uvlm" and self.rotor.precone_deg != 0:
            raise ValueError(f"rotor.precone_deg must be 0 with model = 'uvlm' (the lattice has no "
                             f"precone), got {self.rotor.precone_deg}")
        for name in ("v_inf", "density", "speed_of_sound", "viscosity", "initial_rpm", "ks_rho"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number, got {v!r}")
        for name in ("rpm_bounds", "chord_bounds", "twist_bounds_deg"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ValueError(f"{name} must be (lower, upper) with lower < upper, got {(lo, hi)}")
        if not self.rpm_bounds[0] > 0 or not self.chord_bounds[0] > 0:
            raise ValueError("rpm_bounds and chord_bounds must be positive")
        if not (self.rpm_bounds[0] <= self.initial_rpm <= self.rpm_bounds[1]):
            raise ValueError(f"initial_rpm {self.initial_rpm} is outside rpm_bounds {self.rpm_bounds}")
        if self.num_stations < 3:
            raise ValueError(f"num_stations must be >= 3, got {self.num_stations}")
        for name in ("initial_design", "reference_design"):
            v = getattr(self, name)
            if not (isinstance(v, str) and v) and not (name == "reference_design" and v is None):
                raise ValueError(f"{name} must be 'baseline' or a path to a result.json, got {v!r}")
        if self.thrust_target is not None and not self.thrust_target > 0:
            raise ValueError(f"thrust_target must be > 0 N, got {self.thrust_target}")
        if len(self.observer) != 3 or not all(math.isfinite(float(v)) for v in self.observer):
            raise ValueError(f"observer must be 3 finite coordinates in metres, got {self.observer}")
        if self.ks_side not in ("conservative", "permissive"):
            raise ValueError(f"ks_side must be 'conservative' or 'permissive', got {self.ks_side!r}")
        if self.concavity_form not in ("ks", "stations"):
            raise ValueError(f"concavity_form must be 'ks' or 'stations', got {self.concavity_form!r}")
        if self.method not in ("slsqp", "auglag"):
            raise ValueError(f"method must be 'slsqp' or 'auglag', got {self.method!r}")
        if self.wing and self.model != "uvlm":
            raise ValueError("wing = true needs model = 'uvlm'")
        if self.span_spacing not in ("stations", "tip_cosine"):
            raise ValueError(f"span_spacing must be 'stations' or 'tip_cosine', got {self.span_spacing!r}")
        if self.wake_velocity not in ("full", "axial"):
            raise ValueError(f"wake_velocity must be 'full' or 'axial', got {self.wake_velocity!r}")
        for name in ("wake_core_radius", "convection_core_radius"):
            value = getattr(self, name)
            if value is not None and not (_is_number(value) and value > 0):
                raise ValueError(f"{name} must be None or a positive finite number [m], got {value!r}")
        if not isinstance(self.checkpoint_steps, bool):
            raise ValueError(f"checkpoint_steps must be true or false, got {self.checkpoint_steps!r}")  # noqa: TRY004
        if not isinstance(self.wing_geometry, WingConfig):
            raise ValueError(f"wing_geometry must be a WingConfig (a [wing] table), "  # noqa: TRY004
                             f"got {type(self.wing_geometry)}")
        if self.wing_side not in (-1, 1):
            raise ValueError(f"wing_side must be -1 or +1, got {self.wing_side}")
        self._check_noise_settings()

    def _check_noise_settings(self):
        if self.noise_metric not in NOISE_METRICS:
            raise ValueError(f"noise_metric must be one of {NOISE_METRICS}, "
                             f"got {self.noise_metric!r}")
        if self.noise_observers is not None:
            obs = self.noise_observers
            if not (isinstance(obs, tuple) and len(obs) >= 1 and all(
                    isinstance(o, tuple) and len(o) == 3 and all(
                        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                        for v in o) for o in obs)):
                raise ValueError("noise_observers must be None or a non-empty list of [x, y, z] "
                                 f"positions in metres (finite numbers), got {obs!r}")
        rho = self.noise_ks_rho
        if not (isinstance(rho, (int, float)) and not isinstance(rho, bool)
                and math.isfinite(rho) and rho > 0):
            raise ValueError(f"noise_ks_rho must be a positive finite number [1/dB], got {rho!r}")
        if not isinstance(self.broadband_tripped, bool):
            raise ValueError(f"broadband_tripped must be true or false, "  # noqa: TRY004
                             f"got {self.broadband_tripped!r}")
        if self.broadband_tip not in ("round", "flat", "none"):
            raise ValueError(f"broadband_tip must be 'round', 'flat' or 'none', "
                             f"got {self.broadband_tip!r}")
        check_count(self.broadband_azimuths, "broadband_azimuths", 4)
        w = self.broadband_transition_width_deg
        if not (isinstance(w, (int, float)) and not isinstance(w, bool)
                and math.isfinite(w) and w >= 0):
            raise ValueError(f"broadband_transition_width_deg must be a number >= 0 [deg], "
                             f"got {w!r}")

    @property
    def twist_bounds(self):
        return tuple(np.deg2rad(self.twist_bounds_deg))

    def model_key(self) -> tuple:
        """((field, value), ...) of every field except :data:`HOST_FIELDS`: what the compiled
        functions of a case depend on. Two settings with equal keys share their compilations
        (an edit of the name, the description, a design source, a target or an optimizer
        option compiles nothing)."""
        return tuple((f.name, getattr(self, f.name)) for f in dataclasses.fields(self)
                     if f.name not in HOST_FIELDS)

    def to_json(self) -> dict:
        """The settings as JSON values (tuples as lists, the rotor as a table), as
        settings.json stores them."""
        return json_compatible(dataclasses.asdict(self))

    def replace(self, **changes) -> "CaseSettings":
        return dataclasses.replace(self, **changes)

    def compile_key(self) -> "CompileKey":
        """This case as a key of the compiled-function caches (:class:`CompileKey`)."""
        return CompileKey(self)

    @classmethod
    def from_toml(cls, path) -> "CaseSettings":
        """The settings of the TOML config at ``path``. Sections are flattened into the
        fields (``[rotor]`` and ``[wing]`` are tables of their own: :class:`RotorConfig`,
        :class:`WingConfig`); relative paths (the polar or the sections' files, ``initial_design``,
        ``reference_design``) are relative to the config file. Fields a config does not give
        keep their defaults.

        Raises:
            ValueError: naming the file and the key: no file, invalid TOML, an unknown key,
                a wrong type or a value its check rejects, a missing polar file.
        """
        path = pathlib.Path(path)
        data = read_toml(path)
        flat = {}
        if "rotor" in data:  # a table of its own (RotorConfig), not flattened
            try:
                flat["rotor"] = RotorConfig.from_mapping(data.pop("rotor"), path.parent)
            except ValueError as exc:
                raise ValueError(f"config {str(path)!r}: {exc}") from exc
        if "wing" in data:  # the wing's geometry, a table of its own (WingConfig)
            try:
                flat["wing_geometry"] = WingConfig.from_mapping(data.pop("wing"))
            except ValueError as exc:
                raise ValueError(f"config {str(path)!r}: {exc}") from exc
        for section, values in data.items():
            if not isinstance(values, dict):
                flat[section] = values
                continue
            for key, value in values.items():
                flat[key] = value
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(flat) - known)
        if unknown:
            raise ValueError(f"config: unknown keys in {str(path)!r}: {unknown}")
        for key in ("rpm_bounds", "chord_bounds", "twist_bounds_deg", "observer"):
            if key in flat:
                flat[key] = tuple(float(v) for v in flat[key])
        if flat.get("noise_observers") is not None:  # a list or a set (arc, hemisphere, grid)
            try:
                flat["noise_observers"] = observers_from_config(flat["noise_observers"],
                                                                "acoustics.noise_observers")
            except ValueError as exc:
                raise ValueError(f"config {str(path)!r}: {exc}") from exc
        for key in ("initial_design", "reference_design"):
            design = flat.get(key)
            if isinstance(design, str) and design != "baseline":
                # relative paths in a config are relative to the config file
                p = pathlib.Path(design)
                flat[key] = str(p if p.is_absolute() else (path.parent / p).resolve())
        try:
            return cls(**flat)
        except ValueError as exc:  # name the file beside the key the check names
            raise ValueError(f"config {str(path)!r}: {exc}") from exc


class CompileKey:
    """A hashable stand-in for a :class:`CaseSettings` in the caches of compiled functions:
    equal (and equally hashed) when the :meth:`~CaseSettings.model_key` of the settings is.

    ``settings`` is the case it was made from; a cached function built from one key serves
    every settings with an equal key, which is right because the compiled code reads no
    :data:`HOST_FIELDS`.
    """

    __slots__ = ("settings", "_key")

    def __init__(self, settings: CaseSettings):
        if not isinstance(settings, CaseSettings):
            raise ValueError(f"settings must be a CaseSettings, got {type(settings)}")
        self.settings = settings
        self._key = settings.model_key()

    def __eq__(self, other) -> bool:
        return isinstance(other, CompileKey) and self._key == other._key

    def __hash__(self) -> int:
        return hash(self._key)

    def __repr__(self) -> str:
        return f"CompileKey({self.settings.name!r})"
