"""Long wakes: cost and loads against the number of revolutions, full and truncated wakes.

The study's baseline propeller (7000 rpm) in cruise (V = 37.43 m/s) and in hover (V = 0), with
the corrections of the study's lattice cases (Prandtl-Glauert off as in every case config,
section drag and the stall limiter on; ``--inviscid`` for ``Corrections.none()``). For each
number of revolutions: the forward time (mean last-revolution thrust and torque), the value +
gradient time (mean last-revolution thrust and its gradient with respect to the station
chords), the compile times, thrust T, torque Q, power P = Q Omega and, in hover, the figure of
merit FOM = T^1.5 / sqrt(2 rho A) / P over the full disk (A = pi R^2) and over the annulus
outside the hub (A = pi (R^2 - R_hub^2)). Each wake is run full (every shed row kept: the
all-pairs free-wake cost grows with the square of the wake length) and truncated to its newest
rows (``max_wake_rows``; the cost per step stops growing); the truncation error is measured
against the full wake at the same revolutions.

    python experiments/benchmarks/long_wakes.py [--conditions cruise hover]
        [--revolutions 1 2 3 4 6 8 12] [--keep 40 60] [--gradient-revolutions 3 12]
        [--gradient-wakes full 40 60]
        [--sizes 10x4 20x8 40x8 --size-revolutions 3] [--inviscid] [--no-resume]
        [--out experiments/results/long_wakes]

Progress is printed per run; DIR/results.json, table.md and long_wakes.png are rewritten after
every run, and a rerun skips the runs already in results.json (``--no-resume`` starts over), so
an interrupted run loses nothing. Times: compilation measured apart (``jit(...).lower().compile()``),
then one timed call (the best of two when a call takes under 2 s).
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
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import proprotor_jax as pj

AIR = pj.Atmosphere(1.225, 340.294, 1.7894e-5)
SPR = 20
CONDITIONS = {"cruise": 37.43234, "hover": 0.0}


def runner(v_inf, num_revolutions, max_wake_rows, num_stations=20, num_chord=8, inviscid=False):
    """(chord0, forward, value_and_grad, rotor): jitted functions of the station chords [m]:
    forward -> (T [N], Q [N m]) last-revolution means; value_and_grad -> (T, dT/dchord)."""
    template = pj.rotor_from_design(pj.baseline_design(), num_stations=num_stations)
    omega = pj.baseline_design().omega
    corrections = pj.uvlm.Corrections.none() if inviscid else pj.uvlm.Corrections(prandtl_glauert=False)

    def loads(chord):
        rotor = eqx.tree_at(lambda r: r.chord, template, chord)
        numerics = pj.uvlm.LatticeNumerics(num_chord=num_chord, num_revolutions=num_revolutions,
                                           steps_per_revolution=SPR, max_wake_rows=max_wake_rows)
        sim = pj.uvlm.simulate(rotor=rotor, v_inf=v_inf, omega=omega, air=AIR, numerics=numerics,
                               corrections=corrections)
        return sim.mean_thrust_last_revolution, sim.mean_torque_last_revolution

    return template.chord, jax.jit(loads), jax.jit(jax.value_and_grad(lambda c: loads(c)[0])), template


def timed(fn, x):
    """(compile [s], run [s], output): compile apart, then one call (best of two if < 2 s)."""
    t0 = time.perf_counter()
    compiled = fn.lower(x).compile()
    t_compile = time.perf_counter() - t0
    best, out = float("inf"), None
    for _ in range(2):
        t0 = time.perf_counter()
        out = jax.block_until_ready(compiled(x))
        best = min(best, time.perf_counter() - t0)
        if best >= 2.0:
            break
    return t_compile, best, out


def figure_of_merit(thrust, power, area):
    """T^1.5 / sqrt(2 rho A) / P (0 where T <= 0)."""
    return float(max(thrust, 0.0) ** 1.5 / np.sqrt(2.0 * AIR.density * area) / power)


def bemt_hover(num_stations=20):
    """The BEMT in hover at the same operating point and corrections (Prandtl-Glauert off):
    dict of T [N], Q [N m], P [W], FOM over the disk and over the annulus."""
    design = pj.baseline_design()
    rotor = pj.rotor_from_design(design, num_stations=num_stations)
    sol = pj.bemt.solve(rotor, v_inf=0.0, omega=design.omega, air=AIR, mach_correction=False)
    thrust, torque = float(sol.thrust), float(sol.torque)
    power = torque * float(design.omega)
    tip, hub = float(rotor.tip_radius), float(rotor.hub_radius)
    return dict(stations=num_stations, thrust=thrust, torque=torque, power=power,
                fom_disk=figure_of_merit(thrust, power, np.pi * tip**2),
                fom_annulus=figure_of_merit(thrust, power, np.pi * (tip**2 - hub**2)))


def key(row):
    return (row["condition"], row["revolutions"], row["wake_rows"], row["stations"], row["chordwise"],
            row["inviscid"])


def run_one(condition, nrev, keep, stations, chordwise, inviscid, row=None):
    """The forward run (``row`` None: a new row) or the value + gradient run (into ``row``)."""
    chord, forward, gradient, rotor = runner(CONDITIONS[condition], nrev, keep, stations, chordwise, inviscid)
    if row is not None:
        row = dict(row)
        row["compile_gradient_s"], row["value_gradient_s"] = timed(gradient, chord)[:2]
        row["load_average"] = max(row["load_average"], os.getloadavg()[0])
        return row
    c_f, t_f, (thrust, torque) = timed(forward, chord)
    omega = float(pj.baseline_design().omega)
    power = float(torque) * omega
    tip, hub = float(rotor.tip_radius), float(rotor.hub_radius)
    row = dict(condition=condition, revolutions=nrev, wake_rows=keep, stations=stations, chordwise=chordwise,
               inviscid=inviscid, compile_forward_s=c_f, forward_s=t_f, compile_gradient_s=float("nan"),
               value_gradient_s=float("nan"), thrust=float(thrust), torque=float(torque), power=power,
               load_average=os.getloadavg()[0])
    if condition == "hover":
        row["fom_disk"] = figure_of_merit(row["thrust"], power, np.pi * tip**2)
        row["fom_annulus"] = figure_of_merit(row["thrust"], power, np.pi * (tip**2 - hub**2))
    else:
        row["efficiency"] = row["thrust"] * CONDITIONS[condition] / power
    return row


def fmt(x, spec):
    return "-" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, spec)


def write_outputs(out, header, rows, bemt=None):
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(dict(header=header, bemt_hover=bemt, rows=rows), indent=1))
    full = {key(r)[:2] + key(r)[3:]: r for r in rows if r["wake_rows"] is None}
    lines = [f"# Long wakes (baseline, 7000 rpm, {SPR} steps per revolution)", "", header, "",
             "| condition | stations x chordwise | corrections | revolutions | wake rows kept | compile fwd [s] | "
             "forward [s] | compile grad [s] | value + gradient [s] | T [N] | Q [N m] | T vs full | Q vs full | "
             "FOM (disk) | FOM (annulus) | eta | load |", "|" + "---|" * 17]
    for r in sorted(rows, key=lambda r: (r["condition"], r["inviscid"], r["stations"], r["chordwise"],
                                         r["revolutions"], -1 if r["wake_rows"] is None else r["wake_rows"])):
        ref = full.get(key(r)[:2] + key(r)[3:])
        dt = "-" if ref is None else f"{r['thrust'] / ref['thrust'] - 1:+.2%}"
        dq = "-" if ref is None else f"{r['torque'] / ref['torque'] - 1:+.2%}"
        lines.append(
            f"| {r['condition']} | {r['stations']}x{r['chordwise']} | {'none' if r['inviscid'] else 'cases'} | "
            f"{r['revolutions']} | {'all' if r['wake_rows'] is None else r['wake_rows']} | "
            f"{fmt(r['compile_forward_s'], '.1f')} | {fmt(r['forward_s'], '.2f')} | "
            f"{fmt(r['compile_gradient_s'], '.1f')} | {fmt(r['value_gradient_s'], '.2f')} | {r['thrust']:.3f} | "
            f"{r['torque']:.5f} | {dt} | {dq} | {fmt(r.get('fom_disk'), '.4f')} | "
            f"{fmt(r.get('fom_annulus'), '.4f')} | {fmt(r.get('efficiency'), '.4f')} | {r['load_average']:.1f} |")
    if bemt is not None:
        lines += ["", f"BEMT in hover ({bemt['stations']} stations, the same corrections): T {bemt['thrust']:.3f} N, "
                  f"Q {bemt['torque']:.5f} N m, FOM {bemt['fom_disk']:.4f} (disk), {bemt['fom_annulus']:.4f} (annulus)"]
    (out / "table.md").write_text("\n".join(lines + summary(rows)) + "\n")
    plot(out, rows)


def summary(rows, short=3):
    """Markdown lines: per condition and wake, the cost of the longest run against the full
    wake at ``short`` revolutions (same run, same load) and the loads against the full wake at
    the longest run's revolutions ("-" where that run is not in ``rows``)."""
    lines = ["", f"Cost of the longest run against the full wake at {short} revolutions; loads against the "
             "full wake at the same revolutions:", "",
             "| condition | stations x chordwise | revolutions | wake rows kept | forward / forward(full, "
             f"{short} rev) | value+grad / value+grad(full, {short} rev) | T vs full | Q vs full |",
             "|" + "---|" * 8]
    for r in sorted(rows, key=lambda r: (r["condition"], r["stations"], -1 if r["wake_rows"] is None
                                         else r["wake_rows"])):
        same = [q for q in rows if key(q)[:1] + key(q)[2:] == key(r)[:1] + key(r)[2:]]
        if r["inviscid"] or r["revolutions"] != max(q["revolutions"] for q in same):
            continue
        base = [q for q in rows if q["wake_rows"] is None and q["revolutions"] == short
                and key(q)[:1] + key(q)[3:] == key(r)[:1] + key(r)[3:]]
        full = [q for q in rows if q["wake_rows"] is None and key(q)[:2] + key(q)[3:] == key(r)[:2] + key(r)[3:]]
        if not base or r["revolutions"] == short:
            continue
        b = base[0]
        dt, dq = ((f"{r['thrust'] / full[0]['thrust'] - 1:+.2%}", f"{r['torque'] / full[0]['torque'] - 1:+.2%}")
                  if full else ("-", "-"))
        lines.append(f"| {r['condition']} | {r['stations']}x{r['chordwise']} | {r['revolutions']} | "
                     f"{'all' if r['wake_rows'] is None else r['wake_rows']} | {r['forward_s'] / b['forward_s']:.2f} | "
                     f"{fmt(r['value_gradient_s'] / b['value_gradient_s'], '.2f')} | "
                     f"{dt} | {dq} |")
    return lines


