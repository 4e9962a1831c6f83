"""Cost of one optimizer iteration of a study case: what SLSQP's callback pays per iteration.

Per case: compilation (first call), then the median of ``--repeats`` timed iterations at
slightly different designs (so no cache is hit), each split into

* model: ``objective_and_constraints`` (one forward pass of the model and its Jacobian);
* report: the rest of a history record (``evaluate``: rpm, efficiency, thrust and OASPL for
  the progress line and history; an extra OASPL forward when OASPL is not a constraint and
  is not returned by the compiled function).

    python experiments/benchmarks/case_evaluation.py case4 case5 --repeats 3

Machine-dependent numbers: compare cases run in the same process on the same machine.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import proprotor_jax as pj  # noqa: F401  (enables float64)
from proprotor_jax.problem import DesignProblem


def time_case(case: str, repeats: int):
    t0 = time.perf_counter()
    prob = DesignProblem.from_case(case)
    x0 = prob.initial_point()
    prob.objective_and_constraints(x0 + 1e-4)
    prob.evaluate(x0 + 1e-4)
    compile_s = time.perf_counter() - t0
    model, report = [], []
    rng = np.random.default_rng(0)
    for _ in range(repeats):
        x = np.clip(x0 + 1e-3 * rng.standard_normal(x0.shape), 0.0, 1.0)
        t1 = time.perf_counter()
        prob.objective_and_constraints(x)
        t2 = time.perf_counter()
        prob.evaluate(x)
        t3 = time.perf_counter()
        model.append(t2 - t1)
        report.append(t3 - t2)
    return compile_s, statistics.median(model), statistics.median(report)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("cases", nargs="+")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    rows = [(c, *time_case(c, args.repeats)) for c in args.cases]
    print(f"{'case':8} {'setup+compile s':>16} {'model s':>9} {'report s':>9} {'iteration s':>12}")
    for case, comp, model, report in rows:
        print(f"{case:8} {comp:16.1f} {model:9.2f} {report:9.2f} {model + report:12.2f}")


if __name__ == "__main__":
    main()
