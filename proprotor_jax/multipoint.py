"""A multi-point BEMT design problem: one shared blade, several operating points.

Data flow (one jit-compiled function of the physical design vector p, exact derivatives):

    p = (rpm_1[, collective_1], ..., rpm_k[, collective_k], chord_cp[n_cp], twist_cp[n_cp])
      --PCHIP--> shared Rotor --+ collective_i on every station's twist--> BEMT at point i
      --> thrust_i, torque_i [--compact F1A at point i's observers, KS max--> OASPL_i]
      --> power_i = Q_i Omega_i, efficiency_i = T_i V_i / P_i,
          figure of merit_i = T_i^1.5 / (sqrt(2 rho_i A) P_i) (A = pi R_tip^2),
          helical tip Mach_i = sqrt((Omega_i R_tip)^2 + V_i^2) / c_i; concavity of the blade

Design vector and scaling. x in [0, 1]^n maps affinely onto the physical box, p = lower +
(upper - lower) x (rpm [rev/min], collective [rad], chord [m], twist [rad]), as in
:mod:`proprotor_jax.problem`. The compiled function works in p; the scaling, the objective
weights, the thrust and noise targets and the tip Mach limits are applied on the host
(:meth:`MultipointProblem.objective_and_constraints`), so they change nothing compiled.

Objective and constraints (feasible: g == 0 for "eq", g <= 0 for "ineq"):

* f = sum_i w_i s_i q_i / ref_i (:class:`~proprotor_jax.multipoint_config.Objective`).
* "<point>.thrust": "equal": (T - T_req) / T_req = 0; "at_least": (T_req - T) / T_req <= 0.
* "<point>.tip_mach": M_tip / limit - 1 <= 0, where the point sets tip_mach_limit.
* "<point>.oaspl": (OASPL - limit) / 1 dB <= 0, where the point sets oaspl_limit_db.
* concavity (optional), as :mod:`proprotor_jax.problem` defines it: "chord_concavity" and
  "twist_concavity" (KS) or one row per interior station.

Gradients: per point one reverse pass of (thrust, torque[, OASPL]) with respect to p (two or
three cotangents); the derived outputs are chained on by forward mode (cheap, no model run).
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
from .multipoint_config import MultipointSettings, read_multipoint_config
from .optimizers.common import checked_design_vector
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


def _with_regime(row: dict) -> dict:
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


class _Key:
    """Hashable stand-in for settings in the program caches: equal when the compile keys are."""

    __slots__ = ("settings", "key")

    def __init__(self, settings):
        self.settings, self.key = settings, settings.compile_key()

    def __eq__(self, other):
        return isinstance(other, _Key) and self.key == other.key

    def __hash__(self):
        return hash(self.key)


@functools.lru_cache(maxsize=16)
def _jacobian_program(key: _Key):
    settings = key.settings

    def program(p):
        TRACES["jacobian"] += 1
        return values_and_jacobian(p, settings)

    return jax.jit(program)


@functools.lru_cache(maxsize=16)
def _values_program(key: _Key):
    settings = key.settings

    def values(p):
        TRACES["values"] += 1
        primary = jnp.concatenate([point_primary(p, settings, i) for i in range(len(settings.points))])
        return derived_outputs(p, primary, settings)

    return jax.jit(values)


@functools.lru_cache(maxsize=16)
def _reported_program(key: _Key):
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


class MultipointProblem:
    """A multi-point BEMT design problem (an
    :class:`~proprotor_jax.optimizers.protocol.OptimizationProblem`): ``pj.optimize`` (SLSQP),
    the KKT measures and the history/resume machinery work on it unchanged.

    Build with ``MultipointProblem(settings)`` or ``MultipointProblem.from_config(path)``.
    The start point is the rotor's baseline blade with each point's initial rpm and collective.
    Raises ValueError when the baseline lies outside the chord or twist bounds.
    """

    def __init__(self, settings: MultipointSettings):
        if not isinstance(settings, MultipointSettings):
            raise ValueError(f"settings must be a MultipointSettings, got {type(settings)}")  # noqa: TRY004
        self.settings = settings
        self.variable_names = variable_names(settings)
        self.output_names = output_names(settings)
        self._lower, self._upper = physical_bounds(settings)
        self._span = self._upper - self._lower
        key = _Key(settings)
        self._jacobian, self._values = _jacobian_program(key), _values_program(key)
        self._reported = _reported_program(key)
        self._index = {name: i for i, name in enumerate(self.output_names)}
        self._x0 = self._scaled_start()
        self.num_evaluations = 0
        self.num_gradient_evaluations = 0
        self._cache = (None, None, None)  # x, values, jacobian (dx)
        self.thrust_required = self._thrust_requirements()
        self.constraint_names, self.constraint_kinds = self._constraints()

    @classmethod
    def from_config(cls, path) -> "MultipointProblem":
        """The problem of a multi-point TOML config (ValueError naming file and key first)."""
        return cls(read_multipoint_config(path))

    # ---- construction helpers --------------------------------------------------------------
    def baseline_physical(self, rpms=None, collectives_rad=None) -> np.ndarray:
        """:func:`baseline_physical` of this problem's settings."""
        return baseline_physical(self.settings, rpms, collectives_rad)

    def _scaled_start(self) -> np.ndarray:
        x = (self.baseline_physical() - self._lower) / self._span
        if np.any(x < -1e-12) or np.any(x > 1 + 1e-12):
            bad = [n for n, v in zip(self.variable_names, x) if not -1e-12 <= v <= 1 + 1e-12]
            raise ValueError(f"rotor.baseline: the start design lies outside the bounds at {bad}")
        return np.clip(x, 0.0, 1.0)

    def _thrust_requirements(self) -> dict:
        """{point: required thrust [N]}; "baseline" is the baseline blade's BEMT thrust at the
        point's initial rpm and zero collective."""
        s = self.settings
        need = {}
        if any(p.thrust_N == "baseline" for p in s.points):
            p0 = self.baseline_physical(collectives_rad=[0.0] * len(s.points))
            v0 = np.asarray(self._values(jnp.asarray(p0)))
        for p in s.points:
            need[p.name] = float(v0[self._index[f"{p.name}.thrust"]]) if p.thrust_N == "baseline" else p.thrust_N
        return need

    def _constraints(self):
        s = self.settings
        names, kinds = [], []
        for p in s.points:
            names.append(f"{p.name}.thrust")
            kinds.append("eq" if p.thrust_kind == "equal" else "ineq")
            if p.tip_mach_limit is not None:
                names.append(f"{p.name}.tip_mach")
                kinds.append("ineq")
            if p.oaspl_constrained:
                names.append(f"{p.name}.oaspl")
                kinds.append("ineq")
            if p.alpha_limit_deg is not None:
                names.append(f"{p.name}.alpha_max")
                kinds.append("ineq")
        if s.concavity and s.concavity_form == "ks":
            names += ["chord_concavity", "twist_concavity"]
        elif s.concavity:
            interior = range(1, s.num_stations - 1)
            names += [f"chord_concavity[{i}]" for i in interior] + [f"twist_concavity[{i}]" for i in interior]
        kinds += ["ineq"] * (len(names) - len(kinds))
        return tuple(names), tuple(kinds)

    # ---- the protocol ---------------------------------------------------------------------
    @property
    def num_variables(self) -> int:
        return len(self.variable_names)

    @property
    def bounds(self):
        """(lower, upper): the scaled box [0, 1]^n."""
        return np.zeros(self.num_variables), np.ones(self.num_variables)

    def initial_point(self) -> np.ndarray:
        return self._x0.copy()

    def check_x(self, x) -> np.ndarray:
        """x as float64 (n,); ValueError naming ``x`` when not numeric, of another shape or not finite."""
        return checked_design_vector(x, self.num_variables)

    def physical_from_x(self, x) -> np.ndarray:
        """(n,) physical p: rpm [rev/min], collective [rad], chord_cp [m], twist_cp [rad]."""
        return self._lower + self._span * self.check_x(x)

    def x_from_physical(self, p) -> np.ndarray:
        """Scaled x of a physical vector p (the inverse of :meth:`physical_from_x`, no clipping)."""
        return (np.asarray(p, dtype=np.float64) - self._lower) / self._span

    def control_point_groups(self):
        n = self.settings.rotor.num_control_points
        start = self.num_variables - 2 * n
        return [list(range(start, start + n)), list(range(start + n, start + 2 * n))]

    def control_point_bends(self):
        """Chord concave down (+1), twist concave up (-1), as DesignProblem."""
        return [1.0, -1.0]

    def outputs(self, x, gradients: bool = False):
        """(values (m,), d values / dx (m, n) or None) at x (:attr:`output_names`), through a
        one-point cache. FloatingPointError naming x on non-finite outputs."""
        x = self.check_x(x)
        cx, values, jac = self._cache
        if cx is not None and np.array_equal(cx, x) and (jac is not None or not gradients):
            return values, jac
        p = jnp.asarray(self.physical_from_x(x))
        if gradients:
            v, dp = (np.asarray(a) for a in self._jacobian(p))
            jac = dp * self._span[None, :]
            self.num_gradient_evaluations += 1
        else:
            v, jac = np.asarray(self._values(p)), None
        if not (np.all(np.isfinite(v)) and (jac is None or np.all(np.isfinite(jac)))):
            raise FloatingPointError(f"non-finite multi-point output at x = {x.tolist()} (a NaN OASPL: "
                                     "a supersonic source or an observer window outside the samples)")
        if cx is None or not np.array_equal(cx, x):
            self.num_evaluations += 1
        self._cache = (x.copy(), v, jac)
        return v, jac

    def _assemble(self, values, jac):
        """(f, g, df, dg) from the outputs and their x-Jacobian (zeros where jac is None)."""
        jac = np.zeros((len(values), self.num_variables)) if jac is None else jac
        idx, s = self._index, self.settings
        f, df = 0.0, np.zeros(self.num_variables)
        for t in s.objective.terms:
            sign = 1.0 if t.kind == "power" else -1.0
            i = idx[f"{t.point}.{t.kind}"]
            f += t.weight * sign * values[i] / t.reference
            df = df + t.weight * sign * jac[i] / t.reference
        g, dg = [], []
        for p in s.points:
            i, need = idx[f"{p.name}.thrust"], self.thrust_required[p.name]
            sign = 1.0 if p.thrust_kind == "equal" else -1.0
            g.append(sign * (values[i] - need) / need)
            dg.append(sign * jac[i] / need)
            if p.tip_mach_limit is not None:
                i = idx[f"{p.name}.tip_mach"]
                g.append(values[i] / p.tip_mach_limit - 1.0)
                dg.append(jac[i] / p.tip_mach_limit)
            if p.oaspl_constrained:
                i = idx[f"{p.name}.oaspl"]
                g.append(values[i] - p.oaspl_limit_db)
                dg.append(jac[i])
            if p.alpha_limit_deg is not None:
                i = idx[f"{p.name}.alpha_max"]
                g.append(values[i] / p.alpha_limit_deg - 1.0)
                dg.append(jac[i] / p.alpha_limit_deg)
        if s.concavity:
            rows = (["chord_curvature", "twist_curvature"] if s.concavity_form == "ks" else
                    [n for n in self.output_names if n.startswith(("chord_d2[", "twist_d2["))])
            for name in rows:
                sign = -1.0 if name.startswith("twist") else 1.0  # twist concave up: -theta'' <= 0
                g.append(sign * values[idx[name]])
                dg.append(sign * jac[idx[name]])
        return float(f), np.asarray(g), df, np.asarray(dg).reshape(len(g), self.num_variables)

    def objective_and_constraints(self, x, gradients: bool = True):
        """(f, g, df (n,), dg (m, n)); df, dg None when ``gradients`` is False."""
        values, jac = self.outputs(x, gradients)
        f, g, df, dg = self._assemble(values, jac)
        return (f, g, df, dg) if gradients else (f, g, None, None)

    def one_sided_gradients(self, x, index: int, sign: float, eps: float = 1e-8):
        """(df, dg) at x + sign eps e_index: the smooth piece a move of ``x[index]`` enters
        (a BEMT run costs milliseconds, so the probe evaluates the model there)."""
        x = self.check_x(x)
        if not (sign in (1.0, -1.0) and 0 < eps <= 1e-4 and 0 <= int(index) < x.size):
            raise ValueError(f"index, sign, eps: need 0 <= index < {x.size}, sign +-1, 0 < eps <= 1e-4")
        probe = x.copy()
        probe[int(index)] += sign * eps
        v, dp = (np.asarray(a) for a in self._jacobian(jnp.asarray(self._lower + self._span * probe)))
        self.num_evaluations += 1
        self.num_gradient_evaluations += 1
        _, _, df, dg = self._assemble(v, dp * self._span[None, :])
        return df, dg

    def progress_report(self, x) -> dict:
        """Per point rpm and thrust [N], and the objective's quantities (as the objective
        sees them: 0 where a point has no thrust or no shaft power), at x."""
        values, _ = self.outputs(x)
        omegas = np.asarray(split_physical(jnp.asarray(self.physical_from_x(x)), self.settings)[0])
        out = {}
        for i, p in enumerate(self.settings.points):
            out[f"{p.name}.rpm"] = float(omegas[i] * 30.0 / np.pi)
            out[f"{p.name}.thrust"] = float(values[self._index[f"{p.name}.thrust"]])
        for t in self.settings.objective.terms:
            out[f"{t.point}.{t.kind}"] = float(values[self._index[f"{t.point}.{t.kind}"]])
        return out

    def evaluate(self, x, with_oaspl: bool = True) -> dict:
        """Physical outputs at x: per point rpm, collective_deg, thrust [N], torque [N m],
        power [W], efficiency, figure_of_merit, tip_mach, oaspl [dB] (None without
        observers) and max_abs_alpha_deg (largest |section angle of attack|; both None with
        ``with_oaspl`` False, which skips their forward run) and regime ("propulsive", or "no
        thrust" / "windmilling" with figure_of_merit and efficiency None); the blade's
        chord_cp [m] and twist_cp_deg; the objective and the constraints by name."""
        values, _ = self.outputs(x)
        f, g, _, _ = self._assemble(values, None)
        p = self.physical_from_x(x)
        omegas, collectives, chord_cp, twist_cp = (np.asarray(a) for a in split_physical(p, self.settings))
        levels, alphas = np.asarray(self._reported(jnp.asarray(p))) if with_oaspl else (None, None)
        points = {}
        for i, point in enumerate(self.settings.points):
            row = {k: float(values[self._index[f"{point.name}.{k}"]]) for k in POINT_OUTPUTS}
            row.update(rpm=float(omegas[i] * 30.0 / np.pi), collective_deg=float(np.rad2deg(collectives[i])),
                       oaspl=None if levels is None or np.isnan(levels[i]) else float(levels[i]),
                       max_abs_alpha_deg=None if alphas is None else float(alphas[i]))
            points[point.name] = _with_regime(row)
        return {"objective": f, "constraints": dict(zip(self.constraint_names, g.tolist())),
                "points": points, "chord_cp": chord_cp.tolist(), "twist_cp_deg": np.rad2deg(twist_cp).tolist()}

    def blade_distributions(self, x) -> dict:
        """radii [m], chord [m], twist [deg] of the shared blade at the stations (plots)."""
        _, _, chord_cp, twist_cp = split_physical(jnp.asarray(self.physical_from_x(x)), self.settings)
        rotor = blade(chord_cp, twist_cp, self.settings)
        return {"radii": np.asarray(rotor.radii), "chord": np.asarray(rotor.chord),
                "twist_deg": np.rad2deg(np.asarray(rotor.twist))}


__all__ = ["MultipointProblem", "baseline_physical", "figure_of_merit", "helical_tip_mach", "output_names", "variable_names",
           "physical_bounds"]
