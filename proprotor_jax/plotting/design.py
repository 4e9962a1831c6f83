"""Figures of a design optimization in the style of the reference study's Figs. 3-8:
chord and twist before/after (splines and control points), loading, local cl, cd and angle
of attack, and the convergence history of rpm, thrust minus target, efficiency (plus OASPL
and curvature KS where constrained).
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

INCH = 0.0254


def chord_unit(tip_radius: float) -> tuple[float, str]:
    """(metres per unit, label) of the chord axis: inches for the reference study's rotor
    (its tip radius, 12 in; the study's figures are in inches), millimetres for any other."""
    from ..geometry import TIP_RADIUS

    return (INCH, "in") if abs(tip_radius - TIP_RADIUS) <= 1e-12 * TIP_RADIUS else (1e-3, "mm")


def plot_design_comparison(prob, x_initial, x_final, path, title="", labels=("initial", "optimized")):
    """The study's Figs. 3-7 for one case, initial (dashed) against optimized (solid):

    chord [in for the study's rotor, mm for others] and twist [deg] vs r/R_tip (splines and control points); normal and
    circumferential loading per blade [N/m]; local cl and cd; local angle of attack [deg]
    (BEMT: the converged inflow; UVLM: last-revolution means, alpha = cl_inc / (2 pi) plus the
    camber line's zero-lift angle); and a
    panel with rpm, efficiency, thrust, torque and OASPL of both designs. ``labels`` names the
    two designs in legends and the table (a warm-started run compares its reference design).
    """
    di, df = prob.details(x_initial), prob.details(x_final)
    ei, ef = prob.evaluate(x_initial), prob.evaluate(x_final)
    des_i, des_f = prob.design_from_x(x_initial), prob.design_from_x(x_final)
    fig, ax = plt.subplots(4, 2, figsize=(10, 12.5), constrained_layout=True)
    r_fine = np.linspace(float(des_i.cp_radii[0]), float(des_i.cp_radii[-1]), 200)
    from ..spline import pchip

    tip_radius = prob.settings.rotor.tip_radius
    unit, unit_name = chord_unit(tip_radius)
    for des, d, style, label in ((des_i, di, "--", labels[0]), (des_f, df, "-", labels[1])):
        cp_r = np.asarray(des.cp_radii) / tip_radius
        ax[0, 0].plot(r_fine / tip_radius, np.asarray(pchip(des.cp_radii, des.chord_cp, r_fine)) / unit, style,
                      label=f"{label} ({float(des.rpm):.0f} rpm)")
        ax[0, 0].plot(cp_r, np.asarray(des.chord_cp) / unit, "o", color=ax[0, 0].lines[-1].get_color())
        ax[0, 1].plot(r_fine / tip_radius, np.rad2deg(np.asarray(pchip(des.cp_radii, des.twist_cp, r_fine))), style,
                      label=label)
        ax[0, 1].plot(cp_r, np.rad2deg(np.asarray(des.twist_cp)), "o", color=ax[0, 1].lines[-1].get_color())
        rr = d["radii"] / tip_radius
        ax[1, 0].plot(rr, d["Np"], style, label=label)
        ax[1, 1].plot(rr, d["Tp"], style, label=label)
        for a, key in ((ax[2, 0], "cl"), (ax[2, 1], "cd")):
            if key in d:
                a.plot(rr, d[key], style, label=label)
        if "alpha" in d:
            ax[3, 0].plot(rr, np.rad2deg(d["alpha"]), style, label=label)
    lo, hi = prob.settings.chord_bounds
    for b in (lo, hi):
        ax[0, 0].axhline(b / unit, color="0.7", lw=0.8, ls=":")
    ax[0, 0].set(xlabel="r / R_tip", ylabel=f"chord [{unit_name}]", title="chord")
    ax[0, 1].set(xlabel="r / R_tip", ylabel="twist [deg]", title="twist")
    ax[1, 0].set(xlabel="r / R_tip", ylabel="Np [N/m]", title="normal loading (per blade)")
    ax[1, 1].set(xlabel="r / R_tip", ylabel="Tp [N/m]", title="circumferential loading (per blade)")
    ax[2, 0].set(xlabel="r / R_tip", ylabel="cl", title="local lift coefficient")
    ax[2, 1].set(xlabel="r / R_tip", ylabel="cd", title="local drag coefficient (polar)")
    ax[3, 0].set(xlabel="r / R_tip", ylabel="alpha [deg]", title="local angle of attack")
    for a in ax.flat[:7]:
        a.grid(alpha=0.3)
        if a.lines:
            a.legend(fontsize=8)

    def fmt(v, spec):
        return "-" if v is None else format(v, spec)

    rows = [("rpm", "rpm", ".0f"), ("efficiency", "efficiency", ".4f"), ("thrust [N]", "thrust", ".3f"),
            ("torque [N m]", "torque", ".4f"), ("OASPL [dB]", "oaspl", ".2f")]
    summary = ax[3, 1]
    summary.axis("off")
    table = summary.table(cellText=[[name, fmt(ei[key], spec), fmt(ef[key], spec)] for name, key, spec in rows],
                          colLabels=["", *labels], loc="center", cellLoc="center")
    table.scale(1.0, 1.6)
    summary.set_title(f"{prob.settings.name}: {prob.settings.model.upper()}, "
                      f"constraints {', '.join(fold_station_names(prob.constraint_names))}", fontsize=9)
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def group_station_names(names):
    """[(name, None) or (curve, [station indices as str])] in first-seen order: per-station
    constraint rows ("chord_concavity[3]") grouped under their curve, other names as they are."""
    out, stations = [], {}
    for n in names:
        if n.endswith("]") and "[" in n:
            base, i = n[:-1].split("[")
            if base not in stations:
                stations[base] = []
                out.append((base, stations[base]))
            stations[base].append(i)
        else:
            out.append((n, None))
    return out


def fold_station_names(names):
    """Constraint names with per-station rows folded per curve: ("thrust",
    "chord_concavity[1]", ..., "chord_concavity[18]") -> ["thrust", "chord_concavity[1..18]"]."""
    return [n if idx is None else f"{n}[{idx[0]}..{idx[-1]}]" for n, idx in group_station_names(names)]


def plot_convergence(history, thrust_target, path, title="", constraint_names=(), final_x=None):
    """rpm, thrust - target, efficiency (and OASPL, KKT stationarity) per iteration.

    ``final_x``: the result's design vector; the record holding it is marked (a run may keep
    an earlier KKT point than its last record). The linear panels are scaled to the bulk of
    the history, so that one wild line-search step of a restart does not flatten the rest;
    points outside are counted in the panel.
    """
    if not history:
        return
    it = [h["iteration"] for h in history]
    final_it = None
    if final_x is not None:
        final_it = next((h["iteration"] for h in history
                         if np.allclose(h["x"], final_x, rtol=0, atol=1e-12)), None)
    panels = [("rpm", [h["rpm"] for h in history], "rpm"),
              ("thrust - target [N]", [h["thrust"] - thrust_target for h in history], "thrust"),
              ("efficiency", [h["efficiency"] for h in history], "eta")]
    if "oaspl" in constraint_names:
        panels.append(("OASPL [dB]", [h["oaspl"] for h in history], "oaspl"))
    for name in ("chord_concavity", "twist_concavity"):
        if name in constraint_names:
            panels.append((f"{name} (KS, <= 0)", [h["constraints"][name] for h in history], name))
        rows = [n for n in constraint_names if n.startswith(name + "[")]
        if rows:  # per-station constraints: their maximum (the worst station) per iteration
            panels.append((f"{name}\n(worst station, <= 0)",
                           [max(h["constraints"][n] for n in rows) for h in history], name))
    panels.append(("KKT stationarity", [max(h["stationarity"], 1e-16) for h in history], "kkt"))
    fig, ax = plt.subplots(len(panels), 1, figsize=(7, 2.0 * len(panels)), sharex=True, constrained_layout=True)
    for a, (label, values, key) in zip(ax, panels):
        a.plot(it, values, ".-")
        a.set_ylabel(label)
        a.grid(alpha=0.3)
        if final_it is not None:
            a.axvline(final_it, color="C3", ls="--", lw=1, label=f"result (iteration {final_it})")
        if key == "kkt":
            a.set_yscale("log")
        elif len(values) >= 8:
            lo, hi = np.percentile(values, [5, 95])
            pad = max(0.5 * (hi - lo), 1e-12 * max(abs(hi), 1.0))
            outside = sum(v < lo - pad or v > hi + pad for v in values)
            if outside:
                a.set_ylim(lo - pad, hi + pad)
                a.text(0.99, 0.04, f"{outside} point(s) off scale", transform=a.transAxes, ha="right",
                       fontsize=8, color="0.4")
    if final_it is not None:
        ax[0].legend(loc="best", fontsize=8)
    ax[-1].set_xlabel("iteration")
    if title:
        ax[0].set_title(title)
    fig.savefig(path, dpi=130)
    plt.close(fig)
