"""Case settings: everything about a design study that is fixed while the optimizer runs.

A :class:`CaseSettings` is a frozen, hashable dataclass (static under ``jit``): the model
choice, the operating point, the air, the constraint switches, the microphone and the solver
discretizations. The design (what is differentiated) lives separately in the design vector.

``from_toml`` reads the experiment configs in ``experiments/`` (see ``experiments/case1.toml``
for every key with its unit); unknown keys are an error so that a typo cannot be ignored.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import tomllib

import numpy as np

from .geometry import BASELINE_RPM
from .validation import check_count

INCH = 0.0254

#: Study microphone, rotor frame, metres (docs/theory.md §1): (14.2572, 7.4590, 8.8894) R_tip.
STUDY_MICROPHONE = (4.3456, 2.2735, 2.7095)

#: Noise metrics of the acoustic constraint (see CaseSettings.noise_metric).
NOISE_METRICS = ("tonal_oaspl", "total_oaspl", "total_dba")


@dataclasses.dataclass(frozen=True)
class CaseSettings:
    """Static description of one design case (SI units, angles in radians unless named _deg)."""

    name: str = "case1"
    description: str = ""
    model: str = "bemt"  # "bemt" or "uvlm"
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
    # wake convection: "full" induced velocity, or "axial" (its x component only, VSPAERO's
    # robust rotor-wake option; see uvlm.simulate)
    wake_velocity: str = "full"
    # optimizer
    method: str = "slsqp"
    maxiter: int = 300
    stationarity_tol: float = 1e-6
    feasibility_tol: float = 1e-8

    def __post_init__(self):
        if self.model not in ("bemt", "uvlm"):
            raise ValueError(f"model must be 'bemt' or 'uvlm', got {self.model!r}")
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

    def replace(self, **changes) -> "CaseSettings":
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_toml(cls, path) -> "CaseSettings":
        path = pathlib.Path(path)
        if not path.is_file():
            raise ValueError(f"config: no file at {str(path)!r}")
        try:
            data = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"config: {str(path)!r} is not valid TOML: {exc}") from exc
        flat = {}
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
        if isinstance(flat.get("noise_observers"), list):  # TOML arrays -> hashable tuples
            flat["noise_observers"] = tuple(tuple(o) if isinstance(o, list) else o
                                            for o in flat["noise_observers"])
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
