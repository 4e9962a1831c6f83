"""Validation of the whole noise chain against the DJI 9443 in hover (Zawodny, Boyd & Burley 2016).

Chain: geometry and section polars from the reference's FLOWUnsteady tables -> aerodynamic
loads (BEMT, or the free-wake vortex lattice with camber lines) -> tonal noise (compact F1A:
steady loads for the BEMT, the lattice's last-revolution loads) and broadband noise (BPM,
every blade section a moving source with the model's W and alpha*) -> 1/3-octave bands,
OASPL and dBA (bands 19.7 Hz - 20.2 kHz) at the microphones, compared with the measurements in
../shared/reference/uvlm/zawodny2016_dji9443 (README there):

* the 1/3-octave spectrum at 5400 rpm, -45 deg (fig. 9), per band;
* OASPL and A-weighted OASPL directivity at 4800 / 5400 / 6000 rpm (fig. 12 left / right);
* BPF1 and BPF2 directivity at 5400 rpm (fig. 14 right panels);
* the narrowband spectra at 4800 / 5400 / 6000 rpm (assumed at -45 deg, as FLOWUnsteady's
  example plots them): tone peaks and the broadband floor, the latter converted to 1/3-octave
  band levels with the narrowband bin width that the 5400-rpm narrowband and 1/3-octave data
  imply together (the paper's bin width is not in the reference).

Microphones on an arc of radius 1.905 m about the hub, angle a from the rotor plane (negative
downstream): rotor frame (-1.905 sin a, 1.905 cos a, 0) (the axis is x, downstream +x); fixed
in the air (hover). Nominal angles -45, -22.5, 0, 22.5, 45 deg (the digitized ones lie within
0.4 deg of these). Air: the README's rho 1.0718, mu 1.855e-5; c0 = 340.29 m/s.

Primary broadband model, fixed before the comparison: untripped boundary layer (Re_c 2e4-5e4
over the outer blade, no trip on the blades), rounded tip, alpha* the model's effective angle
of attack from the chord line, trailing-edge thickness from the section contours (< 0.06 % of
the chord: no bluntness noise). Sensitivity variants at 5400 rpm, -45 deg: tripped; flat tip;
no tip term; alpha* from the zero-lift line (alpha - alpha_0 of each station's polar); and
FLOWUnsteady's BPM input (alpha* = the geometric pitch, W = Omega r, no induction).

    python experiments/validate_dji9443_noise.py [--quick] [--models bemt,lattice] [--out DIR]

Writes DIR (default experiments/results/validation/dji9443_noise): table.md, results.json,
spectrum_5400.png, directivity.png, tones.png, narrowband.png. --quick: 6 lattice revolutions
instead of 12 (a smoke run). Lattice: 12 revolutions x 18 steps, 4 chordwise panels (as
experiments/validate_rotors.py); about 1.5 min per rpm on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import proprotor_jax as pj
from proprotor_jax import acoustics as ac
from proprotor_jax.io.rotor_tables import read_rotor_tables

REF = pathlib.Path(__file__).resolve().parents[2] / "shared" / "reference" / "uvlm"
GEOMETRY = REF / "flowunsteady_rotor_geometry"
DATA = REF / "zawodny2016_dji9443"
AIR = pj.Atmosphere(1.0718, 340.29, 1.855e-5)
MIC_RADIUS = 1.905  # m
ANGLES = (-45.0, -22.5, 0.0, 22.5, 45.0)  # deg from the rotor plane, negative downstream
RPMS = (4800, 5400, 6000)
BANDS = tuple(ac.third_octave_centres(20.0, 25000.0))  # 19.7 Hz .. 25.4 kHz
OVERALL = np.asarray(BANDS) < 21000.0  # OASPL / dBA over 19.7 Hz .. 20.2 kHz
PRIMARY = {"tripped": False, "tip": "round", "alpha": "model"}
VARIANTS = {
    "primary (untripped, round tip, model alpha*)": PRIMARY,
    "tripped": dict(PRIMARY, tripped=True),
    "flat tip": dict(PRIMARY, tip="flat"),
    "no tip term": dict(PRIMARY, tip=None),
    "alpha* from the zero-lift line": dict(PRIMARY, alpha="zero_lift"),
    "FLOWUnsteady's input (alpha* = pitch, W = Omega r)": dict(PRIMARY, alpha="pitch"),
}
GOALS = {"oaspl_db": 2.0, "dba": 2.0, "bpf_db": 3.0, "band_1_10khz_db": 5.0}


def read_pairs(name):
    rows = [ln.split(",") for ln in (DATA / name).read_text().splitlines() if ln.strip()]
    return np.array([[float(a), float(b)] for a, b in rows])


def mic_positions(angles_deg):
    a = np.deg2rad(np.asarray(angles_deg, dtype=float))
    return np.stack([-MIC_RADIUS * np.sin(a), MIC_RADIUS * np.cos(a), 0.0 * a], -1)


def db(ms):
    return 10.0 * np.log10(np.maximum(np.asarray(ms), 1e-30) / ac.P_REF**2)


def overall(ms, weighted):
    ms = np.asarray(ms)[..., OVERALL]
    if weighted:
        ms = ms * 10.0 ** (np.asarray(ac.a_weighting(np.asarray(BANDS)[OVERALL])) / 10.0)
    return db(ms.sum(axis=-1))


# --- aerodynamics and sections ------------------------------------------------------------------


def zero_lift_angles(rotor):
    """(n,) zero-lift angle [rad] of each station's polar (cl = 0 crossing, -12..6 deg)."""
    a = np.deg2rad(np.linspace(-12.0, 6.0, 721))
    out = []
    for polar in rotor.polar:
        cl = np.asarray(polar(jnp.asarray(a))[0])
        k = np.flatnonzero(np.diff(np.sign(cl)) > 0)[0]
        out.append(a[k] - cl[k] * (a[k + 1] - a[k]) / (cl[k + 1] - cl[k]))
    return np.asarray(out)


