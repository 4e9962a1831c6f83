"""The traced model of the multi-point BEMT design problem (:mod:`proprotor_jax.multipoint`):
one shared blade, several operating points, as jit-compiled functions of the physical design
vector p with exact derivatives.

Data flow:

    p = (rpm_1[, collective_1], ..., rpm_k[, collective_k], chord_cp[n_cp], twist_cp[n_cp])
      --PCHIP--> shared Rotor --+ collective_i on every station's twist--> BEMT at point i
      --> thrust_i, torque_i [--compact F1A at point i's observers, KS max--> OASPL_i]
      --> power_i = Q_i Omega_i, efficiency_i = T_i V_i / P_i,
          figure of merit_i = T_i^1.5 / (sqrt(2 rho_i A) P_i) (A = pi R_tip^2),
          helical tip Mach_i = sqrt((Omega_i R_tip)^2 + V_i^2) / c_i; concavity of the blade

Gradients: per point one reverse pass of (thrust, torque[, OASPL]) with respect to p (two or
three cotangents); the derived outputs are chained on by forward mode (cheap, no model run).
The compiled programs are cached per compile key (:class:`ProgramKey`): settings that differ
only in what the host applies (weights, targets, limits, names) share them.
"""


from __future__ import annotations

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from . import acoustics, bemt
from .atmosphere import Atmosphere
from .constraints import ks_max, ks_min, second_derivative
from .geometry import Design, rotor_from_design
from .multipoint_config import MultipointSettings
from .performance import propulsive_efficiency

#: outputs of every point, in the order of the output vector (then "oaspl" and "alpha_max"
#: where limited)
POINT_OUTPUTS = ("thrust", "torque", "power", "efficiency", "figure_of_merit", "tip_mach")

#: how often each compiled program has been traced in this process (no-retrace tests read it)
TRACES = {"jacobian": 0, "values": 0, "reported": 0}

#: KS parameter [1/deg] of the stall-margin aggregate over stations (OperatingPoint.alpha_limit_deg)
ALPHA_KS_RHO = 10.0


def figure_of_merit(thrust, power, density, disk_area):
    """Hover figure of merit FM = T^1.5 / (sqrt(2 rho A) P) [-] (momentum theory's ideal
    induced power over the shaft power). thrust [N], power [W], density [kg/m^3], disk_area
    [m^2]. 0 where T <= 0 or P <= 0, where it is undefined (:meth:`MultipointProblem.evaluate`
    reports None there); the inner ``where`` keeps the unused branch's gradient finite."""
    ok = (thrust > 0) & (power > 0)
    t = jnp.where(ok, thrust, 1.0)
    return jnp.where(ok, t**1.5 / (jnp.sqrt(2.0 * density * disk_area) * jnp.where(ok, power, 1.0)), 0.0)


def helical_tip_mach(omega, v_inf, tip_radius, speed_of_sound):
    """sqrt((Omega R)^2 + V^2) / c0 [-]: omega [rad/s], v_inf [m/s], tip_radius [m], c0 [m/s]."""
    return jnp.sqrt((omega * tip_radius) ** 2 + v_inf**2) / speed_of_sound


def with_regime(row: dict) -> dict:
    """A point's reported outputs with ``regime``: "propulsive" where thrust and shaft power
    are > 0; otherwise "no thrust" or "windmilling" and the figure of merit and efficiency,
    undefined there, None (the traced outputs hold 0 there, which only the optimizer sees)."""
    if row["thrust"] > 0 and row["power"] > 0:
        return {**row, "regime": "propulsive"}
    regime = "no thrust" if row["thrust"] <= 0 else "windmilling"
    return {**row, "regime": regime, "figure_of_merit": None, "efficiency": None}


