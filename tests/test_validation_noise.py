"""The whole noise chain against the DJI 9443 measurements in hover (Zawodny et al. 2016).

Reference: ../shared/reference/uvlm/zawodny2016_dji9443 (its README: microphones on a 1.905 m
arc about the hub, angle from the rotor plane, negative downstream), geometry and polars from
../shared/reference/uvlm/flowunsteady_rotor_geometry. Chain: BEMT or the vortex lattice ->
compact F1A (tonal) + BPM (broadband: untripped, round tip, the model's alpha*) -> bands
19.7 Hz - 20.2 kHz, OASPL and dBA. Full tables: experiments/validate_dji9443_noise.py ->
experiments/results/validation/dji9443_noise/table.md.

The issue's goals are OASPL and dBA within 2 dB at every angle, BPF1 and BPF2 within 3 dB,
broadband bands 1-10 kHz within 5 dB. What the chain achieves today, and what these tests
assert (the achieved bands, so that a change in either direction is seen):

* BPF1: met (within 1.4 dB at all five angles, both models).
* BPF2: missed (BEMT -10.4 .. +3.3 dB, lattice -7.8 .. +3.7 dB; the largest misses at
  +-45 deg, where the predicted tone falls off and the measured one does not).
* Broadband 1-10 kHz: missed, under-predicted by 8-27 dB (BEMT) and 5-32 dB (lattice): BPM's
  boundary-layer correlations (NACA 0012, Re 4e4-3e6) at this rotor's Re 2e4-5e4 with the
  models' small alpha* (BEMT 2-5 deg, lattice 0-2 deg outboard) give thin boundary layers;
  the tip term is negligible (outermost station: chord 10 mm, alpha* < 2 deg).
* OASPL / dBA: missed, under-predicted (5400 rpm: BEMT 3-11 dB / 7-12 dBA, lattice 2-6 dB /
  5-7 dBA): the measured overall levels are carried by the 5-25 kHz bands.
* With FLOWUnsteady's BPM input (alpha* = the blade pitch, W = Omega r, no induction) the same
  BPM code lands on the measured 1-10 kHz bands (mean +1.2 dB; max 8.4 dB at 1 kHz, 5.8 dB
  above it) and on the dBA within 1.3 dB at -45, +-22.5 and +45 deg: the shortfall points to
  the boundary-layer state BPM is given, not to the propagation and summation.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from conftest import REFERENCE

import proprotor_jax as pj
from proprotor_jax import acoustics as ac
from proprotor_jax.io.rotor_tables import read_rotor_tables

DATA = REFERENCE / "uvlm" / "zawodny2016_dji9443"
GEOMETRY = REFERENCE / "uvlm" / "flowunsteady_rotor_geometry" / "DJI9443.csv"
AIR = pj.Atmosphere(1.0718, 340.29, 1.855e-5)
ANGLES = np.array([-45.0, -22.5, 0.0, 22.5, 45.0])  # deg; the digitized ones within 0.4 deg
OMEGA = 5400 * 2 * np.pi / 60


def contour_te_thickness():
    """Largest trailing-edge gap [m] of the section contours times the local chord (16 um)."""
    tab = read_rotor_tables(GEOMETRY)
    gaps = []
    for frac, contour, _ in tab.sections:
        rows = [ln.split(",") for ln in contour.read_text().splitlines()[1:] if ln.strip()]
        gaps.append(abs(float(rows[0][1]) - float(rows[-1][1])) * np.interp(frac, *tab.chord))
    return float(max(gaps)) * tab.tip_radius


@functools.cache
def broadband_options():
    """The DJI chain's BPM options (read from the reference geometry on first use, so that a
    missing ../shared fails the tests that need it, not the collection)."""
    if not GEOMETRY.is_file():
        pytest.fail(f"reference data not found at {GEOMETRY} (set PROPROTOR_SHARED)")
    return ac.RotorBroadbandOptions(
        num_azimuths=32, tripped=False, tip=ac.TipVortex("round"), te_thickness=contour_te_thickness()
    )


def read_pairs(name):
    rows = [ln.split(",") for ln in (DATA / name).read_text().splitlines() if ln.strip()]
    return np.array([[float(a), float(b)] for a, b in rows])


def mics():
    a = np.deg2rad(ANGLES)
    return np.stack([-1.905 * np.sin(a), 1.905 * np.cos(a), 0.0 * a], -1)


def band_errors(total, observer=0, lo=900.0, hi=10100.0):
    """(predicted - measured) [dB] in the fig. 9 bands lo..hi (5400 rpm, -45 deg)."""
    f = np.asarray(total.frequencies)
    levels = np.asarray(total.band_levels()["total"])[observer]
    out = []
    for fc, measured in read_pairs("zawodny_dji9443-fig9-OTO-5400.csv"):
        if lo < fc < hi:
            out.append(levels[np.argmin(np.abs(np.log(f / fc)))] - measured)
    return np.array(out)


def overall_errors(total):
    """(OASPL, dBA) predicted - measured [dB] at the five angles (fig. 12, 5400 rpm)."""
    oaspl = np.asarray(total.oaspl) - read_pairs("zawodny_fig12_left_5400_00.csv")[:, 0]
    dba = np.asarray(total.oaspl_a_weighted) - read_pairs("zawodny_fig12_right_5400_00.csv")[:, 0]
    return oaspl, dba


def tone_errors(hist):
    """(2, 5) BPF1, BPF2 predicted - measured [dB] (fig. 14 right panels)."""
    bpf = np.asarray(ac.harmonic_spl(hist, 2, 1.0, num_harmonics=2))  # (5, 2)
    measured = [read_pairs(f"zawodny_fig14_{p}right_exp00.csv")[:, 0] for p in ("top", "bottom")]
    return np.stack([bpf[:, 0] - measured[0], bpf[:, 1] - measured[1]])


def report(label, bands, oaspl, dba, tones):
    print(
        f"{label}: bands 1-10 kHz {bands.round(1)}; OASPL {oaspl.round(1)}; dBA {dba.round(1)}; "
        f"BPF1 {tones[0].round(1)}; BPF2 {tones[1].round(1)} (predicted - measured, dB)"
    )


def test_bemt_chain_against_the_dji9443_at_5400_rpm():
    """BEMT, 20 stations, 5400 rpm: BPF1 within 2 dB at every angle (goal 3 dB: met); BPF2 and
    the broadband miss their goals in the bands stated in the module docstring; FLOWUnsteady's
    BPM input brings the broadband onto the measurement (same BPM code)."""
    rotor, _ = read_rotor_tables(GEOMETRY).rotor(20)
    sol = pj.bemt.solve(rotor, v_inf=0.0, omega=OMEGA, air=AIR)
    x = mics()
    total = ac.bemt_total_noise(
        rotor, sol, OMEGA, 0.0, x, AIR, observer_moves_with_rotor=False, broadband_options=broadband_options()
    )
    hist = ac.steady_rotor_noise(rotor, sol.Np, sol.Tp, OMEGA, 0.0, x, False, AIR)
    bands, (oaspl, dba), tones = band_errors(total), overall_errors(total), tone_errors(hist)
    report("BEMT chain", bands, oaspl, dba, tones)
    assert np.all(np.abs(tones[0]) < 2.0)
    assert np.all(np.abs(tones[1]) < 11.0)  # goal 3 dB missed: -10.7 .. +3.2 today
    assert np.all((bands < -7.0) & (bands > -29.0))  # goal 5 dB missed: -26.8 .. -8.8 today
    assert np.all((oaspl < -2.0) & (oaspl > -13.0))  # goal 2 dB missed: -11.7 .. -3.6 today
    assert np.all((dba < -6.0) & (dba > -13.5))  # goal 2 dB missed: -12.0 .. -7.6 today
    # FLOWUnsteady's run_noise_bpm input: alpha* = twist, W = Omega r, chord in the rotor plane
    pitch = ac.BladeSections(
        rotor.radii,
        rotor.chord,
        rotor.segment_lengths(),
        OMEGA * rotor.radii,
        rotor.twist,
        0.0 * rotor.twist,
    )
    bb = ac.rotor_broadband_noise(pitch, OMEGA, 0.0, 2, x, False, AIR, broadband_options())
    flow = ac.combine_tonal_broadband(hist, bb)
    fb, fd = band_errors(flow), overall_errors(flow)[1]
    print(f"FLOWUnsteady input: bands {fb.round(1)} (mean {fb.mean():+.2f}); dBA {fd.round(1)}")
    assert abs(fb.mean()) < 2.0 and np.max(np.abs(fb)) < 9.0  # +1.2 mean, 8.4 max (1 kHz)
    assert np.all(np.abs(fd[[0, 1, 3, 4]]) < 1.5)  # in the rotor plane: -10.6 dBA


@pytest.mark.slow  # one 12-revolution lattice run (about 1.5 min on 2 cores)
def test_lattice_chain_against_the_dji9443_at_5400_rpm():
    """Vortex lattice (12 revolutions x 18 steps, 4 chordwise panels, camber lines): BPF1
    within 2 dB at every angle (met); BPF2, broadband, OASPL and dBA in the achieved bands of
    the module docstring (goals missed)."""
    import jax.numpy as jnp

    rotor, camber = read_rotor_tables(GEOMETRY).rotor(20)
    sim = pj.uvlm.simulate(
        rotor=rotor,
        v_inf=0.0,
        omega=OMEGA,
        air=AIR,
        camber=jnp.asarray(camber),
        numerics=pj.uvlm.LatticeNumerics(num_revolutions=12, steps_per_revolution=18, num_chord=4),
    )
    x = mics()
    total = ac.lattice_total_noise(
        rotor, sim, x, AIR, observer_moves_with_rotor=False, broadband_options=broadband_options()
    )
    hist = ac.unsteady_rotor_noise(rotor, sim.Np[-18:], sim.Tp[-18:], OMEGA, 0.0, x, False, AIR)
    bands, (oaspl, dba), tones = band_errors(total), overall_errors(total), tone_errors(hist)
    report("lattice chain", bands, oaspl, dba, tones)
    assert np.all(np.abs(tones[0]) < 2.0)
    assert np.all(np.abs(tones[1]) < 9.0)  # goal missed: -7.8 .. +3.7 today
    assert np.all((bands < -3.0) & (bands > -34.0))  # goal missed: -32.0 .. -5.1 today
    assert np.all((oaspl < 0.0) & (oaspl > -7.0))  # goal missed: -5.5 .. -1.6 today
    assert np.all((dba < -3.0) & (dba > -9.0))  # goal missed: -7.4 .. -4.5 today
