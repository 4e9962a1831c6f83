"""APC Thin Electric 10x5 vs UIUC wind-tunnel data (CCBlade.jl quick-start case).

Case (../shared/reference/bemt/README.md): R_tip = 0.127 m, R_hub = 0.1 R_tip, B = 2,
5400 rpm, rho = 1.225, NACA 4412 polar (CCBlade.jl data/naca4412.dat, radians) at every
station, Prandtl tip + hub loss, no Re/Mach correction. The geometry's last station
(r = R_tip) is dropped: CCBlade.jl gives it zero load, and the trapezoid rule with zero load
at the tip then integrates exactly the same.

RMS errors two ways: "at experimental J" (the model run at each measured J) and "tutorial
protocol" (the model on the tutorial's J = linspace(0.1, 0.6, 20), linearly interpolated to the
measured J). The reference model's figures (0.0031, 0.0023, 0.026) are quoted to two
significant digits and their protocol is not stated; the two protocols differ by ~1 % in eta.

Writes experiments/figures/apc10x5_validation.png and prints the RMS errors.
Run: /tmp/venv/bin/python experiments/validate_apc10x5.py
"""

from __future__ import annotations

import os
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import proprotor_jax as pj  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[1]
SHARED = pathlib.Path(os.environ.get("PROPROTOR_SHARED", REPO.parent / "shared"))
REFERENCE_RMS = {"CT": 0.0031, "CP": 0.0023, "eta": 0.026}  # the reference model's


def _read(path):
    lines = [ln for ln in pathlib.Path(path).read_text().splitlines()
             if ln.strip() and not ln.startswith("#")]
    head = lines[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    return {h.strip(): data[:, j] for j, h in enumerate(head)}


def apc_rotor(reference_dir):
    geo = _read(reference_dir / "bemt/apc10x5/geometry.csv")
    tip = 0.127
    keep = geo["r_over_R"] < 1.0
    polar = pj.Polar.from_file(reference_dir / "bemt/airfoils/naca4412_ccbladejl.dat",
                               angle_unit="rad")
    return pj.Rotor(geo["r_over_R"][keep] * tip, geo["c_over_R"][keep] * tip,
                    np.deg2rad(geo["beta_deg"][keep]), 0.1 * tip, tip, 2, polar=polar)


def apc_curves(reference_dir, j_values):
    """(CT, CP, eta, converged) of the model at advance ratios ``j_values``."""
    rotor = apc_rotor(reference_dir)
    omega = 5400.0 * np.pi / 30.0
    n, d = omega / (2 * np.pi), 2 * 0.127
    air = pj.Atmosphere(density=1.225)
    out = []
    for j in j_values:
        sol = pj.bemt.solve(rotor, float(j) * n * d, omega, air)
        out.append([float(sol.CT), float(sol.CP), float(sol.efficiency),
                    float(np.all(sol.converged))])
    out = np.asarray(out)
    return out[:, 0], out[:, 1], out[:, 2], out[:, 3].astype(bool)


def validate(reference_dir, figure_path):
    exp = _read(reference_dir / "bemt/apc10x5/experiment_uiuc.csv")
    ct, cp, eta, conv = apc_curves(reference_dir, exp["J"])
    rms = {"CT": float(np.sqrt(np.mean((ct - exp["CT"]) ** 2))),
           "CP": float(np.sqrt(np.mean((cp - exp["CP"]) ** 2))),
           "eta": float(np.sqrt(np.mean((eta - exp["eta"]) ** 2)))}
    j_curve = np.linspace(0.1, 0.6, 20)
    ct_c, cp_c, eta_c, conv_c = apc_curves(reference_dir, j_curve)
    rms_curve = {name: float(np.sqrt(np.mean((np.interp(exp["J"], j_curve, y) - exp[name]) ** 2)))
                 for name, y in (("CT", ct_c), ("CP", cp_c), ("eta", eta_c))}
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    axes[0].plot(j_curve, ct_c, "-", label="CT, pj.bemt")
    axes[0].plot(j_curve, cp_c, "-", label="CP, pj.bemt")
    axes[0].plot(exp["J"], exp["CT"], "o", label="CT, UIUC")
    axes[0].plot(exp["J"], exp["CP"], "s", label="CP, UIUC")
    axes[0].set_xlabel("J")
    axes[0].legend()
    axes[1].plot(j_curve, eta_c, "-", label="pj.bemt")
    axes[1].plot(exp["J"], exp["eta"], "o", label="UIUC")
    axes[1].set_xlabel("J")
    axes[1].set_ylabel("efficiency")
    axes[1].legend()
    fig.suptitle("APC 10x5 at 5400 rpm: RMS CT {CT:.4f}, CP {CP:.4f}, eta {eta:.3f}".format(**rms))
    fig.tight_layout()
    pathlib.Path(figure_path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(figure_path, dpi=120)
    plt.close(fig)
    return rms, rms_curve, bool(conv.all() and conv_c.all())


if __name__ == "__main__":
    rms, rms_curve, converged = validate(SHARED / "reference",
                                         REPO / "experiments/figures/apc10x5_validation.png")
    for label, values in (("at experimental J", rms), ("tutorial protocol", rms_curve)):
        print(f"APC 10x5 RMS errors vs UIUC ({label}): " + ", ".join(
            f"{k} {v:.5f} (reference model {REFERENCE_RMS[k]})" for k, v in values.items()))
    print("all stations converged:", converged)