# ---- the design vector ----------------------------------------------------------------------
def variable_names(settings: MultipointSettings) -> tuple:
    """Names of the design variables in x order: "<point>.rpm", "<point>.collective",
    "chord_cp[j]", "twist_cp[j]"."""
    names = []
    for p in settings.points:
        names.append(f"{p.name}.rpm")
        if p.has_collective:
            names.append(f"{p.name}.collective")
    n = settings.rotor.num_control_points
    return tuple(names + [f"chord_cp[{j}]" for j in range(n)] + [f"twist_cp[{j}]" for j in range(n)])


def physical_bounds(settings: MultipointSettings):
    """(lower, upper), each (n,) float64: rpm [rev/min], collective [rad], chord [m], twist [rad]."""
    lo, hi = [], []
    for p in settings.points:
        lo.append(p.rpm_bounds[0])
        hi.append(p.rpm_bounds[1])
        if p.has_collective:
            lo.append(np.deg2rad(p.collective_bounds_deg[0]))
            hi.append(np.deg2rad(p.collective_bounds_deg[1]))
    n = settings.rotor.num_control_points
    lo += [settings.chord_bounds[0]] * n + [settings.twist_bounds[0]] * n
    hi += [settings.chord_bounds[1]] * n + [settings.twist_bounds[1]] * n
    return np.asarray(lo, float), np.asarray(hi, float)


def split_physical(p, settings: MultipointSettings):
    """(omegas (k,) [rad/s], collectives (k,) [rad], chord_cp [m], twist_cp [rad]) of a
    physical vector p (traceable); a point without a collective variable gets 0."""
    omegas, collectives, i = [], [], 0
    for point in settings.points:
        omegas.append(p[i] * (jnp.pi / 30.0))
        i += 1
        if point.has_collective:
            collectives.append(p[i])
            i += 1
        else:
            collectives.append(jnp.zeros((), p.dtype))
    n = settings.rotor.num_control_points
    return jnp.stack(omegas), jnp.stack(collectives), p[i:i + n], p[i + n:i + 2 * n]


def blade(chord_cp, twist_cp, settings: MultipointSettings):
    """The shared blade's :class:`~proprotor_jax.Rotor` (PCHIP at ``num_stations`` stations)."""
    r = settings.rotor
    design = Design(jnp.asarray(1.0), chord_cp, twist_cp, cp_radii=r.cp_radii)  # omega unused here
    return rotor_from_design(design, num_stations=settings.num_stations, polar=r.polar_table(),
                             hub_radius=r.hub_radius, tip_radius=r.tip_radius, num_blades=r.num_blades)


def baseline_physical(settings: MultipointSettings, rpms=None, collectives_rad=None) -> np.ndarray:
    """(n,) physical p of the rotor's baseline blade at the points' initial rpm and collective
    (or the given ``rpms`` [rev/min] and ``collectives_rad`` [rad], one per point; a point
    without a collective variable skips its entry)."""
    base = settings.rotor.baseline_design(1000.0)  # rpm unused: the blade only
    p = []
    for i, point in enumerate(settings.points):
        p.append(point.initial_rpm if rpms is None else rpms[i])
        if point.has_collective:
            p.append(np.deg2rad(point.initial_collective_deg) if collectives_rad is None else collectives_rad[i])
    return np.concatenate([p, np.asarray(base.chord_cp), np.asarray(base.twist_cp)])


def point_air(point) -> Atmosphere:
    return Atmosphere(point.density, point.speed_of_sound, point.viscosity)


# ---- the traced physics ---------------------------------------------------------------------
def point_solution(p, settings: MultipointSettings, index: int):
    """(rotor with the point's collective, omega [rad/s], BEMT solution) at point ``index``."""
    omegas, collectives, chord_cp, twist_cp = split_physical(p, settings)
    rotor = blade(chord_cp, twist_cp, settings)
    rotor = eqx.tree_at(lambda r: r.twist, rotor, rotor.twist + collectives[index])
    point = settings.points[index]
    sol = bemt.solve(rotor, v_inf=point.v_inf, omega=omegas[index], air=point_air(point),
                     mach_correction=settings.mach_correction, iterations=40)
    return rotor, omegas[index], sol