def plot(out, rows):
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    sizes = [(r["stations"], r["chordwise"]) for r in rows]
    size = max(set(sizes), key=sizes.count)  # the revolution sweep's
    base = [r for r in rows if (r["stations"], r["chordwise"]) == size and not r["inviscid"]]
    keeps = sorted({r["wake_rows"] for r in base if r["wake_rows"] is not None})
    for cond, ls in (("cruise", "-"), ("hover", "--")):
        for keep in [None] + keeps:
            sel = sorted((r for r in base if r["condition"] == cond and r["wake_rows"] == keep),
                         key=lambda r: r["revolutions"])
            if not sel:
                continue
            name = f"{cond}, {'full wake' if keep is None else f'{keep} rows'}"
            revs = [r["revolutions"] for r in sel]
            line, = axes[0].plot(revs, [r["forward_s"] for r in sel], "o" + ls, label=name + ", forward")
            grad = [(r["revolutions"], r["value_gradient_s"]) for r in sel if np.isfinite(r["value_gradient_s"])]
            if grad:
                axes[0].plot(*zip(*grad), "s:", color=line.get_color(), label=name + ", value + grad")
            axes[1 if cond == "cruise" else 2].plot(revs, [r["thrust"] for r in sel], "o" + ls, label=name)
    axes[0].set(xlabel="revolutions", ylabel="time [s]", title=f"cost ({size[0]} x {size[1]} panels)", yscale="log")
    axes[1].set(xlabel="revolutions", ylabel="thrust, last revolution [N]", title="cruise, V = 37.43 m/s")
    axes[2].set(xlabel="revolutions", ylabel="thrust, last revolution [N]", title="hover, V = 0")
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "long_wakes.png", dpi=120)
    plt.close(fig)


