"""Long wakes: cost and loads against the number of revolutions, full and truncated wakes.

The study's baseline propeller at paper size (20 stations, 8 chordwise panels, 20 steps per
revolution) in cruise (V = 37.43 m/s, 7000 rpm) and in hover (V = 0, 7000 rpm): for 1 to 12
revolutions, the forward time, the value + gradient time (gradient of the mean last-revolution
thrust with respect to the 20 chord values), and thrust and torque of the last revolution, with
the full wake (every shed row kept: the all-pairs cost grows with the square of the wake) and
with the wake truncated to its newest rows (``max_wake_rows``: the cost per step stops growing).
The truncation error is measured against the full wake at the same revolutions.

    python experiments/benchmarks/long_wakes.py [--revolutions 1 2 3 4 6 8 12] [--keep 40 60]
        [--no-gradient] [--out experiments/results/long_wakes]

Prints a table with the machine and its load, writes DIR/table.md, results.json and
long_wakes.png. Times are best of one run each (compilation excluded: every configuration is
run twice and the second run timed).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import proprotor_jax as pj  # noqa: E402

AIR = pj.Atmosphere(1.225, 340.294, 1.7894e-5)
SPR = 20


def runner(v_inf, num_revolutions, max_wake_rows):
    template = pj.rotor_from_design(pj.baseline_design(), num_stations=20)
    omega = pj.baseline_design().omega

    def loads(chord):
        rotor = eqx.tree_at(lambda r: r.chord, template, chord)
        sim = pj.uvlm.simulate(rotor=rotor, v_inf=v_inf, omega=omega, air=AIR, num_chord=8,
                               num_revolutions=num_revolutions, steps_per_revolution=SPR,
                               max_wake_rows=max_wake_rows, corrections=pj.uvlm.Corrections(prandtl_glauert=False))
        return sim.mean_thrust_last_revolution, sim.mean_torque_last_revolution

    forward = jax.jit(loads)
    gradient = jax.jit(jax.value_and_grad(lambda c: loads(c)[0]))
    return template.chord, forward, gradient


def timed(fn, *args):
    jax.block_until_ready(fn(*args))
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn(*args))
    return time.perf_counter() - t0, out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--revolutions", nargs="+", type=int, default=[1, 2, 3, 4, 6, 8, 12])
    ap.add_argument("--keep", nargs="+", type=int, default=[40, 60], help="truncations: newest wake rows kept")
    ap.add_argument("--no-gradient", action="store_true")
    ap.add_argument("--out", default=str(pathlib.Path(__file__).resolve().parents[1] / "results" / "long_wakes"))
    args = ap.parse_args()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"machine: {platform.machine()}, {os.cpu_count()} CPUs, load average {load:.2f}; jax {jax.__version__}; "
          f"kernel {pj.uvlm.kernel.resolve_backend(None)}")
    rows = []
    for label, v in (("cruise", 37.43234), ("hover", 0.0)):
        for nrev in args.revolutions:
            for keep in [None] + [k for k in args.keep if k < (nrev + 1) * SPR]:
                chord, forward, gradient = runner(v, nrev, keep)
                t_f, (thrust, torque) = timed(forward, chord)
                t_g = timed(gradient, chord)[0] if not args.no_gradient else float("nan")
                row = dict(condition=label, revolutions=nrev, wake_rows=keep, forward_s=t_f, value_gradient_s=t_g,
                           thrust=float(thrust), torque=float(torque))
                rows.append(row)
                print(f"{label:6} {nrev:3d} rev  wake {'full' if keep is None else keep:>4}  forward {t_f:7.2f} s  "
                      f"value+grad {t_g:7.2f} s  T {float(thrust):8.3f} N  Q {float(torque):.5f} N m", flush=True)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(dict(load=load, rows=rows), indent=1))
    full = {(r["condition"], r["revolutions"]): r for r in rows if r["wake_rows"] is None}
    lines = [f"# Long wakes (baseline, paper size; machine {platform.machine()}, {os.cpu_count()} CPUs, load {load:.1f})",
             "", "| condition | revolutions | wake rows kept | forward [s] | value + gradient [s] | T [N] | Q [N m] | "
             "T vs full | Q vs full |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ref = full[(r["condition"], r["revolutions"])]
        lines.append(f"| {r['condition']} | {r['revolutions']} | {'all' if r['wake_rows'] is None else r['wake_rows']} | "
                     f"{r['forward_s']:.2f} | {r['value_gradient_s']:.2f} | {r['thrust']:.3f} | {r['torque']:.5f} | "
                     f"{r['thrust'] / ref['thrust'] - 1:+.2%} | {r['torque'] / ref['torque'] - 1:+.2%} |")
    (out / "table.md").write_text("\n".join(lines) + "\n")
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for cond, ls in (("cruise", "-"), ("hover", "--")):
        for keep in [None] + args.keep:
            sel = [r for r in rows if r["condition"] == cond and r["wake_rows"] == keep]
            if not sel:
                continue
            name = f"{cond}, {'full wake' if keep is None else f'{keep} rows'}"
            axes[0].plot([r["revolutions"] for r in sel], [r["forward_s"] for r in sel], "o" + ls, label=name)
            axes[1].plot([r["revolutions"] for r in sel], [r["thrust"] for r in sel], "o" + ls, label=name)
    axes[0].set(xlabel="revolutions", ylabel="forward time [s]", title="cost")
    axes[1].set(xlabel="revolutions", ylabel="thrust, last revolution [N]", title="thrust")
    for ax in axes:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "long_wakes.png", dpi=120)


if __name__ == "__main__":
    main()