def point_oaspl(rotor, omega, sol, point):
    """Tonal OASPL [dB] of the BEMT loads at the point's observers (compact F1A), KS max over
    observers (rho = point.noise_ks_rho [1/dB]; exact for one observer). NaN, not an error,
    for an invalid acoustic evaluation (supersonic source, observer window)."""
    levels = acoustics.rotor_oaspl(rotor, sol.Np, sol.Tp, omega, point.v_inf, jnp.asarray(point.observers),
                                   air=point_air(point), observer_moves_with_rotor=point.observer_moves_with_rotor,
                                   check="nan")
    return ks_max(levels, point.noise_ks_rho)


def point_primary(p, settings: MultipointSettings, index: int):
    """(2..4,) thrust [N], torque [N m], then the OASPL [dB] where the point limits it and the
    KS max over stations of |alpha| [deg] (of alpha and -alpha) where it has an alpha limit.
    Both signs: a hover station at negative local pitch can take the BEMT's reversed-flow root
    (phi near 180 deg, alpha near -180 deg: thrust at almost no torque, a figure of merit far
    above 1), which an upper limit alone would let the optimizer exploit."""
    rotor, omega, sol = point_solution(p, settings, index)
    point = settings.points[index]
    out = [sol.thrust, sol.torque]
    if point.oaspl_constrained:
        out.append(point_oaspl(rotor, omega, sol, point))
    if point.alpha_limit_deg is not None:
        alpha = jnp.rad2deg(sol.alpha)
        out.append(ks_max(jnp.concatenate([alpha, -alpha]), ALPHA_KS_RHO))
    return jnp.stack(out)


def output_names(settings: MultipointSettings) -> tuple:
    """Names of the output vector: per point "<point>.<POINT_OUTPUTS>" (and "<point>.oaspl"
    where limited), then "chord_curvature", "twist_curvature" (KS measures) and the interior
    stations' "chord_d2[i]", "twist_d2[i]" (normalized curvature rows)."""
    names = []
    for p in settings.points:
        names += [f"{p.name}.{k}" for k in POINT_OUTPUTS]
        if p.oaspl_constrained:
            names.append(f"{p.name}.oaspl")
        if p.alpha_limit_deg is not None:
            names.append(f"{p.name}.alpha_max")
    interior = range(1, settings.num_stations - 1)
    return tuple(names + ["chord_curvature", "twist_curvature"] + [f"chord_d2[{i}]" for i in interior]
                 + [f"twist_d2[{i}]" for i in interior])


def derived_outputs(p, primary, settings: MultipointSettings):
    """The output vector (:func:`output_names`) from p and the points' concatenated primary
    outputs (:func:`point_primary`): geometry and algebra only, no model run."""
    omegas, _, chord_cp, twist_cp = split_physical(p, settings)
    tip = settings.rotor.tip_radius
    area = jnp.pi * tip**2
    out, k = [], 0
    for i, point in enumerate(settings.points):
        thrust, torque = primary[k], primary[k + 1]
        power = torque * omegas[i]
        out += [thrust, torque, power, propulsive_efficiency(thrust, torque, omegas[i], point.v_inf),
                figure_of_merit(thrust, power, point.density, area),
                helical_tip_mach(omegas[i], point.v_inf, tip, point.speed_of_sound)]
        k += 2
        for limited in (point.oaspl_constrained, point.alpha_limit_deg is not None):
            if limited:
                out.append(primary[k])
                k += 1
    return jnp.concatenate([jnp.stack(out), concavity_outputs(chord_cp, twist_cp, settings)])


