"""Is a committed UVLM optimum converged in the lattice's own parameters? Forward only.

Evaluates the final design of experiments/results/<case>/result.json with the case's UVLM
settings, then with twice the wake length (revolutions), twice the time steps per revolution
and twice the chordwise panels, one at a time, and with the BEMT on the same polar, and prints
a table (thrust [N], torque [N m], efficiency, wall time incl. compilation [s]).

    python experiments/check_uvlm_convergence.py case2
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import time

import jax
import numpy as np

from proprotor_jax.problem import DesignProblem, design_from_scaled, analyze

EXPERIMENTS = pathlib.Path(__file__).resolve().parent


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case")
    args = parser.parse_args(argv)
    result = json.loads((EXPERIMENTS / "results" / args.case / "result.json").read_text())
    prob = DesignProblem.from_case(args.case.removesuffix("_auglag"))
    base = prob.settings
    if base.model != "uvlm":
        raise SystemExit(f"{args.case} is not a UVLM case")
    x = np.asarray(result["x"])
    variants = [
        (f"case settings: {base.num_revolutions} rev x {base.steps_per_revolution} steps, "
         f"{base.num_chordwise_panels} chordwise", {}),
        (f"{2 * base.num_revolutions} revolutions", {"num_revolutions": 2 * base.num_revolutions}),
        (f"{2 * base.steps_per_revolution} steps per revolution",
         {"steps_per_revolution": 2 * base.steps_per_revolution}),
        (f"{2 * base.num_chordwise_panels} chordwise panels",
         {"num_chordwise_panels": 2 * base.num_chordwise_panels}),
        ("BEMT, same polar", {"model": "bemt"}),
    ]
    print(f"{args.case}: final design of result.json (eta {result['final']['efficiency']:.4f} "
          f"at {result['final']['rpm']:.1f} rpm)")
    print(f"{'model':48s} {'thrust':>9s} {'torque':>8s} {'eta':>7s} {'time':>6s}")
    for label, change in variants:
        s = dataclasses.replace(base, **change)
        t0 = time.perf_counter()
        out = jax.jit(lambda x, s=s: analyze(design_from_scaled(x, s), s, with_oaspl=False))(x)
        print(f"{label:48s} {float(out['thrust']):9.3f} {float(out['torque']):8.4f} "
              f"{float(out['efficiency']):7.4f} {time.perf_counter() - t0:6.0f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
