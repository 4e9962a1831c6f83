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
point, baseline.json (the baseline blade in hover at the hover thrust), table.md, pareto.png
and blades.png. Run:  python experiments/multipoint_pareto.py [--weights 1 0.9 ...]
"""

from __future__ import annotations

import argparse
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
WEIGHTS = (0.95, 0.9, 0.75, 0.6, 0.5, 0.4, 0.25, 0.1, 0.05)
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


def run_point(prob, w, x0, folder: pathlib.Path):
    folder.mkdir(parents=True, exist_ok=True)
    history = folder / "history.jsonl"
    if history.exists():
        history.unlink()  # a fresh run (resume=True would continue it instead)
    res = pj.optimize(prob, pj.SLSQP(maxiter=300, stationarity_tol=STATIONARITY_TOL,
                                     feasibility_tol=FEASIBILITY_TOL, restarts=RESTARTS), x0=x0, history_path=history)
    e = prob.evaluate(res.x)
    record = {"config": str(CONFIG.relative_to(HERE.parent)), "w": w,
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
              "blade": {k: v.tolist() for k, v in prob.blade_distributions(res.x).items()}}
    (folder / "result.json").write_text(json.dumps(record, indent=1))
    return res, record


def table(records, baseline):
    lines = ["| w | FM hover | eta cruise | rpm hover | rpm cruise | collective hover [deg] | "
             "collective cruise [deg] | OASPL cruise [dB] | OASPL hover [dB] | max alpha hover [deg] | "
             "stationarity | feasibility | iterations | result |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    rows = [("baseline", baseline)] + [(f"{r['w']:.2f}", r) for r in records]
    for label, r in rows:
        h, c = r["final"]["points"]["hover"], r["final"]["points"]["cruise"]
        kkt = ("-", "-", "-", "-") if label == "baseline" else (
            f"{r['stationarity']:.1e}", f"{r['feasibility']:.1e}", str(r["iterations"]), r["result"])
        lines.append(f"| {label} | {h['figure_of_merit']:.4f} | {c['efficiency']:.4f} | {h['rpm']:.0f} | "
                     f"{c['rpm']:.0f} | {h['collective_deg']:.2f} | {c['collective_deg']:.2f} | "
                     f"{c['oaspl']:.2f} | {h['oaspl']:.2f} | {h['max_alpha_deg']:.2f} | " + " | ".join(kkt) + " |")
    return "\n".join(lines) + "\n"


def plots(records, baseline):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fm = [r["final"]["points"]["hover"]["figure_of_merit"] for r in records]
    eta = [r["final"]["points"]["cruise"]["efficiency"] for r in records]
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    ax.plot(eta, fm, "o-", label="optimized (BEMT)")
    for r, a, b in zip(records, eta, fm):
        ax.annotate(f"w={r['w']:.2f}", (a, b), textcoords="offset points", xytext=(4, 4), fontsize=7)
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


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=float, nargs="+", default=list(WEIGHTS))
    args = parser.parse_args(argv)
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
    records, x0 = [], None
    for w in args.weights:
        prob = problem_for_weight(settings, w)
        res, rec = run_point(prob, w, x0, OUT / f"w_{w:.2f}")
        records.append(rec)
        p = rec["final"]["points"]
        print(f"w={w:.2f}: {res.result}, FM {p['hover']['figure_of_merit']:.4f}, eta "
              f"{p['cruise']['efficiency']:.4f}, rpm {p['hover']['rpm']:.0f}/{p['cruise']['rpm']:.0f}, "
              f"collective {p['hover']['collective_deg']:.2f} deg, stat {rec['stationarity']:.1e}, "
              f"feas {rec['feasibility']:.1e}, {rec['iterations']} it, {rec['wall_time_s']:.1f} s", flush=True)
        x0 = res.x if res.result == "converged" else x0
    (OUT / "table.md").write_text(table(records, baseline))
    plots(records, baseline)
    return 0 if all(r["result"] == "converged" for r in records) else 1


if __name__ == "__main__":
    sys.exit(main())
