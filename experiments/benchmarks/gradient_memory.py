"""Peak memory and time of a lattice case's gradient, with the time steps stored or recomputed.

For each case spec (as in case_evaluation.py: ``CASE[:field=<JSON>,...]``) and each setting of
``checkpoint_steps`` (False: the reverse pass keeps every time step's intermediates from the
forward pass; True: it recomputes each step from its carry, ``jax.checkpoint``), a child
process builds the DesignProblem, compiles, then times a value-only call and a value +
Jacobian call of ``objective_and_constraints`` at fresh points; its peak resident memory
(compilation included) is read from the child's ``ru_maxrss``. Memory is per process, so the
variants never share a heap. The table gives both variants side by side with the ratio of
their times and the largest relative difference of their Jacobians (the same problem: rounding).

    python experiments/benchmarks/gradient_memory.py case6 [case2 ...] [--modes stored checkpointed]

The header states the machine and its load at the start and the end: compare the rows of one
run (the variants of a case run one after another, so a change of load hits them unevenly).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time

import numpy as np

MODES = {"stored": False, "checkpointed": True}


def child(spec: str, checkpoint: bool) -> dict:
    """One variant, in this (child) process: times [s], peak RSS [GB], the Jacobian."""
    from case_evaluation import parse_case

    from proprotor_jax.problem import DesignProblem

    case, overrides = parse_case(spec)
    t0 = time.perf_counter()
    prob = DesignProblem.from_case(case, **overrides, checkpoint_steps=checkpoint)
    x0 = prob.initial_point()
    prob.objective_and_constraints(x0 + 1e-4, gradients=False)
    prob.objective_and_constraints(x0 + 2e-4)
    setup = time.perf_counter() - t0
    t1 = time.perf_counter()
    prob.objective_and_constraints(x0 + 3e-4, gradients=False)
    t2 = time.perf_counter()
    _, _, df, dg = prob.objective_and_constraints(x0 + 4e-4)
    t3 = time.perf_counter()
    return {"setup_s": setup, "value_s": t2 - t1, "value_jacobian_s": t3 - t2,
            "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,
            "jacobian": np.vstack([df, dg]).tolist()}


def run_child(spec: str, mode: str) -> dict:
    here = os.path.dirname(os.path.abspath(__file__))
    code = (f"import json, sys; sys.path.insert(0, {here!r}); import gradient_memory as g; "
            f"print('RESULT ' + json.dumps(g.child({spec!r}, {MODES[mode]!r})))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
    if proc.returncode != 0 or not lines:
        raise SystemExit(f"{spec} ({mode}) failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")
    return json.loads(lines[-1][len("RESULT "):])


def load() -> str:
    a = os.getloadavg()
    return f"{a[0]:.2f}, {a[1]:.2f}, {a[2]:.2f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("cases", nargs="+", help="case specs, e.g. case6 or case6:num_stations=20")
    ap.add_argument("--modes", nargs="+", choices=tuple(MODES), default=tuple(MODES))
    args = ap.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} CPUs; load average at start {load()}")
    print("| case | steps | set-up + compile [s] | value [s] | value + Jacobian [s] | "
          "Jacobian / value | peak RSS [GB] | time vs stored | Jacobian vs stored (max rel) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for spec in args.cases:
        results = {}
        for mode in args.modes:
            r = results[mode] = run_child(spec, mode)
            ref = results.get("stored")
            vs, dj = "-", "-"
            if ref is not None and mode != "stored":
                vs = f"{r['value_jacobian_s'] / ref['value_jacobian_s']:.2f}x"
                a, b = np.asarray(r["jacobian"]), np.asarray(ref["jacobian"])
                dj = f"{np.max(np.abs(a - b)) / np.max(np.abs(b)):.1e}"
            print(f"| {spec} | {mode} | {r['setup_s']:.0f} | {r['value_s']:.1f} | {r['value_jacobian_s']:.1f} | "
                  f"{r['value_jacobian_s'] / r['value_s']:.2f} | {r['peak_rss_gb']:.2f} | {vs} | {dj} |",
                  flush=True)
    print(f"load average at the end {load()}")


if __name__ == "__main__":
    main()
