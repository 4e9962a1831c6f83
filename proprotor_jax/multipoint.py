"""A multi-point BEMT design problem: one shared blade, several operating points
(:class:`MultipointProblem`, the optimizer's view of :mod:`proprotor_jax.multipoint_model`).

Design vector and scaling. x in [0, 1]^n maps affinely onto the physical box, p = lower +
(upper - lower) x (rpm [rev/min], collective [rad], chord [m], twist [rad]), as in
:mod:`proprotor_jax.problem`. The compiled model works in p; the scaling, the objective
weights, the thrust and noise targets and the tip Mach limits are applied on the host
(:meth:`MultipointProblem.objective_and_constraints`), so they change nothing compiled.

Objective and constraints (feasible: g == 0 for "eq", g <= 0 for "ineq"):

* f = sum_i w_i s_i q_i / ref_i (:class:`~proprotor_jax.multipoint_config.Objective`).
* "<point>.thrust": "equal": (T - T_req) / T_req = 0; "at_least": (T_req - T) / T_req <= 0.
* "<point>.tip_mach": M_tip / limit - 1 <= 0, where the point sets tip_mach_limit.
* "<point>.oaspl": (OASPL - limit) / 1 dB <= 0, where the point sets oaspl_limit_db.
* concavity (optional), as :mod:`proprotor_jax.problem` defines it: "chord_concavity" and
  "twist_concavity" (KS) or one row per interior station.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .multipoint_config import MultipointSettings, read_multipoint_config
from .multipoint_model import (  # noqa: F401 - figure_of_merit, helical_tip_mach, TRACES: public here too
    POINT_OUTPUTS,
    TRACES,
    ProgramKey,
    baseline_physical,
    blade,
    figure_of_merit,
    helical_tip_mach,
    jacobian_program,
    output_names,
    physical_bounds,
    reported_program,
    split_physical,
    values_program,
    variable_names,
    with_regime,
)
from .optimizers.common import checked_design_vector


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
        key = ProgramKey(settings)
        self._jacobian, self._values = jacobian_program(key), values_program(key)
        self._reported = reported_program(key)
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
            points[point.name] = with_regime(row)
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