def run_aero(rotor, camber, rpm, model, revolutions):
    omega = rpm * 2 * np.pi / 60
    if model == "bemt":
        return pj.bemt.solve(rotor, v_inf=0.0, omega=omega, air=AIR)
    return pj.uvlm.simulate(
        rotor=rotor,
        v_inf=0.0,
        omega=omega,
        air=AIR,
        camber=jnp.asarray(camber),
        numerics=pj.uvlm.LatticeNumerics(num_revolutions=revolutions, steps_per_revolution=18, num_chord=4),
    )


def model_sections(rotor, aero, model):
    return ac.bemt_sections(rotor, aero) if model == "bemt" else ac.lattice_sections(rotor, aero)


def variant_sections(rotor, base, omega, alpha0, variant):
    if variant["alpha"] == "model":
        return base
    if variant["alpha"] == "zero_lift":
        return ac.BladeSections(
            base.radii, base.chord, base.span, base.speed, base.alpha - alpha0, base.inflow_angle
        )
    # FLOWUnsteady's run_noise_bpm: BPM.jl with alpha = the blade pitch and W from Omega r
    return ac.BladeSections(
        base.radii, base.chord, base.span, omega * rotor.radii, rotor.twist, 0.0 * rotor.twist
    )


def lattice_speed_check(rotor, sim):
    """Relative speed of lattice_sections against 2 Gamma / (cl_inc c) (the lattice's own)."""
    s = sim.steps_per_revolution
    r, c = np.asarray(rotor.radii), np.asarray(rotor.chord)
    beta = np.sqrt(
        1.0 - (float(sim.omega) * r / float(AIR.speed_of_sound)) ** 2
    )  # cl = cl_inc / beta
    w_gamma = np.mean(
        2 * np.asarray(sim.rotor_gamma[-s:]) / (np.asarray(sim.rotor_cl[-s:]) * beta * c),
        axis=(0, 1),
    )
    ratio = np.asarray(ac.lattice_sections(rotor, sim).speed) / w_gamma - 1.0
    outer = r / float(rotor.tip_radius) > 0.3
    return {
        "max_rel_diff_outboard_0p3R": float(np.max(np.abs(ratio[outer]))),
        "max_rel_diff_inboard": float(np.max(np.abs(ratio[~outer]))),
    }


