"""The OpenMDAO component: exact JAX partials vs finite differences, and an OpenMDAO SLSQP run
that reaches the project's own case-1 optimum (experiments/results/case1/result.json, written
by ``pj.optimize``).

Budget: under 1 min of CPU on 2 cores: one compilation (all six outputs, shared by every
component of the case through ``compiled_analysis``), about 100 evaluations.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

om = pytest.importorskip("openmdao.api")

from proprotor_jax.geometry import rpm_to_omega  # noqa: E402
from proprotor_jax.openmdao import DesignComponent, physical_bounds, separate_ties  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[1]
CASE1_RESULT = REPO / "experiments" / "results" / "case1" / "result.json"


def _generic_point():
    """A design away from PCHIP ties (a constant chord makes every chord secant zero, where
    PCHIP's limiter has a kink): curved chord peaking mid-blade, baseline twist + 3 deg,
    6000 rpm."""
    from proprotor_jax import baseline_design

    base = baseline_design()
    s = np.linspace(0.0, 1.0, 6)
    return {"omega": rpm_to_omega(6000.0), "chord_cp": 0.03 + 0.015 * np.sin(0.8 * np.pi * s + 0.3),
            "twist_cp": np.asarray(base.twist_cp) + np.deg2rad(3.0)}


def _rel_error(exact, fd):
    exact, fd = np.atleast_2d(exact), np.atleast_2d(fd)
    scale = max(np.max(np.abs(fd)), np.max(np.abs(exact)))
    if scale == 0.0:
        return 0.0
    return float(np.max(np.abs(exact - fd)) / scale)


STEPS = (1e-6, 1e-7)  # relative steps of the central-difference study


def _problem(**component_options):
    p = om.Problem(reports=False)
    p.model.add_subsystem("rotor", DesignComponent(case="case1", **component_options), promotes=["*"])
    return p


def _at_generic_point(p):
    for k, v in _generic_point().items():
        p.set_val(k, v)
    p.run_model()
    return p


def _step_study(check, keys_of):
    """Best relative error per (of, wrt) over the step study, and the errors per step."""
    per_step = {}
    for step in STEPS:
        data = check(step)
        per_step[step] = {keys_of(k): _rel_error(v["J_fwd"] if "J_fwd" in v else v["J_rev"], v["J_fd"])
                          for k, v in data.items()}
    keys = per_step[STEPS[0]].keys()
    best = {k: min(per_step[s][k] for s in STEPS) for k in keys}
    return best, per_step


def test_check_partials():
    p = _problem()
    p.setup()
    _at_generic_point(p)
    best, per_step = _step_study(
        lambda h: p.check_partials(method="fd", form="central", step=h, step_calc="rel_avg",
                                   out_stream=None)["rotor"], lambda k: f"{k[0]}/{k[1]}")
    for h, errs in per_step.items():
        print(f"check_partials central FD rel step {h:.0e}: " + ", ".join(f"{k} {e:.1e}" for k, e in errs.items()))
    # every declared pair, the structurally zero ones (curvature vs omega, ...) left out
    assert len(best) == 4 * 3 + 2
    assert max(best.values()) <= 1e-6, best
    # the study is meaningful: the worst pair's error falls with the step before round-off
    worst = max(best, key=best.get)
    assert per_step[STEPS[-1]][worst] < per_step[STEPS[0]][worst] or best[worst] < 1e-9


def test_check_totals():
    p = _problem()
    for name in ("omega", "chord_cp", "twist_cp"):
        p.model.add_design_var(name)
    p.model.add_objective("efficiency")
    p.model.add_constraint("thrust", equals=80.0)
    p.model.add_constraint("oaspl", upper=76.0)
    p.model.add_constraint("chord_curvature", upper=0.0)
    p.setup()
    _at_generic_point(p)
    best, per_step = _step_study(
        lambda h: p.check_totals(method="fd", form="central", step=h, step_calc="rel_avg", out_stream=None),
        lambda k: f"{k[0].split('.')[-1]}/{k[1].split('.')[-1]}")
    for h, errs in per_step.items():
        print(f"check_totals central FD rel step {h:.0e}: " + ", ".join(f"{k} {e:.1e}" for k, e in errs.items()))
    assert len(best) == 4 * 3
    assert max(best.values()) <= 1e-6, best


def test_scipy_slsqp_reaches_case1_optimum():
    ref = json.loads(CASE1_RESULT.read_text())  # written by pj.optimize (SLSQP, same model)
    p = _problem()
    p.setup()
    p.run_model()  # default inputs: the case's initial design
    for k in ("efficiency", "thrust"):
        assert float(p.get_val(k)[0]) == pytest.approx(ref["initial"][k], rel=1e-10), k
    thrust0 = float(p.get_val("thrust")[0])  # the case-1 target: the initial design's thrust
    b = physical_bounds(p.model.rotor.settings)
    for name, (lo, hi) in b.items():
        # ref0/ref give the same [0, 1] scaling as DesignProblem's design vector
        p.model.add_design_var(name, lower=lo, upper=hi, ref0=lo, ref=hi)
    p.model.add_objective("efficiency", scaler=-1.0)
    p.model.add_constraint("thrust", equals=thrust0, ref=thrust0)
    p.driver = om.ScipyOptimizeDriver(optimizer="SLSQP", tol=1e-12, maxiter=300, disp=False)
    p.setup()
    p.run_driver()
    first = float(p.get_val("efficiency")[0])
    iterations = [p.driver.iter_count]
    # as pj.optimize: restart from PCHIP ties pulled apart (the kink can stop SLSQP), keep the
    # restart when it is better and feasible
    for _ in range(3):
        saved = {k: np.array(p.get_val(k)) for k in b}
        best = float(p.get_val("efficiency")[0])
        moved = {k: separate_ties(saved[k], b[k]) for k in ("chord_cp", "twist_cp")}
        if all(v is None for v in moved.values()):
            break
        for k, v in moved.items():
            if v is not None:
                p.set_val(k, v)
        p.run_driver()
        iterations.append(p.driver.iter_count)
        new = float(p.get_val("efficiency")[0])
        if not (new > best and abs(float(p.get_val("thrust")[0]) - thrust0) <= 1e-8 * thrust0):
            for k, v in saved.items():
                p.set_val(k, v)
            p.run_model()
            break
    eta = float(p.get_val("efficiency")[0])
    rpm = float(p.get_val("omega")[0]) * 60.0 / (2.0 * np.pi)
    thrust = float(p.get_val("thrust")[0])
    print(f"OpenMDAO SLSQP (first run eta {first:.10f}, iterations {iterations}): eta {eta:.10f} at {rpm:.2f} rpm, thrust {thrust:.8f} N, "
          f"OASPL {float(p.get_val('oaspl')[0]):.3f} dB; pj.optimize (result.json): eta "
          f"{ref['final']['efficiency']:.10f} at {ref['final']['rpm']:.2f} rpm, OASPL {ref['final']['oaspl']:.3f} dB; "
          f"|d eta| = {abs(eta - ref['final']['efficiency']):.2e}")
    assert abs(thrust - thrust0) / thrust0 <= 1e-8
    assert abs(eta - ref["final"]["efficiency"]) <= 1e-5


def test_bad_input_and_options():
    with pytest.raises(ValueError, match="outputs"):
        p = om.Problem(reports=False)
        p.model.add_subsystem("rotor", DesignComponent(outputs=("efficiency", "lift")))
        p.setup()
    p = om.Problem(reports=False)
    p.model.add_subsystem("rotor", DesignComponent(outputs=("thrust",)), promotes=["*"])
    p.setup()
    p.set_val("chord_cp", -0.01 * np.ones(6))
    with pytest.raises(ValueError, match="chord_cp"):
        p.run_model()
