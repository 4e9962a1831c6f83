"""What one evaluation costs the optimizer in case 1: value-only and value + Jacobian calls of
``DesignProblem.objective_and_constraints`` at fresh points, beside the BEMT alone.

Rows, all measured in one run and interleaved (one call of each kind per round, in a random
order drawn anew each round, so a change of the machine's load, or what ran just before a
call, hits every row alike):

* case1, case1_noise: ``objective_and_constraints(x, gradients=False)`` (what a line search's
  trial point costs) and ``objective_and_constraints(x)`` (value + Jacobian), each at a new x
  (no cache hit), and the sequence an accepted SLSQP iterate costs (a value request, then the
  Jacobian at the same x);
* BEMT alone: efficiency and thrust of the baseline rotor and their reverse-mode gradient with
  respect to chord, twist and omega, as experiments/benchmarks/bemt.py "solve + gradient";
* WISDEM's Fortran CCBlade on the same rotor and polar (``--ccblade-python``, an interpreter
  that imports ``wisdem``, e.g. ``python -m venv /tmp/wisdem && /tmp/wisdem/bin/pip install
  wisdem``; ccblade_reference.py serves the calls from a subprocess, interleaved with the
  others in each round, timed inside it): value, value + analytic
  derivatives (one azimuth sector, like for like), and value + derivatives with CCBlade's
  default flow (8 sectors), when given.

Times are per call: best and median over ``--rounds`` rounds, after compilation (reported
separately). The header states the machine and its load (``uptime``); under load compare the
ratios, which are measured side by side.

    python experiments/benchmarks/case1_evaluation.py [--rounds 300] [--ccblade-python PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import time

import jax
import jax.numpy as jnp
import numpy as np

import proprotor_jax as pj
from proprotor_jax.problem import DesignProblem

V_INF, OMEGA = 37.432, 733.04  # the BEMT benchmark's operating point (7000 rpm)
CCBLADE_SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "ccblade_reference.py")


def _uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
        return f"load average {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f}"


def _timed(call):
    """call as a callable returning its own wall time [s]."""
    def run():
        t0 = time.perf_counter()
        call()
        return time.perf_counter() - t0

    return run


def case_calls(case: str, rng):
    """(compile seconds, {row name: callable of no arguments}) for one case; every call
    evaluates at a new point."""
    t0 = time.perf_counter()
    prob = DesignProblem.from_case(case)
    x0 = prob.initial_point()
    prob.objective_and_constraints(x0 + 1e-4, gradients=False)
    prob.objective_and_constraints(x0 + 2e-4)
    compile_s = time.perf_counter() - t0

    def fresh():
        return np.clip(x0 + 1e-3 * rng.standard_normal(x0.shape), 0.0, 1.0)

    def accepted():
        x = fresh()
        prob.objective_and_constraints(x, gradients=False)
        prob.objective_and_constraints(x, gradients=True)

    return compile_s, {
        f"{case}: value only": lambda: prob.objective_and_constraints(fresh(), gradients=False),
        f"{case}: value + Jacobian": lambda: prob.objective_and_constraints(fresh()),
        f"{case}: value, then Jacobian at the same x": accepted,
    }


def bemt_calls(rng):
    """(compile seconds, {row: callable}): the BEMT alone, value + gradient of (efficiency,
    thrust) with respect to (chord (20), twist (20), omega), at a perturbed chord each call."""
    from proprotor_jax.bemt import native

    rotor = pj.rotor_from_design(pj.baseline_design())
    finder = "native" if native.available() else "jax"

    def metrics(chord, twist, omega):
        r = pj.Rotor(rotor.radii, chord, twist, rotor.hub_radius, rotor.tip_radius, rotor.num_blades,
                     polar=rotor.polar)
        sol = pj.bemt.solve(r, V_INF, omega, root_finder=finder)
        return jnp.stack([sol.efficiency, sol.thrust])

    value_grad = jax.jit(lambda c, t, o: (metrics(c, t, o), jax.jacrev(metrics, argnums=(0, 1, 2))(c, t, o)))
    chord, twist = np.asarray(rotor.chord), np.asarray(rotor.twist)
    t0 = time.perf_counter()
    jax.block_until_ready(value_grad(chord, twist, OMEGA))
    compile_s = time.perf_counter() - t0
    eta, thrust = np.asarray(metrics(chord, twist, OMEGA))
    print(f"BEMT on the baseline rotor: thrust {thrust:.3f} N, efficiency {eta:.5f}")

    def call():
        c = chord * (1.0 + 1e-3 * rng.standard_normal(chord.shape))
        jax.block_until_ready(value_grad(c, twist, OMEGA))

    return compile_s, {f"BEMT alone ({finder} roots): value + gradient": call}


def ccblade_geometry() -> dict:
    """The baseline rotor and polar of the BEMT row, as ccblade_reference.py reads them."""
    rotor = pj.rotor_from_design(pj.baseline_design())
    p = rotor.polar
    return dict(radii=np.asarray(rotor.radii).tolist(), chord=np.asarray(rotor.chord).tolist(),
                twist=np.asarray(rotor.twist).tolist(), hub=float(rotor.hub_radius),
                tip=float(rotor.tip_radius), blades=int(rotor.num_blades), alpha=np.asarray(p.alpha).tolist(),
                reynolds=(10.0 ** np.asarray(p.log10_reynolds)).tolist(), cl=np.asarray(p.cl_table).tolist(),
                cd=np.asarray(p.cd_table).tolist(), v_inf=V_INF, rpm=OMEGA * 30.0 / np.pi,
                density=1.225, viscosity=1.7894e-5)


def ccblade_calls(python: str):
    """{row: callable returning the seconds of one CCBlade call} served by
    ccblade_reference.py in ``python`` (a subprocess, so that its calls interleave with the
    others), or {} with a printed reason."""
    try:
        proc = subprocess.Popen([python, CCBLADE_SCRIPT], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, text=True, bufsize=1)
        proc.stdin.write(json.dumps(ccblade_geometry()) + "\n")
        names, thrust, torque = json.loads(proc.stdout.readline())
    except (OSError, ValueError) as exc:
        print(f"CCBlade not run: {exc}")
        return {}
    print(f"CCBlade on the baseline rotor: thrust {thrust:.3f} N, torque {torque:.4f} N m")

    def call(index):
        proc.stdin.write(f"{index}\n")
        return float(proc.stdout.readline())

    return {name: (lambda i=i: call(i)) for i, name in enumerate(names)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=300)
    ap.add_argument("--ccblade-python", default=None,
                    help="a Python interpreter that imports wisdem (WISDEM's CCBlade), run beside")
    args = ap.parse_args()
    if args.rounds < 5:
        raise SystemExit("--rounds must be >= 5")
    print(f"machine: {platform.machine()}, {os.cpu_count()} CPUs; jax {jax.__version__} "
          f"({jax.default_backend()}, float64)")
    print(f"before: {_uptime()}")
    rng = np.random.default_rng(0)
    calls, compiles = {}, {}
    for case in ("case1", "case1_noise"):
        compiles[case], rows = case_calls(case, rng)
        calls.update(rows)
    compiles["BEMT alone"], rows = bemt_calls(rng)
    calls.update(rows)
    served = ccblade_calls(args.ccblade_python) if args.ccblade_python else {}
    if not args.ccblade_python:
        print("CCBlade: not run (no --ccblade-python; WISDEM is not installed in this environment)")
    samples = {name: [] for name in list(calls) + list(served)}
    timed = {**{name: _timed(call) for name, call in calls.items()}, **served}
    names = list(timed)
    order = np.random.default_rng(1)
    for _ in range(args.rounds):
        # a new order each round: what runs before a call (a heavy program that leaves the
        # caches cold, an idle wait on CCBlade after which the thread pool wakes up) changes
        # from round to round, the same for every row
        for i in order.permutation(len(names)):
            samples[names[i]].append(timed[names[i]]())
    times = {name: (float(np.min(s)), float(np.median(s))) for name, s in samples.items()}
    print(f"after: {_uptime()}")
    print("compile + set-up [s]: " + ", ".join(f"{k} {v:.1f}" for k, v in compiles.items()))
    bemt = next(v for k, v in times.items() if k.startswith("BEMT alone"))
    cc = times.get("CCBlade (WISDEM, Fortran): value + derivatives")
    print(f"{'per call':58s} {'best [ms]':>10s} {'median [ms]':>12s} {'/ BEMT':>8s} "
          f"{'CCBlade / this':>15s}")
    for name, (best, med) in times.items():
        speedup = f"{cc[0] / best:15.1f}" if cc is not None else f"{'n/a':>15s}"
        print(f"{name:58s} {best * 1e3:10.3f} {med * 1e3:12.3f} {best / bemt[0]:8.2f} {speedup}")
    for case in ("case1", "case1_noise"):
        v, j = times[f"{case}: value only"], times[f"{case}: value + Jacobian"]
        print(f"{case}: value only / value + Jacobian = {v[0] / j[0]:.2f} (best), {v[1] / j[1]:.2f} (median)")


if __name__ == "__main__":
    main()