# --- noise ---------------------------------------------------------------------------------


def tonal(rotor, aero, model, omega, mics):
    if model == "bemt":
        return ac.steady_rotor_noise(rotor, aero.Np, aero.Tp, omega, 0.0, mics, False, AIR)
    s = aero.steps_per_revolution
    return ac.unsteady_rotor_noise(rotor, aero.Np[-s:], aero.Tp[-s:], omega, 0.0, mics, False, AIR)


def broadband(sections, omega, num_blades, mics, variant, te_thickness):
    opts = ac.RotorBroadbandOptions(
        num_azimuths=32,
        tripped=variant["tripped"],
        tip=None if variant["tip"] is None else ac.TipVortex(variant["tip"]),
        te_thickness=te_thickness,
        frequencies=BANDS,
    )
    return ac.rotor_broadband_noise(sections, omega, 0.0, num_blades, mics, False, AIR, opts)


def chain(rotor, aero, model, rpm, alpha0, te_thickness, variant, mics):
    """Band mean squares [Pa^2] per component, (M, nb), and the BPF1/BPF2 levels [dB] (M, 2)."""
    omega = rpm * 2 * np.pi / 60
    hist = tonal(rotor, aero, model, omega, mics)
    sections = variant_sections(rotor, model_sections(rotor, aero, model), omega, alpha0, variant)
    bb = broadband(sections, omega, rotor.num_blades, mics, variant, te_thickness)
    total = ac.combine_tonal_broadband(hist, bb)
    out = {"tonal": np.asarray(total.tonal), "broadband": np.asarray(bb.total)}
    out.update({m: np.asarray(getattr(bb, m)) for m in ac.rotor_broadband.MECHANISMS})
    out["total"] = out["tonal"] + out["broadband"]
    bpf = np.asarray(ac.harmonic_spl(hist, rotor.num_blades, 1.0, num_harmonics=2))
    return out, bpf


def contour_te_thickness(tab):
    """Largest trailing-edge gap [m] of the section contours times the local chord."""
    gaps = []
    for frac, contour, _ in tab.sections:
        lines = pathlib.Path(contour).read_text().splitlines()[1:]  # header x/c, y/c
        xy = np.array([[float(v) for v in ln.split(",")] for ln in lines if ln.strip()])
        chord = np.interp(frac, *tab.chord) * tab.tip_radius
        gaps.append(abs(xy[0, 1] - xy[-1, 1]) * chord)
    return float(max(gaps))


# --- measurements ---------------------------------------------------------------------------


def measured():
    m = {"fig9": read_pairs("zawodny_dji9443-fig9-OTO-5400.csv"), "narrowband": {}}
    for rpm in RPMS:
        m[f"oaspl_{rpm}"] = read_pairs(f"zawodny_fig12_left_{rpm}_00.csv")[:, 0]
        m[f"dba_{rpm}"] = read_pairs(f"zawodny_fig12_right_{rpm}_00.csv")[:, 0]
        nb = read_pairs(f"zawodny_dji9443_spl_{rpm}_01.csv")
        m["narrowband"][rpm] = nb[np.argsort(nb[:, 0])]
    m["bpf1"] = read_pairs("zawodny_fig14_topright_exp00.csv")[:, 0]
    m["bpf2"] = read_pairs("zawodny_fig14_bottomright_exp00.csv")[:, 0]
    return m


def band_index(f):
    return int(np.argmin(np.abs(np.log(np.asarray(BANDS) / f))))


