"""Run a multi-point study (a config with ``[[operating_point]]`` tables) into a results folder,
as ``proprotor-jax optimize`` does for it.

The folder receives settings.json (the study's settings; a resume under changed settings is
refused), history.jsonl (one record per accepted iterate, flushed as it goes), result.json
(the optimizer's outcome with its KKT measures and every point's outputs at the optimum) and
two figures: design.png (the blade, baseline against optimized, and the points' outputs) and
convergence.png (objective and KKT measures per iteration).
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import sys
import time
import tomllib

import numpy as np

from .multipoint import MultipointProblem
from .multipoint_config import MultipointSettings
from .resume_guard import refuse_changed_settings
from .settings import file_digest, json_compatible

#: settings that change neither the problem nor its history: labels and the optimizer's
#: iteration limit and method (a resumed run may raise the limit or switch the method)
RESUMABLE_CHANGES = ("name", "description", "maxiter", "method")


def is_multipoint_config(path) -> bool:
    """True when the TOML config at ``path`` describes a multi-point study (an array of
    ``[[operating_point]]`` tables); False for a single-point case (one ``[operating_point]``
    table) or a file that is not TOML (whose reader then reports the problem)."""
    try:
        data = tomllib.loads(pathlib.Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError):
        return False
    return isinstance(data.get("operating_point"), list)


def settings_record(settings: MultipointSettings) -> dict:
    """The settings as JSON values, each airfoil file also stood for by its SHA-256 (so that
    a resume after an edit of a polar file is refused)."""
    record = json_compatible(dataclasses.asdict(settings))
    rotor = record["rotor"]
    if isinstance(rotor.get("polar"), str) and pathlib.Path(rotor["polar"]).is_file():
        rotor["polar_sha256"] = file_digest(rotor["polar"])
    for section in rotor.get("sections") or ():
        for key in ("polar", "contour"):
            if isinstance(section.get(key), str) and pathlib.Path(section[key]).is_file():
                section[f"{key}_sha256"] = file_digest(section[key])
    return record


def _problem_part(record: dict) -> dict:
    """What must agree for a resume: the record without labels, optimizer limits and paths
    (the files' digests stay)."""
    out = {k: v for k, v in record.items() if k not in RESUMABLE_CHANGES}
    rotor = {k: v for k, v in out["rotor"].items() if k != "polar"}
    rotor["sections"] = [{k: v for k, v in s.items() if k not in ("polar", "contour")}
                         for s in rotor.get("sections") or ()]
    return {**out, "rotor": rotor}


def check_resumable(settings: MultipointSettings, path: pathlib.Path, resume: bool) -> None:
    """Write the settings record to ``path``; with ``resume`` and a record there already,
    first refuse (ValueError naming the changed keys) when it was written for another problem."""
    current = settings_record(settings)
    if resume and path.is_file():
        refuse_changed_settings(_problem_part(json.loads(path.read_text())), _problem_part(current),
                                path.parent)
    path.write_text(json.dumps(current, indent=2) + "\n")


def result_record(prob: MultipointProblem, res) -> dict:
    """result.json of a finished run: outcome, objective, KKT measures, counts, the design
    vector and every point's outputs at the optimum and at the baseline start."""
    final = prob.evaluate(res.x)
    return {"case": prob.settings.name, "description": prob.settings.description, "model": "bemt",
            "kind": "multipoint", "method": res.method, "success": bool(res.success), "result": res.result, "message": res.message,
            "stationarity": res.kkt["stationarity"], "feasibility": res.kkt["feasibility"],
            "complementarity": res.kkt["complementarity"], "objective": final["objective"],
            "iterations": res.iterations,
            "function_evaluations": res.function_evaluations,
            "gradient_evaluations": res.gradient_evaluations, "wall_time_s": res.wall_time_s,
            "active_constraints": res.active_constraints, "active_bounds": res.kkt["active_bounds"],
            "thrust_required_N": prob.thrust_required, "variables": list(prob.variable_names),
            "x": np.asarray(res.x).tolist(), "initial": prob.evaluate(prob.initial_point()),
            "final": final,
            "blade": {k: v.tolist() for k, v in prob.blade_distributions(res.x).items()}}


def write_figures(prob: MultipointProblem, x, history: list, record: dict, out: pathlib.Path) -> list:
    """design.png (the blade at the start and at ``x``, the points' outputs of ``record``)
    and convergence.png (``history``'s records) in ``out``; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tip = prob.settings.rotor.tip_radius
    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(14, 4))
    for xk, style, label in ((prob.initial_point(), "k--", "start"), (x, "C0-", "optimized")):
        b = prob.blade_distributions(np.asarray(xk))
        a1.plot(b["radii"] / tip, 1e3 * b["chord"], style, label=label)
        a2.plot(b["radii"] / tip, b["twist_deg"], style, label=label)
    a1.set(xlabel="r / R_tip", ylabel="chord [mm]")
    a2.set(xlabel="r / R_tip", ylabel="twist [deg]")
    a1.legend()
    rows = ["point       rpm     T [N]    eta     FM"]
    for point in prob.settings.points:  # eta at a hover point and FM in flight are not shown
        p = record["final"]["points"][point.name]
        eta = p["efficiency"] if point.v_inf > 0 else None
        fm = p["figure_of_merit"] if point.v_inf == 0 else None
        rows.append(f"{point.name[:10]:<10} {p['rpm']:6.0f} {p['thrust']:8.2f} "
                    + " ".join("     -" if v is None else f"{v:6.4f}" for v in (eta, fm)))
    a3.axis("off")
    a3.text(0.0, 0.95, "\n".join(rows), family="monospace", va="top", fontsize=9)
    a3.set_title(f"{record['result']}, stationarity {record['stationarity']:.1e}", fontsize=9)
    fig.suptitle(f"{prob.settings.name}: {prob.settings.description}", fontsize=10)
    fig.tight_layout()
    paths = [out / "design.png", out / "convergence.png"]
    fig.savefig(paths[0], dpi=130)
    plt.close(fig)
    it = [h["iteration"] for h in history]
    fig, (b1, b2) = plt.subplots(1, 2, figsize=(10, 3.6))
    b1.plot(it, [h["objective"] for h in history], "o-", ms=3)
    b1.set(xlabel="iteration", ylabel="objective")
    for key in ("stationarity", "feasibility"):
        b2.semilogy(it, [max(h[key], 1e-17) for h in history], "o-", ms=3, label=key)
    b2.set(xlabel="iteration", ylabel="KKT measure")
    b2.legend()
    for a in (b1, b2):
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(paths[1], dpi=130)
    plt.close(fig)
    return paths


def optimize_multipoint_to_folder(settings: MultipointSettings, out, *, resume: bool = False,
                                  maxiter: int | None = None, progress: bool = True, x0=None,
                                  announce: bool = True):
    """Optimize the multi-point study ``settings`` (its method, "slsqp" or "auglag", with the
    KKT check) into folder ``out``; returns ``(result, record)``.

    ``x0``: the scaled start point (default: the config's start, the baseline blade at each
    point's initial rpm and collective). ``resume`` continues from the last record of
    ``out/history.jsonl``; ``maxiter`` overrides the config's limit; ``progress`` prints a
    line per iteration and ``announce`` the problem's summary (stderr). ValueError (before
    any compilation) when ``out`` holds a history of other settings."""
    from .optimizers import optimize
    from .optimizers.options import solver_from_method

    t0 = time.perf_counter()
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    check_resumable(settings, out / "settings.json", resume)
    prob = MultipointProblem(settings)
    if announce:
        print(f"{settings.name}: multi-point BEMT, points {[p.name for p in settings.points]}, "
              f"constraints {list(prob.constraint_names)}", file=sys.stderr)
    solver = solver_from_method(settings.method, maxiter=settings.maxiter if maxiter is None else maxiter,
                                stationarity_tol=settings.stationarity_tol,
                                feasibility_tol=settings.feasibility_tol)
    res = optimize(prob, solver, x0=x0, history_path=out / "history.jsonl", resume=resume,
                   progress=progress)
    record = result_record(prob, res)
    record["total_wall_time_s"] = time.perf_counter() - t0
    (out / "result.json").write_text(json.dumps(record, indent=1) + "\n")
    record["figures"] = [str(p) for p in write_figures(prob, res.x, res.history, record, out)]
    return res, record


__all__ = ["is_multipoint_config", "optimize_multipoint_to_folder",
           "settings_record", "check_resumable", "result_record", "write_figures"]
