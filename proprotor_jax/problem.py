"""The design problem as one pure function: design vector -> objective and constraints.

Data flow (one jit-compiled function, exact reverse-mode derivatives):

    x (1 + 2 n_cp,) --unscale--> Design(omega, chord_cp, twist_cp) --PCHIP--> Rotor at n stations
      --BEMT or UVLM--> thrust, torque, loads --compact F1A--> OASPL at the microphone
      --curvature + KS--> concavity measures

The rotor (blades, radii, polar, the n_cp control-point radii, the baseline) is the case's
``settings.rotor`` (a config's ``[rotor]``; :class:`~proprotor_jax.settings.RotorConfig`).

Design vector and scaling. x = (rpm, chord_cp[0..n_cp-1], twist_cp[0..n_cp-1]) mapped affinely
onto [0, 1] by the case's bounds (docs/theory.md §6): x_i = (p_i - lower_i) / (upper_i - lower_i);
the study has n_cp = 6, rpm in 3000..9000, chord in 1..5 in and twist in 5..85 deg. Every
variable is then O(1) and the box is [0, 1]^(1 + 2 n_cp), so optimizer tolerances mean the same
thing for every variable.

Objective and constraints (scipy's "ineq" is c >= 0; here, as in api.md, feasible means g == 0
for "eq" and g <= 0 for "ineq"):

* f = -efficiency.
* thrust (eq): (T - T_target) / T_target; T_target is the reference design's thrust as the
  same model predicts it, unless the case sets ``thrust_target``. The reference design is the
  initial design unless the case sets ``reference_design`` (a warm start from elsewhere).
* chord_concavity (ineq, cases 4-6): KS_max over stations of c''(r) R_tip^2 / c_ref (c_ref =
  ``settings.rotor.reference_chord``, 1.5 in for the study) <= 0.
* twist_concavity (ineq, cases 4-6): -KS_min over stations of theta''(r) R_tip^2 <= 0.
* oaspl (ineq, cases 5-6): (OASPL - (OASPL_reference - 4 dB)) / 1 dB <= 0. With
  ``noise_metric`` "total_oaspl" / "total_dba" or ``noise_observers`` the "oaspl" output is
  that metric instead (tonal + broadband, dB or dBA, KS max over observers;
  :mod:`proprotor_jax.design_noise`), limited the same way.

With ``concavity_form = "stations"`` the two KS rows are replaced by the constraints they
aggregate, one per interior station: chord_concavity[i] = c''(r_i) R_tip^2 / c_ref <= 0 and
twist_concavity[i] = -theta''(r_i) R_tip^2 <= 0, i = 1 .. n - 2. Why: a KS with rho = 100 on
curvatures that change by O(100) per unit design step is smooth only over ~1e-4 in x; where the
extreme station switches, SLSQP's linearization of the one aggregate fails and it cycles
(docs/studies.md, "The concavity constraints"). Each station's curvature is a smooth function of the
control points, and the QP sees all of them.

Curvatures are normalized to O(1) before KS so that ``ks_rho`` (default 100) sets the
conservatism: KS exceeds the true maximum by at most ln(20)/rho = 0.03 in those units. With
``ks_side = "permissive"`` both aggregates are shifted by ln(20)/rho toward feasibility: exact on
a plateau (zero curvature at every station counted), admitting at most 0.03 of the wrong sign.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import pathlib

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from . import bemt
from .atmosphere import Atmosphere
from .constraints import ks_max, ks_min, second_derivative
from .geometry import (
    Design,
    Rotor,
    omega_to_rpm,
    rotor_from_design,
    rpm_to_omega,
)
from .optimizers.common import checked_design_vector
from .performance import propulsive_efficiency
from .settings import CaseSettings, CompileKey, RotorConfig

try:  # the acoustic model is optional at import time (cases without noise still run)
    from . import acoustics as _acoustics
    from . import design_noise
except ImportError:  # pragma: no cover - exercised only while the acoustics package is absent
    _acoustics = design_noise = None

#: Names of the scalar outputs of :func:`analyze`, in the order of the output vector.
OUTPUT_NAMES = ("efficiency", "thrust", "torque", "power", "oaspl", "chord_curvature", "twist_curvature")


def acoustics_available() -> bool:
    return _acoustics is not None and hasattr(_acoustics, "rotor_oaspl")


# ---------------------------------------------------------------------------------------
# the physics chain
# ---------------------------------------------------------------------------------------
def analyze(design: Design, settings: CaseSettings, with_oaspl: bool = True, details: bool = False):
    """Evaluate one design: aerodynamics, noise and curvature measures.

    Pure and traceable: call it under ``jit``/``grad`` with a Design of tracers.

    Returns a dict of scalars (efficiency [-], thrust [N], torque [N m], power [W], oaspl [dB]
    (NaN-free 0.0 placeholder only when ``with_oaspl`` is False), chord_curvature and
    twist_curvature (the normalized KS measures of the module docstring)); with ``details`` it
    also holds per-station arrays (radii, chord, twist, Np, Tp, alpha, cl, cd, ...).
    """
    model = aerodynamics_and_noise(design, settings, with_oaspl=with_oaspl, details=details)
    out = derived_outputs(design, settings, model["thrust"], model["torque"], model["oaspl"],
                          details=details)
    if details:
        out.update({k: v for k, v in model.items() if k not in out})
    return out


def aerodynamics_and_noise(design: Design, settings: CaseSettings, with_oaspl: bool = True,
                           details: bool = False) -> dict:
    """The expensive part of :func:`analyze`: thrust [N], torque [N m] and OASPL [dB] (0.0
    placeholder without ``with_oaspl``) of the case's aerodynamic model; with ``details`` the
    per-station loads and section data too. Everything else :func:`analyze` reports follows
    from these three numbers and the design (:func:`derived_outputs`), which is why the
    compiled Jacobian needs reverse passes for these three only."""
    rotor = case_rotor(design, settings)
    return rotor_aerodynamics_and_noise(rotor, design.omega, settings, with_oaspl, details)


def case_rotor(design: Design, settings: CaseSettings) -> Rotor:
    """The :class:`~proprotor_jax.Rotor` of a design in a case: PCHIP chord and twist at the
    case's ``num_stations`` stations between the hub and tip radii of ``settings.rotor``, with
    its blade count, precone and polar (one for every station, or one per station interpolated
    between the rotor's sections: ``RotorConfig.station_polars``). Differentiable in the
    design's arrays."""
    r = settings.rotor
    return rotor_from_design(design, num_stations=settings.num_stations,
                             polar=r.station_polars(settings.num_stations),
                             hub_radius=r.hub_radius, tip_radius=r.tip_radius, num_blades=r.num_blades,
                             precone=r.precone)


def station_inputs(design: Design, settings: CaseSettings):
    """(1 + 2 n,) everything the aerodynamic and acoustic models see of a design: omega
    [rad/s], then the PCHIP chord [m] and twist [rad] at the n blade stations. The models are
    smooth in these; the kinks of PCHIP's limiter (tied control points) live in the map from
    the control points to them."""
    rotor = case_rotor(design, settings)
    return jnp.concatenate([jnp.reshape(design.omega, (1,)), rotor.chord, rotor.twist])


def _rotor_from_station_inputs(z, settings: CaseSettings):
    """(rotor, omega) of a :func:`station_inputs` vector z: the rotor :func:`case_rotor`
    builds (stations, hub, tip, blades, polar), with z's chord and twist."""
    n = settings.num_stations
    # stations, radii, blades and polar of the case's rotor (the baseline's chord, twist and
    # rpm are replaced or unused)
    template = case_rotor(settings.rotor.baseline_design(settings.initial_rpm), settings)
    rotor = eqx.tree_at(lambda r: (r.chord, r.twist), template, (z[1:1 + n], z[1 + n:]))
    return rotor, z[0]


def rotor_aerodynamics_and_noise(rotor, omega, settings: CaseSettings, with_oaspl: bool = True,
                                 details: bool = False) -> dict:
    """:func:`aerodynamics_and_noise` of a :class:`~proprotor_jax.Rotor` at ``omega``
    [rad/s] (the case's operating point, model and microphone from ``settings``):
    :func:`rotor_aerodynamics` followed by :func:`rotor_noise`."""
    out = rotor_aerodynamics(rotor, omega, settings, details)
    aero = out.pop("aero")
    use_noise = with_oaspl and acoustics_available()
    out["oaspl"] = rotor_noise(rotor, omega, settings, aero) if use_noise else jnp.zeros(())
    return out


def case_air(settings: CaseSettings) -> Atmosphere:
    """The :class:`~proprotor_jax.Atmosphere` of a case: its ``density``, ``speed_of_sound``
    and ``viscosity`` (a config's ``[operating_point]``), as every model of the case sees it."""
    return Atmosphere(settings.density, settings.speed_of_sound, settings.viscosity)


def rotor_aerodynamics(rotor, omega, settings: CaseSettings, details: bool = False) -> dict:
    """The case's aerodynamic model of a :class:`~proprotor_jax.Rotor` at ``omega`` [rad/s]:
    a dict of thrust [N] and torque [N m] (the lattice's: means over the last revolution)
    and "aero", the model's solution (a ``pj.bemt.solve`` solution or a ``pj.uvlm.simulate``
    result, what :func:`rotor_noise` needs); with ``details`` also the per-station loads Np,
    Tp [N/m] and section data (BEMT: alpha, cl, cd, phi, a, ap, W, F, converged; lattice:
    Np_t, Tp_t over the last revolution, cl, cd, alpha, wing_lift_coefficient)."""
    air = case_air(settings)
    v_inf = settings.v_inf
    out = {}
    if settings.model == "bemt":
        sol = bemt.solve(rotor, v_inf=v_inf, omega=omega, air=air, mach_correction=settings.mach_correction,
                         iterations=40)
        thrust, torque = sol.thrust, sol.torque
        loads = {"Np": sol.Np, "Tp": sol.Tp}
        aero = sol
        if details:
            out.update({k: getattr(sol, k) for k in ("alpha", "cl", "cd", "phi", "a", "ap", "W", "F")})
            out["converged"] = sol.converged
    else:  # pragma: no cover - needs the vortex-lattice package
        from . import uvlm

        # the same compressibility correction as the BEMT: the models are compared like for like
        corrections = uvlm.Corrections(prandtl_glauert=settings.mach_correction)
        numerics = uvlm.LatticeNumerics(num_revolutions=settings.num_revolutions,
                                        steps_per_revolution=settings.steps_per_revolution,
                                        num_chord=settings.num_chordwise_panels,
                                        wake_velocity=settings.wake_velocity,
                                        core_radius=settings.wake_core_radius,
                                        convection_core_radius=settings.convection_core_radius,
                                        span_spacing=settings.span_spacing,
                                        span_strips=(None if settings.span_spacing == "stations"
                                                     else settings.num_stations),
                                        checkpoint_steps=settings.checkpoint_steps)
        # the sections' camber line ([rotor] camber; None: flat, the program of a flat case
        # unchanged): the lattice's lift comes from it, the polar gives drag and stall only
        camber = settings.rotor.camber_lines(rotor.num_stations)
        sim = uvlm.simulate(rotor=rotor, wing=_case_wing(settings), v_inf=v_inf, omega=omega, air=air,
                            camber=camber, corrections=corrections, numerics=numerics)
        last = slice(-settings.steps_per_revolution, None)
        aero = sim
        thrust = jnp.mean(sim.thrust[last])
        torque = jnp.mean(sim.torque[last])
        loads = {"Np_t": sim.Np[last], "Tp_t": sim.Tp[last]}
        loads["Np"] = jnp.mean(loads["Np_t"], axis=(0, 1))
        loads["Tp"] = jnp.mean(loads["Tp_t"], axis=(0, 1))
        if details:
            out["wing_lift_coefficient"] = sim.wing_lift_coefficient
            # strip lift coefficient, last-revolution mean over time and the stored blades
            out["cl"] = jnp.mean(sim.rotor_cl[last], axis=(0, 1))
            out["cd"] = jnp.mean(sim.rotor_cd[last], axis=(0, 1))
            out["alpha"] = jnp.mean(sim.rotor_alpha[last], axis=(0, 1))
    out.update(thrust=thrust, torque=torque, aero=aero)
    if details:
        out.update(loads)
    return out


def rotor_noise(rotor, omega, settings: CaseSettings, aero):
    """The case's noise metric [dB or dBA] of a rotor at ``omega`` [rad/s] with the
    aerodynamic solution ``aero`` of :func:`rotor_aerodynamics`: the tonal compact-F1A OASPL
    at the microphone, or with ``noise_metric`` / ``noise_observers`` the
    :mod:`proprotor_jax.design_noise` metric. NaN (not an error) for an invalid acoustic
    evaluation: a source moving supersonically toward the microphone (Mr >= 1) or an
    observer window outside the source samples."""
    air = case_air(settings)
    if design_noise.uses_design_noise(settings):
        # total (tonal + broadband) noise or several observers (settings.noise_metric,
        # noise_observers): the value takes the "oaspl" slot, constraint and Jacobian unchanged
        return design_noise.noise_metric(rotor, omega, settings, air, aero)
    # check="nan": an invalid acoustic evaluation poisons the outputs (DesignProblem raises on
    # them, naming x) instead of a host callback that keeps the compiled program out of the
    # persistent compilation cache
    moves = settings.observer_moves_with_rotor
    if settings.model == "bemt":
        return _acoustics.rotor_oaspl(rotor, aero.Np, aero.Tp, omega, settings.v_inf, settings.observer,
                                      air=air, observer_moves_with_rotor=moves, check="nan")
    last = slice(-settings.steps_per_revolution, None)  # pragma: no cover - the lattice
    return _acoustics.unsteady_rotor_oaspl(rotor, aero.Np[last], aero.Tp[last], omega, settings.v_inf,
                                           settings.observer, air=air, observer_moves_with_rotor=moves,
                                           check="nan")


def derived_outputs(design: Design, settings: CaseSettings, thrust, torque, oaspl,
                    details: bool = False) -> dict:
    """Power [W], efficiency [-] and the concavity measures from the design and the model's
    thrust [N], torque [N m] (and OASPL [dB], passed through): the cheap part of
    :func:`analyze`."""
    rotor = case_rotor(design, settings)
    power = torque * design.omega
    efficiency = propulsive_efficiency(thrust, torque, design.omega, settings.v_inf)
    tip, reference_chord = settings.rotor.tip_radius, settings.rotor.reference_chord
    chord_curv = second_derivative(rotor.chord, rotor.radii) * tip**2 / reference_chord
    twist_curv = second_derivative(rotor.twist, rotor.radii) * tip**2
    # "conservative": the aggregate never understates a violation (chord KS_max above the max,
    # twist KS_min below the min); "permissive": both shifted by ln(n)/rho toward the feasible
    # side, exact when the curvature is equal at every station (a plateau)
    conservative = settings.ks_side == "conservative"
    chord_ks_bound = "upper" if conservative else "lower"
    twist_ks_bound = "lower" if conservative else "upper"
    out = dict(
        efficiency=efficiency,
        thrust=thrust,
        torque=torque,
        power=power,
        oaspl=oaspl,
        chord_curvature=ks_max(chord_curv, settings.ks_rho, bound=chord_ks_bound),
        twist_curvature=ks_min(twist_curv, settings.ks_rho, bound=twist_ks_bound),
    )
    if details:
        out.update(radii=rotor.radii, chord=rotor.chord, twist=rotor.twist, chord_d2=chord_curv,
                   twist_d2=twist_curv)
    return out


def _station_concavity_rows(design: Design, settings: CaseSettings):
    """(2 (n - 2),) per-station concavity constraints, feasible <= 0, in the normalized units of
    the module docstring: c''(r_i) R^2 / 1.5 in, then -theta''(r_i) R^2, interior stations
    i = 1 .. n - 2. Geometry only (no aerodynamics), so its Jacobian is cheap."""
    d = derived_outputs(design, settings, 1.0, 1.0, 0.0, details=True)  # thrust, torque unused
    return jnp.concatenate([d["chord_d2"][1:-1], -d["twist_d2"][1:-1]])


def _compiled_station_concavity(settings: CaseSettings):
    """jit(x -> (rows, d rows / dx)) for concavity_form "stations" (forward mode: 13 inputs)."""
    return _station_concavity_program(settings.compile_key())


@functools.lru_cache(maxsize=32)
def _station_concavity_program(key: CompileKey):
    settings = key.settings

    def rows(x):
        return _station_concavity_rows(design_from_scaled(x, settings), settings)

    return jax.jit(lambda x: (rows(x), jax.jacfwd(rows)(x)))


def _case_wing(settings: CaseSettings):  # pragma: no cover - needs the vortex-lattice package
    if not settings.wing:
        return None
    from . import uvlm

    w = settings.wing_geometry
    return uvlm.Wing.rectangle(span=w.span, chord=w.chord, incidence=np.deg2rad(w.incidence_deg),
                               tip_leading_edge=w.tip_leading_edge, side=settings.wing_side)


# ---------------------------------------------------------------------------------------
# the design problem
# ---------------------------------------------------------------------------------------
@dataclasses.dataclass
class _Cache:
    x: np.ndarray | None = None
    values: np.ndarray | None = None
    jacobian: np.ndarray | None = None
    station_g: np.ndarray | None = None  # per-station concavity rows (concavity_form "stations")
    station_dg: np.ndarray | None = None
    reported_oaspl: float | None = None  # dB; OASPL of the reports when it is not a constraint
    primary: np.ndarray | None = None  # the model's thrust, torque[, OASPL] at x
    d_primary_dz: np.ndarray | None = None  # their derivatives w.r.t. the station inputs at x


def case_settings(case: str, **overrides) -> CaseSettings:
    """The settings of a path to a TOML config, or (a repository convenience) of a case name
    of the source checkout's ``experiments/<case>.toml`` (:func:`experiments_dir`), with
    keyword overrides; validated, nothing compiled."""
    path = pathlib.Path(case)
    if not path.suffix:
        folder = experiments_dir()
        path = folder / f"{case}.toml"
        if not path.is_file():
            raise ValueError(f"config: no case {case!r} at {str(path)!r} (a case name is looked up "
                             f"in a source checkout's experiments/; give the path of a TOML config)")
    settings = CaseSettings.from_toml(path)
    return settings.replace(**overrides) if overrides else settings


class DesignProblem:
    """A design case: scaled design vector, objective, constraints and exact gradients.

    Build with ``DesignProblem(settings)`` or ``DesignProblem.from_case("case1")``. One
    jit-compiled function returns all scalar outputs and their Jacobian (one forward pass,
    one vectorized reverse pass); ``evaluate`` and ``objective_and_constraints`` share a cache
    keyed by x, so SLSQP's separate calls for f, g and their gradients cost one evaluation.
    """

    def __init__(self, settings: CaseSettings, initial_design: Design | None = None):
        if not isinstance(settings, CaseSettings):
            raise ValueError(f"settings must be a CaseSettings, got {type(settings)}")
        if settings.acoustic and not acoustics_available():
            raise ValueError("settings: acoustic = true needs proprotor_jax.acoustics, which is not available")
        self.settings = settings
        # OASPL is differentiated only when constrained; otherwise (track_oaspl) the compiled
        # function returns it from the same forward pass, undifferentiated, for the reports
        self._with_oaspl = settings.acoustic
        self._report_oaspl = settings.track_oaspl and acoustics_available()
        self._lower_phys, self._span_phys = _physical_bounds(settings)
        self._num_cp = settings.rotor.num_control_points
        self._cp_radii = settings.rotor.cp_radii
        self._initial_design = initial_design if initial_design is not None else load_initial_design(settings)
        self._x0 = self._scaled_within_bounds(self._initial_design, "initial design")
        # resolved before compilation so that a bad reference fails fast
        self._x_reference = (None if settings.reference_design is None else self._scaled_within_bounds(
            _design_from_source(settings.reference_design, settings, "reference_design"), "reference_design"))
        # the reported OASPL (not a constraint) is taken in the model's own pass on the lattice
        # (a second lattice run would cost seconds) and on demand in evaluate() with the BEMT
        # (the optimizer's calls never need it; a BEMT run costs microseconds)
        self._oaspl_in_pass = self._report_oaspl and not self._with_oaspl and settings.model != "bemt"
        self._outputs_and_jacobian = _compiled_outputs_and_jacobian(settings, self._with_oaspl,
                                                                    self._oaspl_in_pass)
        self._values = _compiled_values(settings, self._with_oaspl, self._oaspl_in_pass)
        self._num_primary = 3 if self._with_oaspl else 2
        self._details = None
        self._cache = _Cache()
        self._station_rows = (_compiled_station_concavity(settings)
                              if settings.concavity and settings.concavity_form == "stations" else None)
        self.num_evaluations = 0
        self.num_gradient_evaluations = 0
        # the full program at the start point: it compiles here, not inside an optimizer's
        # timed run, and the optimizer's first requests (f, g and gradients at x0) hit the cache
        initial = self._evaluate_cached(self._x0, need_jacobian=True)[0]
        self.initial_outputs = dict(zip(OUTPUT_NAMES, initial.tolist()))
        # the targets come from the reference design (default: the initial design), so a warm
        # start changes where the optimizer begins, never the problem it solves
        self.reference_outputs = (self.initial_outputs if self._x_reference is None else
                                  dict(zip(OUTPUT_NAMES, self._outputs(self._x_reference).tolist())))
        self.thrust_target = float(settings.thrust_target or self.reference_outputs["thrust"])
        self.oaspl_limit = (self.reference_outputs["oaspl"] - settings.oaspl_reduction_db) if settings.acoustic else None
        names, kinds = ["thrust"], ["eq"]
        if settings.concavity and settings.concavity_form == "ks":
            names += ["chord_concavity", "twist_concavity"]
            kinds += ["ineq", "ineq"]
        elif settings.concavity:
            # interior stations only: the end curvatures copy their neighbours' stencils, so
            # their rows would duplicate others and make the constraint Jacobian rank deficient
            interior = range(1, settings.num_stations - 1)
            names += [f"chord_concavity[{i}]" for i in interior] + [f"twist_concavity[{i}]" for i in interior]
            kinds += ["ineq"] * (2 * len(interior))
        if settings.acoustic:
            names.append("oaspl")
            kinds.append("ineq")
        self.constraint_names = tuple(names)
        self.constraint_kinds = tuple(kinds)

    # ---- construction helpers ----------------------------------------------------------
    @classmethod
    def from_config(cls, path, **overrides) -> "DesignProblem":
        """The problem of the TOML config at ``path`` (its rotor, polar and design sources
        resolved relative to the config file); keyword overrides replace settings fields.
        ValueError naming the file and the key on bad input, before any compilation."""
        settings = CaseSettings.from_toml(path)
        return cls(settings.replace(**overrides) if overrides else settings)

    @classmethod
    def from_case(cls, case: str, **overrides) -> "DesignProblem":
        """Repository convenience: the problem of ``experiments/<case>.toml`` of a source
        checkout ("case1" .. "case6", "case1_noise", ...; see :func:`experiments_dir`), or of
        a path to a TOML config (as :meth:`from_config`); keyword overrides replace settings
        fields."""
        return cls(case_settings(case, **overrides))

    @property
    def bounds(self):
        """(lower, upper): the scaled box, [0, 1] for every variable."""
        return np.zeros(self.num_variables), np.ones(self.num_variables)

    @property
    def num_variables(self) -> int:
        """1 + 2 n_cp: rpm, then the chord and twist control points of the case's rotor."""
        return 1 + 2 * self._num_cp

    def control_point_groups(self):
        """Index groups of the design vector that are PCHIP control points of one curve."""
        n = self._num_cp
        return [list(range(1, 1 + n)), list(range(1 + n, 1 + 2 * n))]

    def control_point_bends(self):
        """Per control_point_groups curve, the way a plateau of tied control points is bent
        apart by the optimizer's restart (+1 up, -1 down): the way its concavity constraint
        allows, chord concave down (c'' <= 0), twist concave up (theta'' >= 0)."""
        return [1.0, -1.0]

    def initial_point(self) -> np.ndarray:
        return self._x0.copy()

    def _scaled_within_bounds(self, design, what: str) -> np.ndarray:
        """Scaled x of a design, clipped to [0, 1] after a check that it lies within the bounds."""
        x = self.x_from_design(design)
        if np.any(x < -1e-12) or np.any(x > 1 + 1e-12):
            raise ValueError(f"{what} lies outside the bounds (scaled x = {x})")
        return np.clip(x, 0.0, 1.0)

    def reference_point(self) -> np.ndarray | None:
        """Scaled x of the reference design, or None where the initial design is the reference."""
        return None if self._x_reference is None else self._x_reference.copy()

    def physical_from_x(self, x) -> np.ndarray:
        """(13,) physical values: rpm, chord_cp [m], twist_cp [rad]."""
        return self._lower_phys + self._span_phys * np.asarray(x, dtype=np.float64)

    def design_from_x(self, x) -> Design:
        x = self.check_x(x)
        p = self.physical_from_x(x)
        n = self._num_cp
        return Design(rpm_to_omega(p[0]), p[1 : 1 + n], p[1 + n :], cp_radii=self._cp_radii)

    def x_from_design(self, design: Design) -> np.ndarray:
        p = np.concatenate([[float(omega_to_rpm(design.omega))], np.asarray(design.chord_cp),
                            np.asarray(design.twist_cp)])
        return (p - self._lower_phys) / self._span_phys

    def _design_traced(self, x):
        return design_from_scaled(x, self.settings)

    def check_x(self, x) -> np.ndarray:
        """x as a float64 (13,) array; ValueError naming ``x`` when it is not numeric, has
        another shape or is not finite."""
        return checked_design_vector(x, self.num_variables)

    # ---- the compiled function ---------------------------------------------------------
    def _output_vector(self, x):
        out = analyze(self._design_traced(x), self.settings, with_oaspl=self._with_oaspl)
        return jnp.stack([out[k] for k in OUTPUT_NAMES])

    def _evaluate_cached(self, x, need_jacobian: bool):
        """(values (7,), jacobian (7, 13) or None) at x through the one-point cache.

        A value-only request at a new x runs the value program (no reverse pass); a Jacobian
        request runs the full program unless x is cached with its Jacobian. The values first
        computed at x are kept, so repeated requests at x return identical numbers.
        ``num_evaluations`` counts the distinct points evaluated, ``num_gradient_evaluations``
        the Jacobians computed. Raises FloatingPointError (naming x) on non-finite outputs.
        """
        x = self.check_x(x)
        c = self._cache
        same = c.x is not None and np.array_equal(c.x, x)
        if same and (c.jacobian is not None or not need_jacobian):
            return c.values, c.jacobian
        if need_jacobian:
            self._cache = self._full_evaluation(x, c if same else None)
            self.num_gradient_evaluations += 1
        else:
            self._cache = self._value_evaluation(x)
        self.num_evaluations += 0 if same else 1
        return self._cache.values, self._cache.jacobian

    def _value_evaluation(self, x) -> _Cache:
        """A cache entry with the values at x only: one call of the value program, one
        transfer of its flat (8,) result (outputs, reported OASPL)."""
        flat = np.asarray(self._values(x))
        values = flat[:len(OUTPUT_NAMES)]
        reported = float(flat[-1]) if self._oaspl_in_pass else None
        self._raise_if_not_finite(x, values, reported)
        station_g = None if self._station_rows is None else np.asarray(self._station_rows(x)[0])
        return _Cache(x.copy(), values, None, station_g, None, reported)

    def _full_evaluation(self, x, cached: _Cache | None) -> _Cache:
        """A cache entry with values, Jacobian and station derivatives at x: one call of the
        full program, one transfer of its flat result; ``cached`` (values at x) keeps its
        values."""
        flat = np.asarray(self._outputs_and_jacobian(x))
        n_out, n_x, n_p = len(OUTPUT_NAMES), self.num_variables, self._num_primary
        parts = np.split(flat, np.cumsum([n_out, n_out * n_x, 1, n_p]))
        values, jac = parts[0], parts[1].reshape(n_out, n_x)
        primary, d_primary_dz = parts[3], parts[4].reshape(n_p, -1)
        reported = float(parts[2][0]) if self._oaspl_in_pass else None
        self._raise_if_not_finite(x, values, reported, jac)
        if cached is not None:
            values, reported = cached.values, cached.reported_oaspl
        station_g = station_dg = None
        if self._station_rows is not None:
            station_g, station_dg = (np.asarray(a) for a in self._station_rows(x))
        return _Cache(x.copy(), values, jac, station_g, station_dg, reported, primary, d_primary_dz)

    @staticmethod
    def _raise_if_not_finite(x, values, reported=None, jac=None):
        if not np.all(np.isfinite(values)) or (jac is not None and not np.all(np.isfinite(jac))):
            raise FloatingPointError(f"non-finite model output at x = {x.tolist()}: {values} (a NaN "
                                     "OASPL means an invalid acoustic evaluation: a source moving "
                                     "supersonically toward the microphone, Mr >= 1, or an observer "
                                     "window outside the source samples)")
        if reported is not None and not np.isfinite(reported):
            raise FloatingPointError(f"non-finite OASPL at x = {x.tolist()} (supersonic source, "
                                     "Mr >= 1, or an observer window outside the source samples)")

    def _outputs(self, x):
        return self._evaluate_cached(x, need_jacobian=False)[0]

    # ---- objective and constraints -----------------------------------------------------
    def _assemble(self, values, jac, station_g=None, station_dg=None):
        """(f, g, df, dg) from the outputs (7,) and their Jacobian (7, 13); with ``jac``
        None, (f, g) only (df, dg None)."""
        if jac is None:
            f, g, _, _ = self._assemble(values, np.zeros((len(values), self.num_variables)), station_g)
            return f, g, None, None
        v = dict(zip(OUTPUT_NAMES, values))
        j = dict(zip(OUTPUT_NAMES, jac))
        f, df = -v["efficiency"], -j["efficiency"]
        g, dg = [], []
        station = 0
        for name in self.constraint_names:
            if name.endswith("]"):  # a per-station concavity row, in constraint_names order
                g.append(station_g[station])
                dg.append(station_dg[station] if station_dg is not None else np.zeros(self.num_variables))
                station += 1
            elif name == "thrust":
                g.append((v["thrust"] - self.thrust_target) / self.thrust_target)
                dg.append(j["thrust"] / self.thrust_target)
            elif name == "chord_concavity":
                g.append(v["chord_curvature"])
                dg.append(j["chord_curvature"])
            elif name == "twist_concavity":
                g.append(-v["twist_curvature"])
                dg.append(-j["twist_curvature"])
            elif name == "oaspl":
                g.append(v["oaspl"] - self.oaspl_limit)
                dg.append(j["oaspl"])
        return float(f), np.asarray(g), np.asarray(df), np.asarray(dg)

    def objective_and_constraints(self, x, gradients: bool = True):
        """(f, g, df, dg): f scalar (minimized), g (m,), df (13,), dg (m, 13); df, dg None
        when ``gradients`` is False. Feasible: g == 0 ("eq"), g <= 0 ("ineq")."""
        values, jac = self._evaluate_cached(x, need_jacobian=gradients)
        c = self._cache
        f, g, df, dg = self._assemble(values, jac if gradients else None, c.station_g, c.station_dg)
        return (f, g, df, dg) if gradients else (f, g, None, None)

    def one_sided_gradients(self, x, index: int, sign: float, eps: float = 1e-8):
        """(df (13,), dg (m, 13)) on the smooth piece that a move of ``x[index]`` by
        ``sign`` * eps enters: the derivatives at x on the other side of a PCHIP kink (tied
        control points), to O(eps), without a run of the aerodynamic model.

        The models see a design only through :func:`station_inputs` (omega and the chord and
        twist at the stations) and are smooth there; the kink is in the spline. So the model's
        derivatives with respect to its station inputs are taken at x (one evaluation, shared
        with the optimizer's own at x through the cache) and chained with the geometry's
        derivatives at x + sign eps e_index. Used by the one-sided tie check
        (:func:`proprotor_jax.optimizers.ties.one_sided_tie_check`).
        """
        x = self.check_x(x)
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < x.size:
            raise ValueError(f"index must be an integer in [0, {x.size}), got {index!r}")
        if sign not in (1.0, -1.0):
            raise ValueError(f"sign must be +1 or -1, got {sign!r}")
        if not (np.isfinite(eps) and 0 < eps <= 1e-4):
            raise ValueError(f"eps must be in (0, 1e-4], got {eps!r}")
        self._evaluate_cached(x, need_jacobian=True)
        c = self._cache
        probe = x.copy()
        probe[index] += sign * eps
        values, jac = (np.asarray(a) for a in _compiled_chained_jacobian(self.settings, self._with_oaspl)(
            jnp.asarray(probe), jnp.asarray(c.primary), jnp.asarray(c.d_primary_dz)))
        station_g = station_dg = None
        if self._station_rows is not None:
            station_g, station_dg = (np.asarray(a) for a in self._station_rows(jnp.asarray(probe)))
        _, _, df, dg = self._assemble(values, jac, station_g, station_dg)
        return df, dg

    def traced_objective_and_constraints(self, x):
        """(f, g) as JAX values of a traced x: for optimizers that differentiate their own
        merit function (the augmented Lagrangian). Same definitions as above."""
        v = dict(zip(OUTPUT_NAMES, self._output_vector(x)))
        g = []
        if self._station_rows is not None:
            rows = _station_concavity_rows(design_from_scaled(x, self.settings), self.settings)
        station = 0
        for name in self.constraint_names:
            if name.endswith("]"):
                g.append(rows[station])
                station += 1
            elif name == "thrust":
                g.append((v["thrust"] - self.thrust_target) / self.thrust_target)
            elif name == "chord_concavity":
                g.append(v["chord_curvature"])
            elif name == "twist_concavity":
                g.append(-v["twist_curvature"])
            elif name == "oaspl":
                g.append(v["oaspl"] - self.oaspl_limit)
        return -v["efficiency"], jnp.stack(g)

    def evaluate(self, x) -> dict:
        """Physical outputs at x: efficiency, thrust, torque, power, oaspl, curvature measures,
        rpm, chord_cp, twist_cp, the constraint values and the objective."""
        values, _ = self._evaluate_cached(x, need_jacobian=False)
        out = dict(zip(OUTPUT_NAMES, values.tolist()))
        if not self._with_oaspl:
            out["oaspl"] = self._reported_oaspl(x) if self._report_oaspl else None
        design = self.design_from_x(x)
        c = self._cache
        f, g, _, _ = self._assemble(values, None, c.station_g)
        out.update(rpm=float(omega_to_rpm(design.omega)), omega=float(design.omega),
                   chord_cp=np.asarray(design.chord_cp).tolist(), twist_cp=np.asarray(design.twist_cp).tolist(),
                   objective=f, constraints=dict(zip(self.constraint_names, g.tolist())))
        return out

    def _reported_oaspl(self, x) -> float:
        """OASPL [dB] of the reports at the cached x when it is not a constraint: from the
        model's pass (lattice) or computed now and cached (BEMT). Raises FloatingPointError
        when it is not finite."""
        c = self._cache
        if c.reported_oaspl is None:
            c.reported_oaspl = self.oaspl(c.x)
            self._raise_if_not_finite(c.x, c.values, c.reported_oaspl)
        return c.reported_oaspl

    def progress_report(self, x) -> dict:
        """What each optimizer history record stores and each progress line prints at x: rpm,
        efficiency, thrust [N] and oaspl [dB] (None where not computed). From the cached
        evaluation at x (:meth:`evaluate`)."""
        values = self.evaluate(x)
        return {k: values[k] for k in ("rpm", "efficiency", "thrust", "oaspl")}

    def oaspl(self, x) -> float:
        """OASPL [dB] at the case's microphone for design x (forward only, compiled once)."""
        if not acoustics_available():
            raise ValueError("oaspl needs proprotor_jax.acoustics, which is not available")
        return float(_compiled_oaspl(self.settings)(self.check_x(x)))

    def details(self, x) -> dict:
        """Per-station distributions (radii, chord, twist, Np, Tp, alpha, cl, cd, ...) at x.
        Compiled on first use; for plots and reports, not for the optimizer."""
        if self._details is None:
            self._details = jax.jit(lambda xx: analyze(self._design_traced(xx), self.settings,
                                                       with_oaspl=self._with_oaspl, details=True))
        return {k: np.asarray(v) for k, v in self._details(jnp.asarray(self.check_x(x))).items()}

    def summary(self, x) -> dict:
        """The fields result.json reports for a design: rpm, efficiency, thrust, oaspl, cps."""
        e = self.evaluate(x)
        return {k: e[k] for k in ("rpm", "efficiency", "thrust", "torque", "oaspl", "chord_cp", "twist_cp")}


def _physical_bounds(settings: CaseSettings):
    """(lower, upper - lower) of the 1 + 2 n_cp physical variables: rpm, chord_cp [m],
    twist_cp [rad]."""
    n = settings.rotor.num_control_points
    lo = np.concatenate([[settings.rpm_bounds[0]], np.full(n, settings.chord_bounds[0]),
                         np.full(n, settings.twist_bounds[0])])
    hi = np.concatenate([[settings.rpm_bounds[1]], np.full(n, settings.chord_bounds[1]),
                         np.full(n, settings.twist_bounds[1])])
    return lo, hi - lo


def design_from_scaled(x, settings: CaseSettings) -> Design:
    """The :class:`~proprotor_jax.geometry.Design` of a scaled design vector.

    Args:
        x: (1 + 2 n_cp,) scaled design vector in [0, 1] (rpm, chord_cp[n_cp], twist_cp[n_cp],
            n_cp = ``settings.rotor.num_control_points``; 13 for the study); traceable, and
            values outside [0, 1] map affinely beyond the bounds (no clipping).
        settings: the case, whose ``rpm_bounds``, ``chord_bounds`` [m] and ``twist_bounds``
            [rad] define the map p = lower + (upper - lower) x.

    Returns:
        Design with omega [rad/s], chord_cp [m], twist_cp [rad] at the control-point radii of
        ``settings.rotor``. Differentiable in ``x``.
    """
    n = settings.rotor.num_control_points
    lower, span = _physical_bounds(settings)
    p = jnp.asarray(lower) + jnp.asarray(span) * x
    return Design(rpm_to_omega(p[0]), p[1 : 1 + n], p[1 + n :], cp_radii=settings.rotor.cp_radii)


def _output_vector(x, primary, settings: CaseSettings, with_oaspl: bool):
    """(7,) outputs (OUTPUT_NAMES) of scaled x and the model's primary outputs (thrust [N],
    torque [N m][, OASPL [dB]]): the cheap, geometry-only part."""
    oaspl = primary[2] if with_oaspl else jnp.zeros(())
    out = derived_outputs(design_from_scaled(x, settings), settings, primary[0], primary[1], oaspl)
    return jnp.stack([out[k] for k in OUTPUT_NAMES])


def _chained_jacobian(x, primary, d_primary_dz, settings: CaseSettings, with_oaspl: bool):
    """(outputs (7,), d outputs / dx (7, 13)) from the model's derivatives with respect to its
    station inputs, d_primary_dz (n_primary, 1 + 2 n), chained with the derivatives of the
    geometry (PCHIP) and of the derived outputs at x (forward mode: 13 inputs, geometry only)."""
    def stations(xx):
        return station_inputs(design_from_scaled(xx, settings), settings)

    def outputs(xx, pp):
        return _output_vector(xx, pp, settings, with_oaspl)

    dz_dx = jax.jacfwd(stations)(x)  # (1 + 2 n, 13)
    d_x, d_p = jax.jacfwd(outputs, argnums=(0, 1))(x, primary)
    return outputs(x, primary), d_x + d_p @ (d_primary_dz @ dz_dx)


def _compiled_outputs_and_jacobian(settings: CaseSettings, with_oaspl: bool, report_oaspl: bool):
    """The full compiled function of a case: x (13,) -> one flat float64 array, the
    concatenation of outputs (7,), d outputs / dx (7, 13) row-major, reported OASPL [dB] (1,)
    (NaN unless ``report_oaspl`` and not ``with_oaspl``), primary outputs (n_primary,) and
    their derivatives with respect to the station inputs (n_primary, 1 + 2 n) row-major
    (n_primary = 3 with ``with_oaspl``, else 2). One array: one transfer to the host.

    Cached by the settings' :meth:`~proprotor_jax.settings.CaseSettings.compile_key`, so every
    DesignProblem of the same model in a process shares one compilation (an edit of the
    name, the description, the design sources, the targets or the optimizer options compiles
    nothing). One forward pass of the model and one vectorized reverse
    pass over its primary outputs only (thrust, torque and, when constrained, OASPL: two or
    three cotangents, not seven), taken with respect to the model's own inputs
    (:func:`station_inputs`); the geometry and the outputs derived from the primary ones
    (efficiency, power, concavity) are chained on by forward mode, which costs nothing next to
    the model. The station derivatives are returned so that derivatives on the other side of
    a PCHIP kink (the one-sided tie check) cost no model run
    (:meth:`DesignProblem.one_sided_gradients`).
    """
    return _outputs_and_jacobian_program(settings.compile_key(), with_oaspl, report_oaspl)


@functools.lru_cache(maxsize=32)
def _outputs_and_jacobian_program(key: CompileKey, with_oaspl: bool, report_oaspl: bool):
    settings = key.settings
    primary_names = ("thrust", "torque", "oaspl") if with_oaspl else ("thrust", "torque")
    # OASPL for the reports, when it is not a constraint: computed in the same forward pass
    # from the same loads, never differentiated (no cotangent), so it costs the F1A forward
    # only instead of a second run of the aerodynamic model
    reported = report_oaspl and not with_oaspl

    def primary_of_stations(z):
        rotor, omega = _rotor_from_station_inputs(z, settings)
        out = rotor_aerodynamics_and_noise(rotor, omega, settings, with_oaspl=with_oaspl or reported)
        return jnp.stack([out[k] for k in primary_names]), jax.lax.stop_gradient(out["oaspl"])

    def outputs_and_jacobian(x):
        z = station_inputs(design_from_scaled(x, settings), settings)
        if with_oaspl and settings.model == "bemt":
            primary, d_primary_dz = _bemt_noise_station_derivatives(z, settings)
            oaspl = primary[2]
        else:
            primary, vjp, oaspl = jax.vjp(primary_of_stations, z, has_aux=True)
            d_primary_dz = jax.vmap(vjp)(jnp.eye(primary.shape[0]))[0]  # (n_primary, 1 + 2 n)
        values, jac = _chained_jacobian(x, primary, d_primary_dz, settings, with_oaspl)
        reported_oaspl = oaspl if reported else jnp.full((), jnp.nan)
        return jnp.concatenate([values, jac.ravel(), reported_oaspl[None], primary, d_primary_dz.ravel()])

    return jax.jit(outputs_and_jacobian)


def _bemt_noise_station_derivatives(z, settings: CaseSettings):
    """(thrust, torque, noise) (3,) and their derivatives with respect to the station inputs
    z (3, 1 + 2 n), BEMT with a noise constraint. The acoustics is reversed once, with the one
    cotangent of the noise (a reverse pass of the whole chain per output would push the zero
    cotangents of thrust and torque through it too); its derivatives with respect to the BEMT
    solution then join the thrust and torque cotangents in one vectorized reverse pass of the
    BEMT (three cotangents of the cheap part)."""
    def aero(zz):
        rotor, omega = _rotor_from_station_inputs(zz, settings)
        sol = rotor_aerodynamics(rotor, omega, settings)["aero"]
        solution, rest = eqx.partition(sol, eqx.is_inexact_array)
        return (jnp.stack([sol.thrust, sol.torque]), solution), rest

    (thrust_torque, solution), aero_vjp, rest = jax.vjp(aero, z, has_aux=True)

    def noise(zz, sol_float):
        rotor, omega = _rotor_from_station_inputs(zz, settings)
        return rotor_noise(rotor, omega, settings, eqx.combine(sol_float, rest))

    level, noise_vjp = jax.vjp(noise, z, solution)
    dnoise_dz, dnoise_dsol = noise_vjp(jnp.ones_like(level))
    rows = jnp.eye(3, 2)  # thrust, torque, noise cotangents of (thrust, torque)
    sol_rows = jax.tree.map(lambda d: jnp.stack([jnp.zeros_like(d), jnp.zeros_like(d), d]), dnoise_dsol)
    dz = jax.vmap(aero_vjp)((rows, sol_rows))[0]
    return jnp.concatenate([thrust_torque, level[None]]), dz.at[2].add(dnoise_dz)


def _compiled_oaspl(settings: CaseSettings):
    """jit(x (13,) -> the case's noise metric [dB], forward only): the reported OASPL of a
    BEMT case, shared by every DesignProblem of the model in a process."""
    return _oaspl_program(settings.compile_key())


@functools.lru_cache(maxsize=32)
def _oaspl_program(key: CompileKey):
    settings = key.settings
    return jax.jit(lambda x: analyze(design_from_scaled(x, settings), settings, with_oaspl=True)["oaspl"])


def _compiled_values(settings: CaseSettings, with_oaspl: bool, report_oaspl: bool):
    """The value-only compiled function of a case: x (13,) -> (8,) float64, the outputs
    (OUTPUT_NAMES) then the reported OASPL [dB] (NaN unless ``report_oaspl`` and not
    ``with_oaspl``). The forward pass of :func:`_compiled_outputs_and_jacobian` without its
    reverse pass: what a line search's trial points need."""
    return _values_program(settings.compile_key(), with_oaspl, report_oaspl)


@functools.lru_cache(maxsize=32)
def _values_program(key: CompileKey, with_oaspl: bool, report_oaspl: bool):
    settings = key.settings
    reported = report_oaspl and not with_oaspl

    def values(x):
        design = design_from_scaled(x, settings)
        model = aerodynamics_and_noise(design, settings, with_oaspl=with_oaspl or reported)
        oaspl = model["oaspl"] if with_oaspl else jnp.zeros(())
        out = derived_outputs(design, settings, model["thrust"], model["torque"], oaspl)
        reported_oaspl = model["oaspl"] if reported else jnp.full((), jnp.nan)
        return jnp.stack([out[k] for k in OUTPUT_NAMES] + [reported_oaspl])

    return jax.jit(values)


def _compiled_chained_jacobian(settings: CaseSettings, with_oaspl: bool):
    """jit of :func:`_chained_jacobian` (geometry only: compiles and runs in milliseconds)."""
    return _chained_jacobian_program(settings.compile_key(), with_oaspl)


@functools.lru_cache(maxsize=32)
def _chained_jacobian_program(key: CompileKey, with_oaspl: bool):
    settings = key.settings
    return jax.jit(lambda x, primary, d_primary_dz: _chained_jacobian(x, primary, d_primary_dz,
                                                                      settings, with_oaspl))


def load_initial_design(settings: CaseSettings) -> Design:
    """The starting design that ``settings.initial_design`` names.

    ``"baseline"`` gives the study's propeller at ``settings.initial_rpm``; any other value is a
    path to a result.json whose ``final`` design (rpm, chord_cp [m], twist_cp [rad]) is used.

    Raises:
        ValueError: naming ``initial_design`` when the path is not a file.
    """
    return _design_from_source(settings.initial_design, settings, "initial_design")


def _design_from_source(source: str, settings: CaseSettings, argument: str) -> Design:
    """"baseline" (the study's propeller at settings.initial_rpm) or the final design of a
    result.json; ``argument`` names the setting in error messages."""
    if source == "baseline":
        return settings.rotor.baseline_design(settings.initial_rpm)
    path = pathlib.Path(source)
    if not path.is_file():
        raise ValueError(f"{argument}: no result file at {str(path)!r}")
    return design_from_result(path, settings.rotor)


def design_from_result(path, rotor: RotorConfig | None = None) -> Design:
    """The ``final`` design (rpm, chord_cp [m], twist_cp [rad]) of a result.json that
    ``proprotor-jax optimize`` wrote, on the control-point radii of ``rotor`` (the case's
    ``settings.rotor``; default ``RotorConfig()``, the study's propeller).

    Raises:
        ValueError: naming ``path`` when it is not a file or its design has another number
            of control points than ``rotor``.
    """
    rotor = RotorConfig() if rotor is None else rotor
    path = pathlib.Path(path)
    if not path.is_file():
        raise ValueError(f"path: no result file at {str(path)!r}")
    final = json.loads(path.read_text())["final"]
    if len(final["chord_cp"]) != rotor.num_control_points:
        raise ValueError(f"path: {str(path)!r} holds {len(final['chord_cp'])} control points per curve, "
                         f"the rotor {rotor.num_control_points}")
    return Design(rpm_to_omega(final["rpm"]), final["chord_cp"], final["twist_cp"], rotor.cp_radii)


def experiments_dir() -> pathlib.Path:
    """Repository convenience: the experiments/ folder of a source checkout (the configs of
    the study's cases), the folder beside the package. It does not exist in a non-editable
    install; there, give configs by path (:meth:`DesignProblem.from_config`)."""
    return pathlib.Path(__file__).resolve().parents[1] / "experiments"
