"""Cost of one optimizer iteration of a study case: what SLSQP's callback pays per iteration.

Per case: compilation (first call), then the median of ``--repeats`` timed iterations at
slightly different designs (so no cache is hit), each split into

* model: ``objective_and_constraints`` (one forward pass of the model and its Jacobian);
* report: the rest of a history record (``evaluate``: rpm, efficiency, thrust and OASPL for
  the progress line and history; an extra OASPL forward when OASPL is not a constraint and
  is not returned by the compiled function).

    python experiments/benchmarks/case_evaluation.py case4 case5 --repeats 3

Machine-dependent numbers: compare cases run in the same process on the same machine. The
header states the machine, its load and which Biot-Savart kernel the lattice uses; the last
column is the iteration in units of a reference measured in the same run (one native forward
sweep of 1e7 target-segment pairs), the number to compare across machines and commits. A
case-2 iteration costs about 1.2e3 reference sweeps with the native kernel and about 9e3 with
the pure-JAX fallback (whose reverse pass is the slow part): a silent fallback, or any other
regression of the lattice, shows up as a jump in that column.

    python experiments/benchmarks/case_evaluation.py case2 --repeats 2 [--require-native]

A case may carry settings overrides, ``CASE:field=value,field=value`` (values as JSON, ``null``
for None), to time a variant against its case in the same run, e.g. the cases' mesh without the
smoothed wake convection and the former 20 uniform strips:

    python experiments/benchmarks/case_evaluation.py case2 case2:convection_core_radius=null \
        'case2:num_stations=20,span_spacing="stations",convection_core_radius=null' --repeats 2
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

import proprotor_jax as pj  # noqa: F401  (enables float64)
from proprotor_jax.problem import DesignProblem
from proprotor_jax.uvlm import native
from proprotor_jax.uvlm.kernel import Segments, induced_velocity, resolve_backend

REFERENCE_PAIRS = (2000, 5000)  # targets x segments of the reference sweep


def reference_sweep_seconds(repeats: int = 5) -> float | None:
    """Best time [s] of one native Biot-Savart forward sweep of REFERENCE_PAIRS (None when
    the native kernel is unavailable)."""
    if not native.available():
        return None
    rng = np.random.default_rng(0)
    n, m = REFERENCE_PAIRS
    points = jnp.asarray(rng.uniform(-0.3, 0.3, (n, 3)))
    a = rng.uniform(-0.3, 0.3, (m, 3))
    segs = Segments(jnp.asarray(a), jnp.asarray(a + rng.normal(0.0, 0.01, (m, 3))),
                    jnp.asarray(rng.normal(0.0, 0.1, m)), jnp.full(m, 1e-6))
    fn = jax.jit(lambda p, s: induced_velocity(p, s, backend="native"))
    jax.block_until_ready(fn(points, segs))
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(points, segs))
        best = min(best, time.perf_counter() - t0)
    return best


def print_header():
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(f"machine: {platform.machine()}, {os.cpu_count()} CPUs, load average {load[0]:.2f}; "
          f"jax {jax.__version__}")
    reason = native.unavailable_reason()
    print(f"lattice Biot-Savart kernel: {resolve_backend(None)}"
          + ("" if reason is None else f" (native unavailable: {reason})"))


def parse_case(spec: str) -> tuple[str, dict]:
    """("case2", {"num_stations": 20}) from "case2:num_stations=20" (values as JSON).

    Raises:
        SystemExit: naming the spec when an override is not ``field=<JSON value>``.
    """
    case, _, rest = spec.partition(":")
    overrides = {}
    for item in filter(None, rest.split(",")):
        field, eq, value = item.partition("=")
        try:
            if not eq:
                raise ValueError("no '='")
            overrides[field.strip()] = json.loads(value)
        except ValueError as exc:
            raise SystemExit(f"cases: bad override {item!r} in {spec!r} (field=<JSON value>): {exc}") from exc
    return case, overrides


def time_case(spec: str, repeats: int):
    t0 = time.perf_counter()
    case, overrides = parse_case(spec)
    prob = DesignProblem.from_case(case, **overrides)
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
    ap.add_argument("--require-native", action="store_true",
                    help="exit with status 1 when the native Biot-Savart kernel is not in use")
    args = ap.parse_args()
    print_header()
    if args.require_native and resolve_backend(None) != "native":
        sys.exit("the native Biot-Savart kernel is not in use (see the header)")
    reference = reference_sweep_seconds()
    rows = [(c, *time_case(c, args.repeats)) for c in args.cases]
    if reference is not None:
        print(f"reference: native forward sweep of {REFERENCE_PAIRS[0]} x {REFERENCE_PAIRS[1]} pairs "
              f"{reference * 1e3:.2f} ms (best of 5)")
    width = max(8, *(len(c) for c in args.cases))
    print(f"{'case':{width}} {'setup+compile s':>16} {'model s':>9} {'report s':>9} {'iteration s':>12} "
          f"{'iteration / reference':>22}")
    for case, comp, model, report in rows:
        ratio = f"{(model + report) / reference:22.0f}" if reference is not None else f"{'n/a':>22}"
        print(f"{case:{width}} {comp:16.1f} {model:9.2f} {report:9.2f} {model + report:12.2f} {ratio}")


if __name__ == "__main__":
    main()