def concavity_outputs(chord_cp, twist_cp, settings: MultipointSettings):
    """(2 + 2 (n - 2),) KS chord and twist curvature measures, then the interior stations'
    c'' R^2 / c_ref and theta'' R^2 (as :func:`proprotor_jax.problem.derived_outputs`)."""
    rotor = blade(chord_cp, twist_cp, settings)
    tip, c_ref = settings.rotor.tip_radius, settings.rotor.reference_chord
    chord_d2 = second_derivative(rotor.chord, rotor.radii) * tip**2 / c_ref
    twist_d2 = second_derivative(rotor.twist, rotor.radii) * tip**2
    conservative = settings.ks_side == "conservative"
    ks = jnp.stack([ks_max(chord_d2, settings.ks_rho, bound="upper" if conservative else "lower"),
                    ks_min(twist_d2, settings.ks_rho, bound="lower" if conservative else "upper")])
    return jnp.concatenate([ks, chord_d2[1:-1], twist_d2[1:-1]])


def values_and_jacobian(p, settings: MultipointSettings):
    """(outputs (m,), d outputs / dp (m, n)): one reverse pass per point over its primary
    outputs, chained with the forward-mode derivatives of :func:`derived_outputs`."""
    primary, rows = [], []
    for i in range(len(settings.points)):
        value, vjp = jax.vjp(functools.partial(point_primary, settings=settings, index=i), p)
        primary.append(value)
        rows.append(jax.vmap(vjp)(jnp.eye(value.shape[0]))[0])
    primary, d_primary = jnp.concatenate(primary), jnp.concatenate(rows)
    values = derived_outputs(p, primary, settings)
    d_p, d_prim = jax.jacfwd(derived_outputs, argnums=(0, 1))(p, primary, settings)
    return values, d_p + d_prim @ d_primary


class ProgramKey:
    """Hashable stand-in for settings in the program caches: equal when the compile keys are."""

    __slots__ = ("settings", "key")

    def __init__(self, settings):
        self.settings, self.key = settings, settings.compile_key()

    def __eq__(self, other):
        return isinstance(other, ProgramKey) and self.key == other.key

    def __hash__(self):
        return hash(self.key)


@functools.lru_cache(maxsize=16)
def jacobian_program(key: ProgramKey):
    """jit(p -> (outputs, d outputs / dp)) of :func:`values_and_jacobian`, one per compile key."""
    settings = key.settings

    def program(p):
        TRACES["jacobian"] += 1
        return values_and_jacobian(p, settings)

    return jax.jit(program)


@functools.lru_cache(maxsize=16)
def values_program(key: ProgramKey):
    """jit(p -> outputs), the values of :func:`values_and_jacobian` without the Jacobian."""
    settings = key.settings

    def values(p):
        TRACES["values"] += 1
        primary = jnp.concatenate([point_primary(p, settings, i) for i in range(len(settings.points))])
        return derived_outputs(p, primary, settings)

    return jax.jit(values)


@functools.lru_cache(maxsize=16)
def reported_program(key: ProgramKey):
    """jit(p -> (2, k)): per point the OASPL [dB] (NaN where a point has no observers) and the
    largest |section angle of attack| [deg]; forward only, for the reports."""
    settings = key.settings

    def reported(p):
        TRACES["reported"] += 1
        levels, alphas = [], []
        for i, point in enumerate(settings.points):
            rotor, omega, sol = point_solution(p, settings, i)
            alphas.append(jnp.max(jnp.abs(jnp.rad2deg(sol.alpha))))
            levels.append(jnp.full((), jnp.nan) if point.observers is None else point_oaspl(rotor, omega, sol, point))
        return jnp.stack([jnp.stack(levels), jnp.stack(alphas)])

    return jax.jit(reported)


__all__ = ["ALPHA_KS_RHO", "POINT_OUTPUTS", "TRACES", "ProgramKey", "baseline_physical", "blade",
           "concavity_outputs", "derived_outputs", "figure_of_merit", "helical_tip_mach", "jacobian_program",
           "output_names", "physical_bounds", "point_air", "point_oaspl", "point_primary", "point_solution",
           "reported_program", "split_physical", "values_and_jacobian", "values_program", "variable_names",
           "with_regime"]