def narrowband_bin_width(meas):
    """Bin width [Hz] implied by the 5400-rpm narrowband floor and the 1/3-octave levels of
    fig. 9 in the broadband-dominated bands 2.5-20 kHz (median over the bands)."""
    nb, widths = meas["narrowband"][5400], []
    for f, level in meas["fig9"]:
        if 2400.0 < f < 21000.0:
            inside = (nb[:, 0] > f * 2 ** (-1 / 6)) & (nb[:, 0] < f * 2 ** (1 / 6))
            widths.append(
                f * (2 ** (1 / 6) - 2 ** (-1 / 6)) * 10 ** ((np.median(nb[inside, 1]) - level) / 10)
            )
    return float(np.median(widths))


def narrowband_compare(meas, rpm, bpf_pred, bands_pred, width):
    """Tone peaks and the 1-10 kHz broadband floor of a narrowband spectrum vs predictions
    (``bpf_pred`` (2,) [dB]; ``bands_pred`` (nb,) predicted broadband band mean squares [Pa^2]:
    the tonal harmonics are left out, as the median leaves out the measured tones)."""
    nb = meas["narrowband"][rpm]
    bpf = 2 * rpm / 60
    tones = []
    for k in (1, 2):
        near = np.abs(nb[:, 0] / (k * bpf) - 1) < 0.1
        tones.append(float(nb[near, 1].max()))
    floor = []
    for f in BANDS:
        if 900.0 < f < 10100.0:
            inside = (nb[:, 0] > f * 2 ** (-1 / 6)) & (nb[:, 0] < f * 2 ** (1 / 6))
            bw = f * (2 ** (1 / 6) - 2 ** (-1 / 6))
            level = float(np.median(nb[inside, 1]) + 10 * np.log10(bw / width))
            floor.append((float(f), level, float(db(bands_pred[band_index(f)]))))
    return {
        "bpf_peaks_measured": tones,
        "bpf_predicted": [float(v) for v in bpf_pred],
        "broadband_bands": floor,
    }


# --- main ----------------------------------------------------------------------------------


def run(models, revolutions):
    tab = read_rotor_tables(GEOMETRY / "DJI9443.csv")
    rotor, camber = tab.rotor(20)
    te = contour_te_thickness(tab)
    alpha0 = zero_lift_angles(rotor)
    mics = mic_positions(ANGLES)
    meas = measured()
    width = narrowband_bin_width(meas)
    f9, l9 = meas["fig9"].T
    inside, a9 = f9 < 21000.0, np.asarray(ac.a_weighting(f9))
    fig9_sum = [
        10 * np.log10(np.sum(10 ** (l9[inside] / 10))),
        10 * np.log10(np.sum(10 ** ((l9 + a9)[inside] / 10))),
        10 * np.log10(np.sum(10 ** (l9 / 10))),
    ]
    res = {
        "angles_deg": list(ANGLES),
        "bands_hz": list(BANDS),
        "te_thickness_m": te,
        "narrowband_bin_width_hz": width,
        "fig9_sum_db": fig9_sum,
        "zero_lift_deg": np.rad2deg(alpha0).tolist(),
        "models": {},
    }
    for model in models:
        mres = res["models"][model] = {"rpm": {}}
        for rpm in RPMS:
            t0 = time.time()
            aero = run_aero(rotor, camber, rpm, model, revolutions)
            thrust = (
                float(aero.thrust)
                if model == "bemt"
                else float(np.mean(np.asarray(aero.thrust)[-18:]))
            )
            bands, bpf = chain(rotor, aero, model, rpm, alpha0, te, PRIMARY, mics)
            entry = {
                "ct": thrust / (float(AIR.density) * (rpm / 60) ** 2 * 0.24**4),
                "bands_db": {k: db(v).tolist() for k, v in bands.items()},
                "oaspl": overall(bands["total"], False).tolist(),
                "dba": overall(bands["total"], True).tolist(),
                "oaspl_tonal": overall(bands["tonal"], False).tolist(),
                "oaspl_broadband": overall(bands["broadband"], False).tolist(),
                "bpf": bpf.tolist(),
                "narrowband": narrowband_compare(meas, rpm, bpf[0], bands["broadband"][0], width),
            }
            if rpm == 5400:
                entry["variants"] = {}
                for name, variant in VARIANTS.items():
                    vb, _ = chain(rotor, aero, model, rpm, alpha0, te, variant, mics)
                    entry["variants"][name] = {
                        "oaspl": overall(vb["total"], False).tolist(),
                        "dba": overall(vb["total"], True).tolist(),
                        "bands_db": db(vb["total"][0]).tolist(),
                    }
                if model == "lattice":
                    entry["speed_check"] = lattice_speed_check(rotor, aero)
            mres["rpm"][rpm] = entry
            print(
                f"{model} {rpm} rpm: C_T {entry['ct']:.4f}, OASPL {np.round(entry['oaspl'], 1)}, "
                f"dBA {np.round(entry['dba'], 1)} ({time.time() - t0:.0f} s)",
                flush=True,
            )
    return res, meas


