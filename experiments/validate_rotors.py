"""Validation of the BEMT and the vortex lattice against measured rotors (../shared/reference/uvlm).

DJI 9443 in hover (Zawodny & Boyd 2016): C_T = T / (rho n^2 D^4) at 4800, 5400 and 6000 rpm
(measured 0.072 +- 0.0018 at 5400 rpm), the lattice's convergence in wake revolutions and
chordwise panels, its blade loading beside the URANS loading in the reference folder, and the
first two blade-passing tones from the lattice's loads (compact F1A) against the measured
directivity (Zawodny fig. 14, right panels). Beaver propeller at J = 0.9, V = 40 m/s
(Sinnige et al. 2019): C_T at zero incidence and C_T against incidence, 0 to 20 deg.

Geometry and polars from the reference's FLOWUnsteady rotor tables
(proprotor_jax.io.rotor_tables: chord and twist tables, polars blended between sections,
camber lines from the section contours for the lattice). Sweep and height tables are not
modelled (the lattice's quarter-chord line is radial).

    python experiments/validate_rotors.py [--quick] [--out experiments/results/validation]

Writes <out>/dji9443/ and <out>/beaver/ (results.json, table.md, figures). --quick: fewer
points and coarser lattices (a smoke run, minutes).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import proprotor_jax as pj  # noqa: E402
from proprotor_jax.acoustics import harmonic_spl, unsteady_rotor_noise  # noqa: E402
from proprotor_jax.io.rotor_tables import read_rotor_tables  # noqa: E402

REF = pathlib.Path(__file__).resolve().parents[2] / "shared" / "reference" / "uvlm"
GEOMETRY = REF / "flowunsteady_rotor_geometry"
ZAWODNY = REF / "zawodny2016_dji9443"
DJI_AIR = pj.Atmosphere(1.0718, 340.29, 1.855e-5)  # the reference README's air
BEAVER_AIR = pj.Atmosphere(1.225, 340.29, 1.81e-5)
MIC_RADIUS = 1.905  # m, microphone arc centred on the hub


def thrust_coefficient(thrust, rpm, diameter, air):
    n = rpm / 60.0
    return thrust / (float(air.density) * n**2 * diameter**4)


def lattice_run(rotor, camber, rpm, air, v_inf=0.0, incidence=0.0, **numerics):
    """The lattice at ``rpm``; ``numerics``: fields of :class:`pj.uvlm.LatticeNumerics`."""
    omega = rpm * 2 * np.pi / 60
    return pj.uvlm.simulate(rotor=rotor, v_inf=v_inf, omega=omega, air=air, camber=jnp.asarray(camber),
                            incidence=incidence, numerics=pj.uvlm.LatticeNumerics(**numerics))


def last_revolutions_mean(values, steps_per_revolution, revolutions=2):
    return float(np.mean(np.asarray(values)[-revolutions * steps_per_revolution:]))


def mic_positions(angles_deg):
    """Microphones on the arc, angle from the plane of rotation, negative downstream (+x)."""
    a = np.deg2rad(np.asarray(angles_deg, dtype=float))
    return np.stack([-MIC_RADIUS * np.sin(a), MIC_RADIUS * np.cos(a), 0.0 * a], -1)


def read_pairs(path):
    rows = [ln.split(",") for ln in pathlib.Path(path).read_text().splitlines() if ln.strip()]
    return np.array([[float(r[0]), float(r[1])] for r in rows])


def dji(out: pathlib.Path, quick: bool):
    tab = read_rotor_tables(GEOMETRY / "DJI9443.csv")
    rotor, camber = tab.rotor(20)
    diameter = 2 * tab.tip_radius
    spr = 18
    settings = dict(steps_per_revolution=spr, num_chord=4 if quick else 8)
    nrev = 6 if quick else 12
    res = {"ct_measured_5400": 0.072, "ct_measured_uncertainty": 0.0018, "bemt": {}, "lattice": {}}
    for rpm in (4800.0, 5400.0, 6000.0):
        sol = pj.bemt.solve(rotor, v_inf=0.0, omega=rpm * 2 * np.pi / 60, air=DJI_AIR)
        res["bemt"][int(rpm)] = thrust_coefficient(float(sol.thrust), rpm, diameter, DJI_AIR)
        t0 = time.time()
        sim = lattice_run(rotor, camber, rpm, DJI_AIR, num_revolutions=nrev, **settings)
        ct = thrust_coefficient(last_revolutions_mean(sim.thrust, spr), rpm, diameter, DJI_AIR)
        res["lattice"][int(rpm)] = ct
        print(f"DJI {rpm:.0f} rpm: BEMT C_T {res['bemt'][int(rpm)]:.4f}, lattice C_T {ct:.4f} "
              f"({time.time() - t0:.0f} s)", flush=True)
        if rpm == 5400.0:
            sim5400 = sim
    # convergence of the lattice at 5400 rpm: revolutions and chordwise panels
    conv = {}
    per_rev = np.asarray(sim5400.thrust).reshape(nrev, spr).mean(axis=1)
    conv["per_revolution"] = [thrust_coefficient(t, 5400.0, diameter, DJI_AIR) for t in per_rev]
    for nc in ((4, 8) if quick else (4, 8, 16)):
        sim = lattice_run(rotor, camber, 5400.0, DJI_AIR, num_revolutions=6, steps_per_revolution=spr,
                          num_chord=nc)
        conv[f"chordwise_{nc}"] = thrust_coefficient(last_revolutions_mean(sim.thrust, spr), 5400.0, diameter, DJI_AIR)
        print(f"DJI 5400 rpm, {nc} chordwise panels, 6 revolutions: C_T {conv[f'chordwise_{nc}']:.4f}", flush=True)
    res["convergence_5400"] = conv
    # blade loading beside the URANS loading (per blade, per unit span)
    np_mean = np.asarray(sim5400.Np[-spr:]).mean(axis=(0, 1))
    res["loading"] = dict(r_over_R=(np.asarray(rotor.radii) / tab.tip_radius).tolist(), Np=np_mean.tolist())
    urans = read_pairs(ZAWODNY / "dji9443-Austins-RANS_loading.csv")
    tones = dji_tones(rotor, sim5400, spr)
    res["tones"] = tones
    write_dji(out / "dji9443", res, urans, tones)
    return res


def dji_tones(rotor, sim, spr):
    """BPF1 and BPF2 levels [dB] from the lattice's last-revolution loads at the fig. 14
    microphone angles, beside the measured ones."""
    out = {}
    for harmonic, name in ((1, "topright"), (2, "bottomright")):
        measured = read_pairs(ZAWODNY / f"zawodny_fig14_{name}_exp00.csv")
        angles = measured[:, 1]
        obs = mic_positions(angles)
        levels = []
        for x in obs:
            hist = unsteady_rotor_noise(rotor, sim.Np[-spr:], sim.Tp[-spr:], float(sim.omega), 0.0, jnp.asarray(x),
                                        observer_moves_with_rotor=False, air=DJI_AIR)
            levels.append(float(harmonic_spl(hist, rotor.num_blades, 1.0, num_harmonics=2)[harmonic - 1]))
        out[f"BPF{harmonic}"] = dict(angle_deg=angles.tolist(), measured_db=measured[:, 0].tolist(),
                                     predicted_db=levels)
        for a, m, p in zip(angles, measured[:, 0], levels):
            print(f"DJI BPF{harmonic} at {a:+6.1f} deg: measured {m:.1f} dB, lattice + F1A {p:.1f} dB "
                  f"({p - m:+.1f})", flush=True)
    return out


def write_dji(folder: pathlib.Path, res, urans, tones):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "results.json").write_text(json.dumps(res, indent=1))
    lines = ["# DJI 9443 in hover: thrust coefficient", "",
             "Measured (Zawodny & Boyd 2016): C_T = 0.072 +- 0.0018 at 5400 rpm.", "",
             "| rpm | BEMT C_T | lattice C_T | BEMT vs measured | lattice vs measured |", "|---|---|---|---|---|"]
    for rpm in (4800, 5400, 6000):
        b, lat = res["bemt"][rpm], res["lattice"][rpm]
        lines.append(f"| {rpm} | {b:.4f} | {lat:.4f} | {b / 0.072 - 1:+.1%} | {lat / 0.072 - 1:+.1%} |")
    conv = res["convergence_5400"]
    lines += ["", "Lattice convergence at 5400 rpm (6 revolutions): "
              + ", ".join(f"{k.split('_')[1]} chordwise panels C_T {v:.4f}" for k, v in conv.items()
                          if k.startswith("chordwise")),
              "; per revolution: " + ", ".join(f"{v:.4f}" for v in conv["per_revolution"]), "",
              "| tone | angle [deg] | measured [dB] | lattice + F1A [dB] | difference [dB] |", "|---|---|---|---|---|"]
    for name, t in tones.items():
        for a, m, p in zip(t["angle_deg"], t["measured_db"], t["predicted_db"]):
            lines.append(f"| {name} | {a:+.1f} | {m:.1f} | {p:.1f} | {p - m:+.1f} |")
    (folder / "table.md").write_text("\n".join(lines) + "\n")
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    ax = axes[0]
    ax.plot(res["loading"]["r_over_R"], res["loading"]["Np"], "o-", label="lattice (last revolution)")
    ax.plot(urans[:, 0], urans[:, 1], "k--", label="URANS (reference folder)")
    ax.set(xlabel="r / R", ylabel="thrust per unit span per blade [N/m]", title="DJI 9443, 5400 rpm")
    ax.legend()
    ax = axes[1]
    rpms = [4800, 5400, 6000]
    ax.plot(rpms, [res["bemt"][r] for r in rpms], "s-", label="BEMT")
    ax.plot(rpms, [res["lattice"][r] for r in rpms], "o-", label="lattice")
    ax.errorbar([5400], [0.072], yerr=[0.0018], fmt="k*", ms=10, label="measured")
    ax.set(xlabel="rpm", ylabel="C_T", title="thrust coefficient")
    ax.legend()
    ax = axes[2]
    for name, t in tones.items():
        line, = ax.plot(t["angle_deg"], t["measured_db"], "o", label=f"{name} measured")
        ax.plot(t["angle_deg"], t["predicted_db"], "-", color=line.get_color(), label=f"{name} lattice + F1A")
    ax.set(xlabel="microphone angle from the rotor plane [deg]", ylabel="SPL [dB]", title="tones, 5400 rpm")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(folder / "dji9443.png", dpi=120)
    plt.close(fig)


def beaver(out: pathlib.Path, quick: bool):
    tab = read_rotor_tables(GEOMETRY / "beaver.csv")
    rotor, camber = tab.rotor(20)
    v, j = 40.0, 0.9
    diameter = 2 * tab.tip_radius
    rpm = 60.0 * v / (j * diameter)
    measured = np.array([[float(a), float(b)] for a, b in
                         (ln.split(",") for ln in (REF / "beaver_sinnige2019_CT_vs_AOA_J0p9.csv").read_text().splitlines()[1:]
                          if ln.strip())])
    sol = pj.bemt.solve(rotor, v_inf=v, omega=rpm * 2 * np.pi / 60, air=BEAVER_AIR)
    res = dict(rpm=rpm, bemt_ct_0=thrust_coefficient(float(sol.thrust), rpm, diameter, BEAVER_AIR), curve=[])
    spr = 24
    picks = measured[::4] if quick else measured[::2]
    for aoa, ct_meas in picks:
        sim = lattice_run(rotor, camber, rpm, BEAVER_AIR, v_inf=v, incidence=np.deg2rad(aoa), num_revolutions=3,
                          steps_per_revolution=spr, num_chord=4 if quick else 6)
        ct = thrust_coefficient(last_revolutions_mean(sim.thrust, spr, 1), rpm, diameter, BEAVER_AIR)
        res["curve"].append(dict(incidence_deg=float(aoa), measured=float(ct_meas), lattice=ct))
        print(f"Beaver J = 0.9, incidence {aoa:5.2f} deg: measured C_T {ct_meas:.4f}, lattice {ct:.4f} "
              f"({ct / ct_meas - 1:+.1%})", flush=True)
    folder = out / "beaver"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "results.json").write_text(json.dumps(res, indent=1))
    c0 = res["curve"][0]
    lines = ["# Beaver propeller, J = 0.9, V = 40 m/s: thrust coefficient against incidence", "",
             f"BEMT at zero incidence: C_T {res['bemt_ct_0']:.4f} (measured {c0['measured']:.4f}, "
             f"{res['bemt_ct_0'] / c0['measured'] - 1:+.1%}).", "",
             "| incidence [deg] | measured C_T | lattice C_T | difference | C_T / C_T(0) measured | lattice |",
             "|---|---|---|---|---|---|"]
    for c in res["curve"]:
        lines.append(f"| {c['incidence_deg']:.2f} | {c['measured']:.4f} | {c['lattice']:.4f} | "
                     f"{c['lattice'] / c['measured'] - 1:+.1%} | {c['measured'] / c0['measured']:.3f} | "
                     f"{c['lattice'] / c0['lattice']:.3f} |")
    (folder / "table.md").write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(measured[:, 0], measured[:, 1], "ko", label="measured (Sinnige et al. 2019)")
    ax.plot([c["incidence_deg"] for c in res["curve"]], [c["lattice"] for c in res["curve"]], "s-", label="lattice")
    ax.plot([0.0], [res["bemt_ct_0"]], "r^", label="BEMT (axial)")
    ax.set(xlabel="incidence [deg]", ylabel="C_T", title="Beaver, J = 0.9")
    ax.legend()
    fig.tight_layout()
    fig.savefig(folder / "beaver.png", dpi=120)
    plt.close(fig)
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(pathlib.Path(__file__).resolve().parent / "results" / "validation"))
    ap.add_argument("--only", choices=("dji", "beaver"), default=None)
    args = ap.parse_args()
    out = pathlib.Path(args.out)
    if args.only in (None, "dji"):
        dji(out, args.quick)
    if args.only in (None, "beaver"):
        beaver(out, args.quick)


if __name__ == "__main__":
    main()
