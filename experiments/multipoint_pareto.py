"""Pareto front of hover figure of merit vs cruise efficiency of one blade (BEMT).

The study's 24-inch, 3-blade propeller (experiments/multipoint/hover_cruise.toml) designed
for hover (147.10 N per rotor: a 30 kg tilt-rotor on two rotors) and the study's cruise
point (37.43 m/s, the baseline's cruise thrust at 7000 rpm) at once: rpm per point, a hover
collective, the shared chord and twist. Each front point minimizes

    f = -(w FM_hover / FM_ref + (1 - w) eta_cruise / eta_ref)

for one weight w (the config's references), with SLSQP and exact gradients; the weights
change nothing compiled, so the whole sweep compiles once. Each point warm-starts from the
previous one's optimum (continuation in w, from the largest w down) and writes its history as it goes.

Writes experiments/results/multipoint_bemt/: w_<w>/history.jsonl and w_<w>/result.json per
point (a point whose first run stalled is rerun from the nearest converged optimum; its first
attempt is kept as *_first_attempt.*), baseline.json (the baseline blade in hover at the hover thrust), table.md, pareto.png
and blades.png. Run:  python experiments/multipoint_pareto.py [--weights 1 0.9 ...]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

import proprotor_jax as pj  # noqa: E402
from proprotor_jax.multipoint import MultipointProblem  # noqa: E402
from proprotor_jax.multipoint_config import read_multipoint_config  # noqa: E402

HERE = pathlib.Path(__file__).resolve().parent
CONFIG = HERE / "multipoint" / "hover_cruise.toml"
OUT = HERE / "results" / "multipoint_bemt"
# the end weights 1 and 0 are left out: there one point's variables carry no objective (its rpm
# and collective are then not determined beyond its thrust), a weakly dominated design
WEIGHTS = (0.95, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.15, 0.1, 0.05)
STATIONARITY_TOL, FEASIBILITY_TOL, RESTARTS = 1e-6, 1e-8, 10


def problem_for_weight(settings, w):
    """The problem with objective weights (w, 1 - w) on (FM hover, eta cruise)."""
    return MultipointProblem(settings.replace(objective=settings.objective.with_weights([w, 1.0 - w])))


def baseline_hover(prob):
    """The baseline blade at zero collective, hover rpm set (bisection) so that hover thrust
    equals the requirement; cruise at 7000 rpm. Returns the evaluate() dict and the rpm."""
    need = prob.thrust_required["hover"]
    lo, hi = 3000.0, 9000.0
    cruise_rpm = prob.settings.point("cruise").initial_rpm
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        x = prob.x_from_physical(prob.baseline_physical(rpms=[mid, cruise_rpm], collectives_rad=[0.0, 0.0]))
        thrust = prob.evaluate(x, with_oaspl=False)["points"]["hover"]["thrust"]
        lo, hi = (mid, hi) if thrust < need else (lo, mid)
    return prob.evaluate(x), mid


def pchip_kinks(values, tol=1e-4):
    """Where PCHIP (three-point end slopes with the usual limiters, equally spaced control
    points) is not differentiable at control points ``values``: an end slope limited to 0 or
    to 3 x its secant, or a zero secant (tied neighbours). A list of strings."""
    d = np.diff(np.asarray(values, float))
    scale = max(np.max(np.abs(d)), 1e-300)
    kinks = [f"tied points {j}-{j + 1}" for j in range(len(d)) if abs(d[j]) <= tol * scale]
    for end, (d0, d1) in (("hub", (d[0], d[1])), ("tip", (d[-1], d[-2]))):
        slope = (3 * d0 - d1) / 2
        if abs(slope) <= tol * scale:
            kinks.append(f"{end} end slope at its limiter 0")
        elif abs(abs(slope) - 3 * abs(d0)) <= tol * scale:
            kinks.append(f"{end} end slope at its limiter 3 x secant")
    return kinks


def run_point(prob, w, x0, folder: pathlib.Path, start="baseline"):
    folder.mkdir(parents=True, exist_ok=True)
    history = folder / "history.jsonl"
    if history.exists():
        history.unlink()  # a fresh run (resume=True would continue it instead)
    res = pj.optimize(prob, pj.SLSQP(maxiter=300, stationarity_tol=STATIONARITY_TOL,
                                     feasibility_tol=FEASIBILITY_TOL, restarts=RESTARTS), x0=x0, history_path=history)
    e = prob.evaluate(res.x)
    record = {"config": str(CONFIG.relative_to(HERE.parent)), "w": w, "start": start,
              "objective_terms": [dict(kind=t.kind, point=t.point, weight=t.weight, reference=t.reference)
                                  for t in prob.settings.objective.terms],
              "success": bool(res.success), "result": res.result, "message": res.message,
              "stationarity": res.kkt["stationarity"], "feasibility": res.kkt["feasibility"],
              "complementarity": res.kkt["complementarity"], "iterations": res.iterations,
              "function_evaluations": res.function_evaluations,
              "gradient_evaluations": res.gradient_evaluations, "wall_time_s": res.wall_time_s,
              "active_constraints": res.active_constraints, "active_bounds": res.kkt["active_bounds"],
              "thrust_required_N": prob.thrust_required, "x": np.asarray(res.x).tolist(),
              "variables": list(prob.variable_names), "final": e,
              "blade": {k: v.tolist() for k, v in prob.blade_distributions(res.x).items()},
              "pchip_kinks": {"chord": pchip_kinks(e["chord_cp"]), "twist": pchip_kinks(e["twist_cp_deg"])}}
    (folder / "result.json").write_text(json.dumps(record, indent=1))
    return res, record


def table(records, baseline):
    lines = ["| w | FM hover | eta cruise | rpm hover | rpm cruise | collective hover [deg] | "
             "collective cruise [deg] | OASPL cruise [dB] | OASPL hover [dB] | max abs alpha hover [deg] | "
             "stationarity | feasibility | iterations | result | PCHIP kinks (chord) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    rows = [("baseline", baseline)] + [(f"{r['w']:.2f}", r) for r in records]
    for label, r in rows:
        h, c = r["final"]["points"]["hover"], r["final"]["points"]["cruise"]
        kkt = ("-", "-", "-", "-", "-") if label == "baseline" else (
            f"{r['stationarity']:.1e}", f"{r['feasibility']:.1e}", str(r["iterations"]), r["result"],
            "; ".join(r["pchip_kinks"]["chord"] + [f"twist {k}" for k in r["pchip_kinks"]["twist"]]) or "none")
        lines.append(f"| {label} | {h['figure_of_merit']:.4f} | {c['efficiency']:.4f} | {h['rpm']:.0f} | "
                     f"{c['rpm']:.0f} | {h['collective_deg']:.2f} | {c['collective_deg']:.2f} | "
                     f"{c['oaspl']:.2f} | {h['oaspl']:.2f} | {h['max_abs_alpha_deg']:.2f} | " + " | ".join(kkt) + " |")
    return "\n".join(lines) + "\n"


def plots(records, baseline):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fm = np.array([r["final"]["points"]["hover"]["figure_of_merit"] for r in records])
    eta = np.array([r["final"]["points"]["cruise"]["efficiency"] for r in records])
    ok = np.array([r["result"] == "converged" for r in records])
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    ax.plot(eta, fm, "-", color="C0", alpha=0.5)
    ax.plot(eta[ok], fm[ok], "o", color="C0", label="optimized, converged (KKT)")
    ax.plot(eta[~ok], fm[~ok], "o", mfc="none", color="C3", label="stalled at a PCHIP kink")
    for k, (r, a, b) in enumerate(zip(records, eta, fm)):
        if k % 2 == 0 or not ok[k]:
            ax.annotate(f"w={r['w']:.2f}", (a, b), textcoords="offset points", xytext=(-8, -12), fontsize=7)
    bh, bc = baseline["final"]["points"]["hover"], baseline["final"]["points"]["cruise"]
    ax.plot([bc["efficiency"]], [bh["figure_of_merit"]], "s", color="gray", label="baseline blade")
    ax.set_xlabel("cruise propulsive efficiency (37.43 m/s, 79.69 N)")
    ax.set_ylabel("hover figure of merit (147.10 N)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT / "pareto.png", dpi=130)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    cmap = plt.get_cmap("viridis")
    for r in records:
        b = r["blade"]
        col = cmap(r["w"])
        a1.plot(np.asarray(b["radii"]) / 0.3048, np.asarray(b["chord"]) / 0.0254, color=col, label=f"w={r['w']:.2f}")
        a2.plot(np.asarray(b["radii"]) / 0.3048, b["twist_deg"], color=col)
    bb = baseline["blade"]
    a1.plot(np.asarray(bb["radii"]) / 0.3048, np.asarray(bb["chord"]) / 0.0254, "k--", label="baseline")
    a2.plot(np.asarray(bb["radii"]) / 0.3048, bb["twist_deg"], "k--")
    a1.set_xlabel("r / R_tip")
    a1.set_ylabel("chord [in]")
    a2.set_xlabel("r / R_tip")
    a2.set_ylabel("twist at cruise collective [deg]")
    a1.legend(fontsize=7)
    for a in (a1, a2):
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(OUT / "blades.png", dpi=130)


def check_case1(settings, records):
    """w = 0 leaves cruise alone in the objective; without the hover stall margin (which
    also binds the shared blade) its optimum must be case 1's (the same BEMT, blade
    parameterization, bounds and thrust): a check of the problem against an independent,
    committed result. Run from the smallest-w converged optimum; writes case1_check.json."""
    converged = [r for r in records if r["result"] == "converged"]
    if not converged:
        return
    start = min(converged, key=lambda r: r["w"])
    hover = dataclasses.replace(settings.point("hover"), alpha_limit_deg=None)
    free = settings.replace(points=tuple(hover if p.name == "hover" else p for p in settings.points))
    prob = problem_for_weight(free, 0.0)
    res = pj.optimize(prob, pj.SLSQP(maxiter=300, stationarity_tol=STATIONARITY_TOL,
                                     feasibility_tol=FEASIBILITY_TOL, restarts=RESTARTS),
                      x0=np.asarray(start["x"]), progress=False)
    cruise = prob.evaluate(res.x)["points"]["cruise"]
    case1 = json.loads((HERE / "results" / "case1" / "result.json").read_text())["final"]
    check = {"w": 0.0, "result": res.result, "stationarity": res.kkt["stationarity"],
             "feasibility": res.kkt["feasibility"], "cruise_efficiency": cruise["efficiency"],
             "cruise_rpm": cruise["rpm"], "case1_efficiency": case1["efficiency"], "case1_rpm": case1["rpm"]}
    (OUT / "case1_check.json").write_text(json.dumps(check, indent=1))
    print(f"w=0 (cruise only): eta {cruise['efficiency']:.10f} at {cruise['rpm']:.2f} rpm ({res.result}); "
          f"case 1: {case1['efficiency']:.10f} at {case1['rpm']:.2f} rpm", flush=True)


def report(rec):
    p = rec["final"]["points"]
    print(f"w={rec['w']:.2f}: {rec['result']}, FM {p['hover']['figure_of_merit']:.4f}, eta "
          f"{p['cruise']['efficiency']:.4f}, rpm {p['hover']['rpm']:.0f}/{p['cruise']['rpm']:.0f}, "
          f"collective {p['hover']['collective_deg']:.2f} deg, stat {rec['stationarity']:.1e}, "
          f"feas {rec['feasibility']:.1e}, {rec['iterations']} it, {rec['wall_time_s']:.1f} s", flush=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=float, nargs="+", default=list(WEIGHTS))
    parser.add_argument("--replot", action="store_true", help="only redo table.md and the figures from the files")
    args = parser.parse_args(argv)
    if args.replot:
        records = [json.loads((OUT / f"w_{w:.2f}" / "result.json").read_text()) for w in args.weights]
        baseline = json.loads((OUT / "baseline.json").read_text())
        (OUT / "table.md").write_text(table(records, baseline))
        plots(records, baseline)
        return 0
    OUT.mkdir(parents=True, exist_ok=True)
    settings = read_multipoint_config(CONFIG)
    t0 = time.perf_counter()
    prob = problem_for_weight(settings, args.weights[0])
    print(f"compiled in {time.perf_counter() - t0:.1f} s; thrust required {prob.thrust_required}", flush=True)
    base_eval, base_rpm = baseline_hover(prob)
    x_base = prob.x_from_physical(prob.baseline_physical(rpms=[base_rpm, settings.point("cruise").initial_rpm],
                                                         collectives_rad=[0.0, 0.0]))
    baseline = {"hover_rpm_at_required_thrust": base_rpm, "final": base_eval,
                "blade": {k: v.tolist() for k, v in prob.blade_distributions(x_base).items()}}
    (OUT / "baseline.json").write_text(json.dumps(baseline, indent=1))
    h = base_eval["points"]["hover"]
    print(f"baseline: hover FM {h['figure_of_merit']:.4f} at {h['thrust']:.2f} N, {base_rpm:.1f} rpm; "
          f"cruise eta {base_eval['points']['cruise']['efficiency']:.4f}", flush=True)
    records, x0, start = [], None, "baseline"
    for w in args.weights:
        prob = problem_for_weight(settings, w)
        res, rec = run_point(prob, w, x0, OUT / f"w_{w:.2f}", start)
        records.append(rec)
        report(rec)
        if res.result == "converged":
            x0, start = res.x, f"the w = {w:.2f} optimum"
    # a point that stalled (SLSQP crawling along a chord plateau on its bound) is run again
    # from the optimum of the nearest converged weight; the rerun replaces it
    for k, rec in enumerate(records):
        converged = [r for r in records if r["result"] == "converged"]
        if rec["result"] == "converged" or not converged:
            continue
        near = min(converged, key=lambda r: abs(r["w"] - rec["w"]))
        print(f"w={rec['w']:.2f} stalled: rerun from the w = {near['w']:.2f} optimum", flush=True)
        folder = OUT / f"w_{rec['w']:.2f}"
        for name in ("history.jsonl", "result.json"):  # the stalled attempt is kept beside the rerun
            (folder / name).replace(folder / name.replace(".", "_first_attempt."))
        prob = problem_for_weight(settings, rec["w"])
        _, records[k] = run_point(prob, rec["w"], np.asarray(near["x"]), folder,
                                  f"the w = {near['w']:.2f} optimum (rerun after a stall from {rec['start']})")
        report(records[k])
    (OUT / "table.md").write_text(table(records, baseline))
    plots(records, baseline)
    check_case1(settings, records)
    return 0 if all(r["result"] == "converged" for r in records) else 1


if __name__ == "__main__":
    sys.exit(main())