def compare(res, meas):
    """Per-band, per-angle differences and the goals (predicted - measured, dB)."""
    out = {}
    for model, mres in res["models"].items():
        r = mres["rpm"]
        fig9 = [
            (f, level, r[5400]["bands_db"]["total"][0][band_index(f)]) for f, level in meas["fig9"]
        ]
        band_err = [p - m for f, m, p in fig9 if 900 < f < 10100]
        oaspl_err = {
            rpm: (np.array(r[rpm]["oaspl"]) - meas[f"oaspl_{rpm}"]).tolist() for rpm in RPMS
        }
        dba_err = {rpm: (np.array(r[rpm]["dba"]) - meas[f"dba_{rpm}"]).tolist() for rpm in RPMS}
        bpf_err = [(np.array(r[5400]["bpf"])[:, k] - meas[f"bpf{k + 1}"]).tolist() for k in (0, 1)]
        def worst(d):
            return float(max(max(abs(v) for v in vals) for vals in d.values()))
        out[model] = {
            "fig9": fig9,
            "band_1_10khz_err": band_err,
            "oaspl_err": oaspl_err,
            "dba_err": dba_err,
            "bpf1_err": bpf_err[0],
            "bpf2_err": bpf_err[1],
            "goals": {
                "oaspl_db": worst(oaspl_err),
                "dba": worst(dba_err),
                "bpf_db": float(np.max(np.abs(bpf_err))),
                "band_1_10khz_db": float(np.max(np.abs(band_err))),
            },
        }
    return out


