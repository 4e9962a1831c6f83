"""Figures of a sweep of optimizations (proprotor_jax.sweeps): the optimum along one swept
setting with the efficiency-noise Pareto front, the spread of the optima of a multi-start, and
the front of a multi-point study's objective weights.

They take the rows of the sweep's table (proprotor_jax.sweeps.report.task_row) of the tasks
that finished: ``efficiency``, ``oaspl`` [dB] (None where not reported), ``success``, the
swept setting's value, ``start`` and the scaled design ``x0`` .. ``x<N-1>``; a multi-point
study's rows hold ``objective`` and ``<point>.<output>`` instead of the single-point outputs.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def plot_sweep_front(rows, key: str, path, title: str = ""):
    """Efficiency at the optimum against the swept setting ``key`` (a red cross marks a task
    that missed its KKT tolerances) and, where every row reports an OASPL, efficiency against
    OASPL annotated with the setting: the Pareto front of a noise-limit sweep. Returns path."""
    with_noise = all(r.get("oaspl") is not None for r in rows)
    fig, axes = plt.subplots(1, 2 if with_noise else 1, figsize=(11 if with_noise else 6, 4.2),
                             constrained_layout=True, squeeze=False)
    rows = sorted(rows, key=lambda r: r[key])
    ax = axes[0, 0]
    ax.plot([r[key] for r in rows], [r["efficiency"] for r in rows], "o-")
    for r in rows:
        if not r["success"]:
            ax.plot(r[key], r["efficiency"], "rx", ms=10)
    ax.set(xlabel=key, ylabel="efficiency at the optimum", title=f"{title}: optimum vs {key}")
    ax.grid(alpha=0.3)
    if with_noise:
        ax = axes[0, 1]
        ax.plot([r["oaspl"] for r in rows], [r["efficiency"] for r in rows], "o-")
        for r in rows:
            ax.annotate(f"{r[key]:g}", (r["oaspl"], r["efficiency"]),
                        textcoords="offset points", xytext=(4, -10), fontsize=7)
        ax.set(xlabel="OASPL at the optimum [dB]", ylabel="efficiency",
               title=f"efficiency vs noise (Pareto front), labels: {key}")
        ax.grid(alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_multistart_spread(rows, path, title: str = "", merit: str = "efficiency"):
    """The optima of a multi-start: how far each optimum's ``merit`` ("efficiency", or
    "-objective" for a multi-point study's weighted objective) lies below the best one's,
    best first (symmetric-log axis, linear below 1e-12: round-off apart from distinct local
    optima; annotated with its start, "not converged" where it missed its tolerances), and
    every optimum's scaled design vector (grey) with the best one (black). Returns path."""
    def value(r):
        return -r["objective"] if merit == "-objective" else r[merit]

    fig, ax = plt.subplots(1, 2, figsize=(12, 4.2), constrained_layout=True)
    order = sorted(rows, key=lambda r: -value(r))
    best = order[0]
    deficit = [value(best) - value(r) for r in order]
    ax[0].plot(range(len(order)), deficit, "o")
    for i, r in enumerate(order):
        ax[0].annotate(f"start {r['start']}" + ("" if r["success"] else " (not converged)"),
                       (i, deficit[i]), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax[0].set_yscale("symlog", linthresh=1e-12)
    ax[0].set(xlabel="optimum, best first", ylabel=f"best {merit} - {merit}",
              title=f"{title}: {len(rows)} optima, best {merit} {value(best):.8f}")
    ax[0].grid(alpha=0.3)
    n = sum(1 for k in best if k.startswith("x") and k[1:].isdigit())
    for r in rows:
        ax[1].plot(range(n), [r[f"x{i}"] for i in range(n)], "-", color="0.6", lw=0.8)
    ax[1].plot(range(n), [best[f"x{i}"] for i in range(n)], "k-o", lw=1.5, label="best")
    what = ("0: rpm, 1-6: chord, 7-12: twist control points" if merit == "efficiency" and n == 13
            else "rpm and collective per point, then chord and twist control points")
    ax[1].set(xlabel=f"design variable ({what})",
              ylabel="scaled value at the optimum", ylim=(-0.05, 1.05), title="the optima")
    ax[1].legend()
    ax[1].grid(alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_multipoint_front(rows, terms, key: str, path, title: str = ""):
    """The front of a sweep of a multi-point study's objective weights ``key`` over two
    objective terms ``terms`` (((kind, point), (kind, point)), the config's order): the second
    term's quantity against the first's at each optimum, annotated with the first weight (a red
    cross marks a task that missed its KKT tolerances), and each term's quantity against that
    weight. Returns path."""
    def weight(r):  # the weights' cell as the table writes a tuple: numbers, space-separated
        return float(str(r[key]).split()[0])

    (kind0, point0), (kind1, point1) = terms
    rows = sorted(rows, key=weight)
    first = [r[f"{point0}.{kind0}"] for r in rows]
    second = [r[f"{point1}.{kind1}"] for r in rows]
    weights = [weight(r) for r in rows]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    ax[0].plot(second, first, "o-")
    for r, x, y in zip(rows, second, first):
        ax[0].annotate(f"{weight(r):g}", (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
        if not r["success"]:
            ax[0].plot(x, y, "rx", ms=10)
    ax[0].set(xlabel=f"{kind1} at {point1}", ylabel=f"{kind0} at {point0}",
              title=f"{title}: the front (labels: weight of {kind0} at {point0})")
    ax[1].plot(weights, first, "o-", label=f"{kind0} at {point0}")
    ax[1].plot(weights, second, "s-", label=f"{kind1} at {point1}")
    ax[1].set(xlabel=f"weight of {kind0} at {point0}", ylabel="value at the optimum", title="along the weights")
    ax[1].legend()
    for a in ax:
        a.grid(alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
