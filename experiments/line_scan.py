"""Is a case's model smooth where the optimizer works? Forward-only scan along a line.

Evaluates thrust [N], efficiency and OASPL [dB] at x(t) = x_end + t d, where x_end is the
last iterate of a run's history.jsonl and d the unit vector from an earlier iterate to it (in
the scaled design space the optimizer sees), and prints each value with the difference
quotients between neighbouring points. A model that is smooth on the scale of the steps
gives slowly varying quotients; quotients that jump from one interval to the next show
structure finer than the optimizer's steps, which a quadratic model (SLSQP's) cannot follow,
however exact the gradient. Settings can be changed for the scan (e.g. --set wing=false,
--set wake_velocity=axial) to find which part of the model causes it.

    python experiments/line_scan.py case6 --from-iteration 11 \\
        --t -0.02 -0.0175 -0.015 -0.01375 -0.0125 -0.01 -0.0075 --out scan.jsonl

Each point is appended to --out (JSON lines) as it is computed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import time

import jax
import jax.numpy as jnp
import numpy as np

from proprotor_jax.problem import DesignProblem, analyze, design_from_scaled

EXPERIMENTS = pathlib.Path(__file__).resolve().parent


def _parse_setting(text: str, settings):
    if "=" not in text:
        raise ValueError(f"--set expects KEY=VALUE, got {text!r}")
    key, value = text.split("=", 1)
    fields = {f.name: f for f in dataclasses.fields(settings)}
    if key not in fields:
        raise ValueError(f"--set: unknown setting {key!r}")
    current = getattr(settings, key)
    if isinstance(current, bool):
        if value.lower() not in ("true", "false"):
            raise ValueError(f"--set {key}: expected true or false, got {value!r}")
        return key, value.lower() == "true"
    if isinstance(current, (int, float)):
        return key, type(current)(value)
    return key, value


def scan(settings, x_end, direction, ts, out_path=None):
    """Rows (t, thrust, efficiency, oaspl) of the forward model along x_end + t direction."""
    f = jax.jit(lambda x: analyze(design_from_scaled(x, settings), settings, with_oaspl=settings.acoustic))
    rows = []
    for t in ts:
        t0 = time.perf_counter()
        o = f(jnp.asarray(x_end + t * direction))
        row = {"t": float(t), "thrust": float(o["thrust"]), "efficiency": float(o["efficiency"]),
               "oaspl": float(o["oaspl"]) if settings.acoustic else None}
        rows.append(row)
        if out_path is not None:
            with open(out_path, "a") as fh:
                fh.write(json.dumps(row) + "\n")
        noise = f"OASPL {row['oaspl']:.6f} dB" if row["oaspl"] is not None else "no OASPL"
        print(f"t = {t:+.5f}: thrust {row['thrust']:.6f} N, efficiency {row['efficiency']:.8f}, "
              f"{noise} ({time.perf_counter() - t0:.0f} s)", flush=True)
    return rows


def quotient_table(rows) -> str:
    """Difference quotients between neighbouring scan points, one line per interval."""
    lines = [f"{'interval':>21s} {'dT/dt [N]':>11s} {'deta/dt':>10s} {'dOASPL/dt [dB]':>15s}"]
    for a, b in zip(rows[:-1], rows[1:]):
        h = b["t"] - a["t"]
        q = [(b[k] - a[k]) / h if a[k] is not None else float("nan") for k in ("thrust", "efficiency", "oaspl")]
        lines.append(f"[{a['t']:+.5f}, {b['t']:+.5f}] {q[0]:11.4f} {q[1]:10.5f} {q[2]:15.4f}")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case", help="config name in experiments/ (results in experiments/results/CASE)")
    parser.add_argument("--from-iteration", type=int, required=True,
                        help="history iteration whose iterate, with the last one, sets the direction")
    parser.add_argument("--t", type=float, nargs="+", required=True, help="offsets along the unit direction")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="change a case setting for the scan (repeatable)")
    parser.add_argument("--out", type=pathlib.Path, help="JSON lines, one per point, appended")
    args = parser.parse_args(argv)
    history = [json.loads(line) for line in
               (EXPERIMENTS / "results" / args.case / "history.jsonl").read_text().splitlines()]
    by_iteration = {r["iteration"]: r for r in history}
    if args.from_iteration not in by_iteration or args.from_iteration == history[-1]["iteration"]:
        raise ValueError(f"--from-iteration must name an earlier iteration of the history "
                         f"(1..{history[-1]['iteration'] - 1}), got {args.from_iteration}")
    x_end = np.asarray(history[-1]["x"])
    direction = x_end - np.asarray(by_iteration[args.from_iteration]["x"])
    direction /= np.linalg.norm(direction)
    settings = DesignProblem.from_case(args.case.removesuffix("_auglag")).settings
    changes = dict(_parse_setting(s, settings) for s in args.set)
    settings = dataclasses.replace(settings, **changes)
    print(f"{args.case}: from iteration {args.from_iteration} to {history[-1]['iteration']}, "
          f"changed settings {changes or 'none'}", flush=True)
    rows = scan(settings, x_end, direction, sorted(args.t), args.out)
    print(quotient_table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
