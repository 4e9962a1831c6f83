"""result.json: the record of one optimization run (fields listed in api.md)."""

from __future__ import annotations

import json
import pathlib
import platform

import numpy as np


def build_result_record(prob, res) -> dict:
    """Collect what api.md asks result.json to hold, for a DesignProblem and its result."""
    s = prob.settings
    initial = prob.summary(prob.initial_point())
    final = prob.summary(res.x)
    f, g, _, _ = prob.objective_and_constraints(res.x, gradients=False)
    return {
        "case": s.name,
        "description": s.description,
        "model": s.model,
        "method": res.method,
        "x": np.asarray(res.x).tolist(),
        "success": bool(res.success),
        "optimizer_success": bool(res.optimizer_success),
        "message": res.message,
        "kkt": {k: res.kkt[k] for k in ("stationarity", "feasibility", "complementarity", "multipliers",
                                        "bound_multipliers", "active_bounds", "tie_check")
                if k in res.kkt},
        "tolerances": {"stationarity": s.stationarity_tol, "feasibility": s.feasibility_tol},
        "iterations": int(res.iterations),
        "function_evaluations": int(res.function_evaluations),
        "gradient_evaluations": int(res.gradient_evaluations),
        "wall_time_s": float(res.wall_time_s),
        "initial": initial,
        "final": final,
        # the design whose outputs set the thrust target and OASPL limit, where it is not the
        # initial design (a warm start); None otherwise
        "reference": (None if prob.reference_point() is None else
                      dict(prob.summary(prob.reference_point()), source=s.reference_design)),
        "thrust_target": prob.thrust_target,
        "oaspl_limit": prob.oaspl_limit if s.acoustic else None,
        "constraints": dict(zip(prob.constraint_names, np.asarray(g).tolist())),
        "constraint_kinds": dict(zip(prob.constraint_names, prob.constraint_kinds)),
        "active_constraints": list(res.active_constraints),
        "objective": float(f),
        "curvature_extremes": curvature_extremes(prob, res.x),
        "machine": {"platform": platform.platform(), "processor": platform.machine()},
    }


def curvature_extremes(prob, x) -> dict:
    """The true extremes behind the KS concavity measures at design x, in the normalized units
    of problem.py (chord: c'' R_tip^2 / 1.5 in; twist: theta'' R_tip^2, rad): "concave-down chord"
    holds exactly when chord_max <= 0, "concave-up twist" when twist_min >= 0. Reported because
    the KS aggregate sits ln(n)/rho off the true extreme (on the side ``ks_side`` chooses)."""
    from ..problem import derived_outputs

    # the curvatures depend on the geometry only; thrust and torque are placeholders
    d = derived_outputs(prob.design_from_x(x), prob.settings, 1.0, 1.0, 0.0, details=True)
    s = prob.settings
    return {"chord_max": float(np.max(d["chord_d2"])), "twist_min": float(np.min(d["twist_d2"])),
            "concavity_form": s.concavity_form, "ks_side": s.ks_side, "ks_rho": s.ks_rho}


def write_result(path, record: dict) -> None:
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=2) + "\n")


def load_result(path) -> dict:
    path = pathlib.Path(path)
    if not path.is_file():
        raise ValueError(f"path: no result file at {str(path)!r}")
    return json.loads(path.read_text())
