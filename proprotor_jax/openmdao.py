"""OpenMDAO component: one design case as an ``om.ExplicitComponent`` with exact JAX partials.

Install the optional extra (``pip install -e '.[openmdao]'``) and drop the component into your
own model::

    import openmdao.api as om
    from proprotor_jax.openmdao import DesignComponent

    prob = om.Problem()
    prob.model.add_subsystem("rotor", DesignComponent(case="case1"), promotes=["*"])
    prob.setup()
    prob.run_model()
    prob.get_val("efficiency")

Inputs (physical units, as :class:`proprotor_jax.Design`): ``omega`` [rad/s], ``chord_cp``
(n_cp,) [m], ``twist_cp`` (n_cp,) [rad] at the control-point radii of the case's rotor
(``settings.rotor``; 6 points at 0.2 .. 1.0 R_tip in the study). Their default values are the
case's initial design.

Outputs: ``efficiency`` [-], ``thrust`` [N], ``torque`` [N m], ``oaspl`` [dB re 20 uPa at the
case's microphone], ``chord_curvature`` and ``twist_curvature`` (the normalized KS measures of
:mod:`proprotor_jax.problem`; the concavity constraints are ``chord_curvature <= 0`` and
``twist_curvature >= 0``). The option ``outputs`` keeps a subset; without ``oaspl`` the
acoustic model is not evaluated at all (the case-1 analysis then compiles and runs several
times faster).

Physics: the outputs are those of :func:`proprotor_jax.problem.analyze` with the case's
:class:`~proprotor_jax.settings.CaseSettings` (BEMT or UVLM, the same function the design
problem optimizes). One jit-compiled function returns the values and the full Jacobian
(one forward pass, one vectorized reverse pass, as ``DesignProblem`` does); ``compute`` and
``compute_partials`` share it through a cache keyed by the inputs, and every component of the
same case and outputs shares one compilation (:func:`compiled_analysis`).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import openmdao.api as om

from . import problem
from .geometry import Design, rpm_to_omega
from .optimizers.ties import separate_ties  # noqa: F401  (public here for OpenMDAO users)
from .problem import analyze, load_initial_design
from .settings import CaseSettings, CompileKey

#: Every output the component can provide, in this order.
OUTPUTS = ("efficiency", "thrust", "torque", "oaspl", "chord_curvature", "twist_curvature")
_UNITS = {"efficiency": None, "thrust": "N", "torque": "N*m", "oaspl": None,
          "chord_curvature": None, "twist_curvature": None}
_INPUTS = ("omega", "chord_cp", "twist_cp")


def case_settings(case, **overrides) -> CaseSettings:
    """CaseSettings of a TOML config path, a CaseSettings, or (in a source checkout) a case
    name of experiments/ ("case1" .. "case6", "case1_noise"); keyword overrides replace fields
    (as ``DesignProblem.from_case``)."""
    if isinstance(case, CaseSettings):
        return case.replace(**overrides) if overrides else case
    return problem.case_settings(case, **overrides)


def physical_bounds(settings: CaseSettings) -> dict:
    """Design-variable bounds of a case in the component's units:
    {"omega": (lo, hi) [rad/s], "chord_cp": (lo, hi) [m], "twist_cp": (lo, hi) [rad]}."""
    return {"omega": tuple(float(rpm_to_omega(v)) for v in settings.rpm_bounds),
            "chord_cp": tuple(float(v) for v in settings.chord_bounds),
            "twist_cp": tuple(float(v) for v in settings.twist_bounds)}


def compiled_analysis(settings: CaseSettings, names: tuple):
    """The jit-compiled ``(omega, chord_cp, twist_cp) -> (values (k,), (d/domega (k,),
    d/dchord_cp (k, n_cp), d/dtwist_cp (k, n_cp)))`` of the outputs ``names`` of
    :func:`proprotor_jax.problem.analyze`. Cached per (the settings'
    :meth:`~proprotor_jax.settings.CaseSettings.compile_key`, names): every component of the
    same model shares one compilation."""
    return _analysis_program(settings.compile_key(), tuple(names))


@functools.lru_cache(maxsize=16)
def _analysis_program(key: CompileKey, names: tuple):
    settings = key.settings
    with_oaspl = "oaspl" in names
    cp_radii = settings.rotor.cp_radii

    def outputs(omega, chord_cp, twist_cp):
        out = analyze(Design(omega, chord_cp, twist_cp, cp_radii=cp_radii), settings, with_oaspl=with_oaspl)
        return jnp.stack([out[k] for k in names])

    def values_and_jacobian(omega, chord_cp, twist_cp):
        values, vjp = jax.vjp(outputs, omega, chord_cp, twist_cp)
        return values, jax.vmap(vjp)(jnp.eye(values.shape[0]))  # one reverse pass per output

    return jax.jit(values_and_jacobian)


class DesignComponent(om.ExplicitComponent):
    """The design analysis of one case with exact partials (see the module docstring).

    Options:
        case: case name, TOML path or CaseSettings (default "case1").
        overrides: dict of CaseSettings fields to replace (e.g. ``{"num_stations": 10}``).
        outputs: which of :data:`OUTPUTS` to declare (default all six).
    """

    def initialize(self):
        self.options.declare("case", default="case1", desc="case name, TOML path or CaseSettings")
        self.options.declare("overrides", default=None, types=(dict, type(None)),
                             desc="CaseSettings fields to replace")
        self.options.declare("outputs", default=OUTPUTS, types=(tuple, list),
                             desc="subset of the outputs to declare")
        self._fn = None
        self._cache_key = None
        self._cache = None

    # ---- set-up ----------------------------------------------------------------------
    def setup(self):
        names = tuple(self.options["outputs"])
        bad = [n for n in names if n not in OUTPUTS]
        if bad or not names or len(set(names)) != len(names):
            raise ValueError(f"outputs must be distinct names from {OUTPUTS}, got {names}")
        self.output_names = tuple(n for n in OUTPUTS if n in names)  # fixed order
        self.settings = case_settings(self.options["case"], **(self.options["overrides"] or {}))
        self.initial_design = load_initial_design(self.settings)
        self.cp_radii = self.settings.rotor.cp_radii
        d = self.initial_design
        fractions = ", ".join(f"{f:g}" for f in self.settings.rotor.control_point_fractions)
        self.add_input("omega", val=float(d.omega), units="rad/s", desc="rotation rate")
        self.add_input("chord_cp", val=np.asarray(d.chord_cp), units="m",
                       desc=f"chord control points at {fractions} R_tip")
        self.add_input("twist_cp", val=np.asarray(d.twist_cp), units="rad",
                       desc="twist control points (from the plane of rotation)")
        for name in self.output_names:
            self.add_output(name, val=0.0, units=_UNITS[name])
        for name in self.output_names:
            # the curvature measures depend on one curve's control points only
            wrt = {"chord_curvature": ["chord_cp"], "twist_curvature": ["twist_cp"]}.get(name, list(_INPUTS))
            self.declare_partials(of=name, wrt=wrt, method="exact")
        self._fn = None
        self._cache_key = None

    def _compiled(self):
        if self._fn is None:
            self._fn = compiled_analysis(self.settings, self.output_names)
        return self._fn

    def _evaluate(self, inputs):
        omega = float(np.asarray(inputs["omega"]).reshape(()))
        chord = np.array(inputs["chord_cp"], dtype=np.float64)
        twist = np.array(inputs["twist_cp"], dtype=np.float64)
        key = (omega, chord.tobytes(), twist.tobytes())
        if key != self._cache_key:
            # checks before compilation: ValueError naming the input
            Design(omega, chord, twist, cp_radii=self.cp_radii)
            values, (j_om, j_c, j_t) = self._compiled()(jnp.asarray(omega), jnp.asarray(chord),
                                                        jnp.asarray(twist))
            values, j_om, j_c, j_t = (np.asarray(a) for a in (values, j_om, j_c, j_t))
            if not (np.all(np.isfinite(values)) and np.all(np.isfinite(j_c)) and np.all(np.isfinite(j_t))
                    and np.all(np.isfinite(j_om))):
                raise om.AnalysisError(f"non-finite analysis output at omega={omega}, chord_cp={chord}, "
                                       f"twist_cp={twist}: {values}")
            self._cache_key = key
            self._cache = (values, j_om, j_c, j_t)
        return self._cache

    # ---- OpenMDAO API ------------------------------------------------------------------
    def compute(self, inputs, outputs):
        values = self._evaluate(inputs)[0]
        for i, name in enumerate(self.output_names):
            outputs[name] = values[i]

    def compute_partials(self, inputs, partials):
        _, j_om, j_c, j_t = self._evaluate(inputs)
        for i, name in enumerate(self.output_names):
            if name == "chord_curvature":
                partials[name, "chord_cp"] = j_c[i]
            elif name == "twist_curvature":
                partials[name, "twist_cp"] = j_t[i]
            else:
                partials[name, "omega"] = j_om[i]
                partials[name, "chord_cp"] = j_c[i]
                partials[name, "twist_cp"] = j_t[i]


__all__ = ["DesignComponent", "OUTPUTS", "case_settings", "compiled_analysis", "physical_bounds",
           "separate_ties"]