def plan(args):
    """The runs, in order: every forward run (revolution sweep, then the sizes), then the value +
    gradient runs: (condition, revolutions, keep, stations, chordwise, inviscid, gradient)."""
    runs = []
    for nrev in args.revolutions:
        for cond in args.conditions:
            full = [] if nrev in args.skip_full_at else [None]
            for keep in full + [k for k in args.keep if k < (nrev + 1) * SPR]:
                runs.append((cond, nrev, keep, args.stations, args.chordwise, args.inviscid))
    for size in args.sizes:
        n, m = (int(v) for v in size.split("x"))
        for cond in args.conditions:
            runs.append((cond, args.size_revolutions, None, n, m, args.inviscid))
    # truncated wakes and short runs first: the full wake at many revolutions is the longest run
    wakes = {None if w == "full" else int(w) for w in args.gradient_wakes}
    grads = sorted((r + (True,) for r in runs if r[1] in args.gradient_revolutions and r[2] in wakes),
                   key=lambda r: (r[2] is None and r[1] == max(args.gradient_revolutions), r[1]))
    return [r + (False,) for r in runs] + grads


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--conditions", nargs="+", default=["cruise", "hover"], choices=sorted(CONDITIONS))
    ap.add_argument("--revolutions", nargs="+", type=int, default=[1, 2, 3, 4, 6, 8, 12])
    ap.add_argument("--keep", nargs="*", type=int, default=[40, 60], help="truncations: newest wake rows kept")
    ap.add_argument("--gradient-revolutions", nargs="*", type=int, default=[3, 12],
                    help="revolution counts at which value + gradient is timed too (none: forward only)")
    ap.add_argument("--gradient-wakes", nargs="+", default=["full", "40", "60"],
                    help="wakes (full or rows kept) whose value + gradient is timed")
    ap.add_argument("--skip-full-at", nargs="*", type=int, default=[],
                    help="revolution counts whose full wake is not run (another run has it)")
    ap.add_argument("--stations", type=int, default=20, help="stations of the revolution sweep")
    ap.add_argument("--chordwise", type=int, default=8, help="chordwise panels of the revolution sweep")
    ap.add_argument("--sizes", nargs="*", default=[], help="stations x chordwise panels, e.g. 10x4 40x8")
    ap.add_argument("--size-revolutions", type=int, default=3)
    ap.add_argument("--inviscid", action="store_true", help="Corrections.none() (the potential-flow lattice)")
    ap.add_argument("--no-resume", action="store_true", help="ignore the runs already in DIR/results.json")
    ap.add_argument("--out", default=str(pathlib.Path(__file__).resolve().parents[1] / "results" / "long_wakes"))
    args = ap.parse_args()
    out = pathlib.Path(args.out)
    header = (f"machine: {platform.machine()}, {os.cpu_count()} CPUs; jax {jax.__version__}; kernel "
              f"{pj.uvlm.kernel.resolve_backend(None)}; float64; load average at each run in the last column")
    print(header, flush=True)
    rows = []
    if (out / "results.json").exists() and not args.no_resume:
        rows = json.loads((out / "results.json").read_text())["rows"]
    bemt = bemt_hover() if "hover" in args.conditions else None
    if bemt is not None:
        print(f"BEMT hover: T {bemt['thrust']:.3f} N  Q {bemt['torque']:.5f} N m  FOM {bemt['fom_disk']:.4f} (disk)",
              flush=True)
    done = {key(r): r for r in rows}
    for cond, nrev, keep, n, m, inviscid, grad in plan(args):
        k = (cond, nrev, keep, n, m, inviscid)
        if k in done and (not grad or np.isfinite(done[k]["value_gradient_s"])):
            continue
        row = run_one(cond, nrev, keep, n, m, inviscid, done[k] if grad else None)
        rows = [r for r in rows if key(r) != k] + [row]
        done[k] = row
        write_outputs(out, header, rows, bemt)
        what = (f"value+grad {row['value_gradient_s']:7.2f} s (compile {row['compile_gradient_s']:.1f})" if grad
                else f"forward {row['forward_s']:7.2f} s (compile {row['compile_forward_s']:.1f})")
        print(f"{cond:6} {n}x{m} {nrev:3d} rev  wake {'full' if keep is None else keep:>4}  {what}  "
              f"T {row['thrust']:8.3f} N  Q {row['torque']:.5f} N m  load {os.getloadavg()[0]:.1f}", flush=True)
    write_outputs(out, header, rows, bemt)


if __name__ == "__main__":
    main()