def write_table(folder, res, meas, cmp):
    models = list(res["models"])
    fig9 = res["fig9_sum_db"]
    lines = [
        "# DJI 9443 in hover: the noise chain against Zawodny et al. (2016)",
        "",
        (
            "Generated by `python experiments/validate_dji9443_noise.py`. Predicted - measured "
            "in dB; primary broadband model: untripped, round tip, alpha* from the model (module "
            "docstring). OASPL and dBA over the bands 19.7 Hz - 20.2 kHz. Trailing-edge thickness "
            f"from the contours {res['te_thickness_m'] * 1e6:.1f} um. The measured OASPL "
            "integrates about this range: the fig. 9 bands up to 20 kHz sum to "
            f"{fig9[0]:.1f} dB / {fig9[1]:.1f} dBA (with the 25 and 31.5 kHz bands "
            f"{fig9[2]:.1f} dB) against fig. 12's {meas['oaspl_5400'][0]:.1f} dB / "
            f"{meas['dba_5400'][0]:.1f} dBA at -45 deg."
        ),
        "",
        "## Goals (worst case over angles, rpm and bands)",
        "",
        "| goal | margin | " + " | ".join(models) + " |",
        "|---|---|" + "---|" * len(models),
    ]
    for key, label in (
        ("oaspl_db", "OASPL, every angle and rpm"),
        ("dba", "dBA, every angle and rpm"),
        ("bpf_db", "BPF1 and BPF2, 5400 rpm"),
        ("band_1_10khz_db", "bands 1-10 kHz, 5400 rpm, -45 deg"),
    ):
        worst = [cmp[m]["goals"][key] for m in models]
        cells = [f"{w:.1f} ({'met' if w <= GOALS[key] else 'missed'})" for w in worst]
        lines.append(f"| {label} | {GOALS[key]:.0f} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## 1/3-octave spectrum, 5400 rpm, -45 deg (fig. 9)",
        "",
        "| band [Hz] | measured | "
        + " | ".join(f"{m} total | {m} tonal | {m} broadband | diff" for m in models)
        + " |",
        "|---|---|" + "---|---|---|---|" * len(models),
    ]
    for f, level in meas["fig9"]:
        k = band_index(f)
        row = f"| {f:.0f} | {level:.1f} |"
        for m in models:
            b = res["models"][m]["rpm"][5400]["bands_db"]
            row += (
                f" {b['total'][0][k]:.1f} | {b['tonal'][0][k]:.1f} | {b['broadband'][0][k]:.1f} | "
                f"{b['total'][0][k] - level:+.1f} |"
            )
        lines.append(row)
    for metric, label in (
        ("oaspl", "OASPL [dB] (fig. 12 left)"),
        ("dba", "A-weighted OASPL [dBA] (fig. 12 right)"),
    ):
        lines += [
            "",
            f"## {label}",
            "",
            "| rpm | angle [deg] | measured | "
            + " | ".join(f"{m} | diff | {m} tonal / broadband" for m in models)
            + " |",
            "|---|---|---|" + "---|---|---|" * len(models),
        ]
        for rpm in RPMS:
            for j, a in enumerate(ANGLES):
                row = f"| {rpm} | {a:+.1f} | {meas[f'{metric}_{rpm}'][j]:.1f} |"
                for m in models:
                    e = res["models"][m]["rpm"][rpm]
                    row += (
                        f" {e[metric][j]:.1f} | {e[metric][j] - meas[f'{metric}_{rpm}'][j]:+.1f} | "
                        f"{e['oaspl_tonal'][j]:.1f} / {e['oaspl_broadband'][j]:.1f} |"
                    )
                lines.append(row)
    lines += [
        "",
        "## Tones at 5400 rpm (fig. 14 right panels)",
        "",
        "| tone | angle [deg] | measured | " + " | ".join(f"{m} | diff" for m in models) + " |",
        "|---|---|---|" + "---|---|" * len(models),
    ]
    for k in (0, 1):
        for j, a in enumerate(ANGLES):
            row = f"| BPF{k + 1} | {a:+.1f} | {meas[f'bpf{k + 1}'][j]:.1f} |"
            for m in models:
                p = res["models"][m]["rpm"][5400]["bpf"][j][k]
                row += f" {p:.1f} | {p - meas[f'bpf{k + 1}'][j]:+.1f} |"
            lines.append(row)
    lines += [
        "",
        "## Narrowband spectra, -45 deg",
        "",
        (
            "Broadband floor: the median narrowband level in each 1/3-octave band, converted to a "
            f"band level with the bin width {res['narrowband_bin_width_hz']:.2f} Hz that the "
            "5400-rpm narrowband and 1/3-octave data imply together (bands 2.5-20 kHz). Tone "
            "peaks: the narrowband maximum within 10 % of k BPF (the digitized peaks sit 1-2 dB "
            "below fig. 14's tone levels). Predicted bands: broadband only."
        ),
        "",
        "| rpm | quantity | measured | " + " | ".join(f"{m} | diff" for m in models) + " |",
        "|---|---|---|" + "---|---|" * len(models),
    ]
    for rpm in RPMS:
        ref = res["models"][models[0]]["rpm"][rpm]["narrowband"]
        for k in (0, 1):
            row = f"| {rpm} | BPF{k + 1} peak | {ref['bpf_peaks_measured'][k]:.1f} |"
            for m in models:
                p = res["models"][m]["rpm"][rpm]["bpf"][0][k]
                row += f" {p:.1f} | {p - ref['bpf_peaks_measured'][k]:+.1f} |"
            lines.append(row)
        for i, (f, level, _) in enumerate(ref["broadband_bands"]):
            row = f"| {rpm} | band {f:.0f} Hz | {level:.1f} |"
            for m in models:
                p = res["models"][m]["rpm"][rpm]["narrowband"]["broadband_bands"][i][2]
                row += f" {p:.1f} | {p - level:+.1f} |"
            lines.append(row)
    lines += [
        "",
        "## Sensitivity of the broadband model, 5400 rpm, -45 deg",
        "",
        (
            f"measured: OASPL {meas['oaspl_5400'][0]:.1f} dB, {meas['dba_5400'][0]:.1f} dBA; "
            "'bands' = mean / max |diff| over the 11 bands 1-10 kHz"
        ),
        "",
        "| variant | "
        + " | ".join(f"{m} OASPL | {m} dBA | {m} bands mean / max" for m in models)
        + " |",
        "|---|" + "---|---|---|" * len(models),
    ]
    for name in VARIANTS:
        row = f"| {name} |"
        for m in models:
            v = res["models"][m]["rpm"][5400]["variants"][name]
            err = [
                v["bands_db"][band_index(f)] - level for f, level in meas["fig9"] if 900 < f < 10100
            ]
            row += f" {v['oaspl'][0]:.1f} | {v['dba'][0]:.1f} |"
            row += f" {np.mean(err):+.1f} / {np.max(np.abs(err)):.1f} |"
        lines.append(row)
    lines += [
        "",
        "Per angle at 5400 rpm, predicted - measured [dB] (OASPL / dBA):",
        "",
        "| variant | model | " + " | ".join(f"{a:+.1f} deg" for a in ANGLES) + " |",
        "|---|---|" + "---|" * len(ANGLES),
    ]
    for name in VARIANTS:
        for m in models:
            v = res["models"][m]["rpm"][5400]["variants"][name]
            d_oaspl = np.array(v["oaspl"]) - meas["oaspl_5400"]
            d_dba = np.array(v["dba"]) - meas["dba_5400"]
            cells = [f"{a:+.1f} / {b:+.1f}" for a, b in zip(d_oaspl, d_dba)]
            lines.append(f"| {name} | {m} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Thrust coefficient (measured 0.072 +- 0.0018 at 5400 rpm): "
        + "; ".join(
            f"{m} " + ", ".join(f"{rpm}: {res['models'][m]['rpm'][rpm]['ct']:.4f}" for rpm in RPMS)
            for m in models
        ),
    ]
    if "lattice" in res["models"]:
        sc = res["models"]["lattice"]["rpm"][5400]["speed_check"]
        lines += [
            "",
            (
                "Lattice relative speed (lattice_sections) against 2 Gamma / (cl_inc c): max "
                f"relative difference {sc['max_rel_diff_outboard_0p3R']:.2%} outboard of 0.3 R, "
                f"{sc['max_rel_diff_inboard']:.1%} inboard."
            ),
        ]
    (folder / "table.md").write_text("\n".join(lines) + "\n")


