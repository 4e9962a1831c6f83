"""Multi-start check of case 1: SLSQP from several starting points inside the bounds.

Usage: python experiments/multistart_case1.py [--starts 5] [--out experiments/results/case1]
Prints a table (start, iterations, efficiency, rpm, stationarity, distance to the best x)
and writes multistart.json beside the case-1 result.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import numpy as np

import proprotor_jax as pj
from proprotor_jax.problem import DesignProblem


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--starts", type=int, default=5)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--out", default="experiments/results/case1")
    args = ap.parse_args()
    prob = DesignProblem.from_case("case1", track_oaspl=False)
    rng = np.random.default_rng(args.seed)
    x0 = prob.initial_point()
    starts = [x0] + [np.clip(x0 + rng.uniform(-0.15, 0.15, x0.size), 0.02, 0.98) for _ in range(args.starts - 1)]
    rows = []
    for i, xs in enumerate(starts):
        t = time.perf_counter()
        res = pj.optimize(prob, pj.SLSQP(), x0=xs, progress=False)
        e = prob.evaluate(res.x)
        rows.append({"start": i, "x0": xs.tolist(), "x": res.x.tolist(), "success": res.success,
                     "iterations": res.iterations, "efficiency": e["efficiency"], "rpm": e["rpm"],
                     "stationarity": res.kkt["stationarity"], "feasibility": res.kkt["feasibility"],
                     "wall_time_s": time.perf_counter() - t})
    best = max(rows, key=lambda r: r["efficiency"])
    print(f"{'start':>5} {'ok':>3} {'iter':>5} {'efficiency':>12} {'rpm':>8} {'stationarity':>12} "
          f"{'|x - x_best|':>12} {'d eta':>9}")
    for r in rows:
        dist = float(np.max(np.abs(np.array(r["x"]) - np.array(best["x"]))))
        r["distance_to_best"] = dist
        print(f"{r['start']:5d} {str(r['success'])[0]:>3} {r['iterations']:5d} {r['efficiency']:12.8f} "
              f"{r['rpm']:8.1f} {r['stationarity']:12.2e} {dist:12.2e} {best['efficiency'] - r['efficiency']:9.1e}")
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "multistart.json").write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