def figures(folder, res, meas):
    models = list(res["models"])
    f = np.asarray(BANDS)
    fig, axes = plt.subplots(1, len(models), figsize=(6.5 * len(models), 4.5), squeeze=False)
    for ax, m in zip(axes[0], models):
        b = res["models"][m]["rpm"][5400]["bands_db"]
        ax.semilogx(meas["fig9"][:, 0], meas["fig9"][:, 1], "ko", label="measured (fig. 9)")
        ax.semilogx(f, b["total"][0], "k-", lw=2, label=f"{m}: total")
        for key, style in (
            ("tonal", "C0--"),
            ("tbl_te_suction", "C1-"),
            ("tbl_te_pressure", "C2-"),
            ("separation", "C3-"),
            ("lbl_vs", "C4-"),
            ("tip", "C5-"),
        ):
            ax.semilogx(f, b[key][0], style, lw=1, label=key)
        ax.set(
            xlabel="1/3-octave band [Hz]",
            ylabel="SPL [dB]",
            ylim=(0, 70),
            xlim=(80, 3.2e4),
            title=f"5400 rpm, -45 deg, {m} + F1A + BPM",
        )
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(folder / "spectrum_5400.png", dpi=120)
    plt.close(fig)
    fig, axes = plt.subplots(2, 3, figsize=(14, 7), sharex=True)
    for j, rpm in enumerate(RPMS):
        for i, metric in enumerate(("oaspl", "dba")):
            ax = axes[i, j]
            ax.plot(ANGLES, meas[f"{metric}_{rpm}"], "ko", label="measured (fig. 12)")
            for m in models:
                e = res["models"][m]["rpm"][rpm]
                ax.plot(ANGLES, e[metric], "-", label=f"{m} total")
                if metric == "oaspl":
                    ax.plot(ANGLES, e["oaspl_tonal"], ":", label=f"{m} tonal")
            ax.set(title=f"{rpm} rpm", ylabel="OASPL [dB]" if metric == "oaspl" else "dBA")
            ax.legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("microphone angle from the rotor plane [deg]")
    fig.tight_layout()
    fig.savefig(folder / "directivity.png", dpi=120)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 4))
    for k in (0, 1):
        ax.plot(
            ANGLES, meas[f"bpf{k + 1}"], "o", color=f"C{k}", label=f"BPF{k + 1} measured (fig. 14)"
        )
        for m, style in zip(models, ("--", "-")):
            ax.plot(
                ANGLES,
                np.array(res["models"][m]["rpm"][5400]["bpf"])[:, k],
                style,
                color=f"C{k}",
                label=f"BPF{k + 1} {m} + F1A",
            )
    ax.set(
        xlabel="microphone angle from the rotor plane [deg]",
        ylabel="SPL [dB]",
        title="tones, 5400 rpm",
    )
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(folder / "tones.png", dpi=120)
    plt.close(fig)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4), sharey=True)
    width = res["narrowband_bin_width_hz"]
    for ax, rpm in zip(axes, RPMS):
        nb = meas["narrowband"][rpm]
        ax.semilogx(nb[:, 0], nb[:, 1], "k-", lw=0.8, label="measured narrowband")
        for m in models:
            e = res["models"][m]["rpm"][rpm]
            bw = f * (2 ** (1 / 6) - 2 ** (-1 / 6))
            ax.semilogx(
                f,
                np.array(e["bands_db"]["broadband"][0]) + 10 * np.log10(width / bw),
                "-",
                label=f"{m} broadband ({width:.1f} Hz bins)",
            )
            ax.plot([2 * rpm / 60, 4 * rpm / 60], e["bpf"][0], "s", label=f"{m} BPF1, BPF2")
        ax.set(
            xlabel="frequency [Hz]", title=f"{rpm} rpm, -45 deg", xlim=(80, 3.2e4), ylim=(-10, 60)
        )
        ax.legend(fontsize=7)
    axes[0].set_ylabel("SPL per bin [dB]")
    fig.tight_layout()
    fig.savefig(folder / "narrowband.png", dpi=120)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--models", default="bemt,lattice")
    ap.add_argument(
        "--out",
        default=str(
            pathlib.Path(__file__).resolve().parent / "results" / "validation" / "dji9443_noise"
        ),
    )
    args = ap.parse_args()
    models = [m for m in args.models.split(",") if m]
    if not set(models) <= {"bemt", "lattice"}:
        raise ValueError(f"--models: 'bemt' and/or 'lattice', got {args.models!r}")
    folder = pathlib.Path(args.out)
    folder.mkdir(parents=True, exist_ok=True)
    res, meas = run(models, 6 if args.quick else 12)
    cmp = compare(res, meas)
    res["comparison"] = cmp
    (folder / "results.json").write_text(json.dumps(res, indent=1, default=float) + "\n")
    write_table(folder, res, meas, cmp)
    figures(folder, res, meas)
    for m in models:
        print(m, "goals (worst |diff| dB):", {k: round(v, 1) for k, v in cmp[m]["goals"].items()})


if __name__ == "__main__":
    main()
