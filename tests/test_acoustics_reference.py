"""Compact F1A against external references: the AcousticAnalogies.jl guided example and NASA
ANOPP2 (22 cases: 11 rpm, observer in the rotor plane, fixed and moving with the hub)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import read_csv
from scipy.interpolate import Akima1DInterpolator

import proprotor_jax as pj
from proprotor_jax import acoustics as ac

# budget: ~15 s on 2 cores (two compiles of steady_rotor_noise, 22 evaluations)

ANOPP2_KW = dict(num_src_times=256, src_revolutions=2.5, num_obs_times=512, obs_revolutions=2.0)


def _crotor(reference_dir):
    g = json.loads((reference_dir / "acoustics" / "crotor_ccblade" / "geometry.json").read_text())
    return pj.Rotor(g["radii_m"], g["chord_m"], np.zeros(len(g["radii_m"])), g["Rhub_m"], g["Rtip_m"],
                    g["num_blades"]), g


def test_guided_example_oaspl(reference_dir):
    d = json.loads((reference_dir / "acoustics" / "unit_cases" / "guided_example.json").read_text())
    g, loads = d["geometry"], d["loads_N_per_m"]
    Np = np.asarray(loads["fn (CCBlade Np, on blade, +axial = thrust)"])
    Tp = np.asarray(loads["fc (CCBlade Tp, on blade, opposes rotation)"])
    rotor = pj.Rotor(g["radii_m"], g["chord_m"], np.zeros(len(Np)), g["Rhub_m"], g["Rtip_m"], g["num_blades"])
    air = pj.Atmosphere(density=d["atmosphere"]["rho0_kg_m3"], speed_of_sound=d["atmosphere"]["c0_m_s"])
    # AA.jl's global frame (blade x -> global z, blade z -> global -x) puts the observer
    # (30.48, 0, 0) on the problem frame's +z axis, in the rotor plane (see test_acoustics_kernels)
    h = ac.steady_rotor_noise(rotor, Np, Tp, d["operation"]["omega_rad_s"], d["operation"]["v_hub_m_s"],
                              (0.0, 0.0, 30.48), False, air, g["area_over_chord_squared"],
                              num_src_times=64, src_revolutions=2.0, num_obs_times=128, obs_revolutions=1.0)
    level = float(ac.oaspl(h))
    freq, msp = ac.spectrum(h)
    level_msp = float(10 * np.log10(np.sum(np.asarray(msp)[1:]) / ac.P_REF**2))
    expected = d["expected_AAjl"]["OASPL_from_time_history_dB"]
    print(f"guided example: OASPL {level!r} dB (AA.jl {expected!r}), error {level - expected:.2e} dB; "
          f"from the spectrum {level_msp!r} dB")
    assert abs(level - expected) < 1e-6
    assert abs(level_msp - d["expected_AAjl"]["OASPL_from_MSP_spectrum_dB"]) < 1e-6
    assert bool(h.valid)


def _anopp2_errors(reference_dir, moving, irpm, interpolation="akima"):
    rotor, g = _crotor(reference_dir)
    air = pj.Atmosphere(density=g["rho_kg_m3"], speed_of_sound=g["c0_m_s"])
    c = read_csv(reference_dir / "acoustics" / "crotor_ccblade" / f"ccblade_omega{irpm:02d}.csv")
    omega = float(c["omega_rad_s"][0])
    # ANOPP2 case: rotation about +z, flight +z, observer 30.48 (cos th, 0, sin th); in the problem
    # frame (x, y, z)_p = (-z, y, x)_AA: observer (0, 0, 30.48) for th = 0, hub velocity -5 x
    h = ac.steady_rotor_noise(rotor, c["Np"], c["Tp"], omega, g["v_axial_m_s"], (0.0, 0.0, 30.48), moving,
                              air, g["area_over_chord_squared"], interpolation=interpolation, **ANOPP2_KW)
    name = f"anopp2_{'const_vel_' if moving else ''}omega{irpm:02d}.csv"
    a2 = np.loadtxt(reference_dir / "acoustics" / "anopp2_crotor" / name, delimiter=",")
    bpp = 2 * np.pi / omega / rotor.num_blades
    t = np.asarray(h.t)
    t0 = t[0]
    tn, ta = (t - t0) / bpp, (a2[:, 0] - t0) / bpp
    q = np.linspace(0.0, 1.0, 128)
    errs = []
    for ours, theirs in ((h.p_thickness, a2[:, 1]), (h.p_loading, a2[:, 2])):
        po = Akima1DInterpolator(tn, np.asarray(ours))(q)
        pa = Akima1DInterpolator(ta, theirs)(q)
        errs.append(float(np.max(np.abs(po - pa)) / (pa.max() - pa.min())))
    assert bool(h.valid)
    assert ta[0] <= 0.0 and ta[-1] >= 1.0  # the comparison window lies inside ANOPP2's data
    return omega * 60 / (2 * np.pi), errs


def test_anopp2_in_plane_fixed_and_moving(reference_dir):
    rows = []
    for moving in (False, True):
        for irpm in range(1, 12):
            rpm, (e_t, e_l) = _anopp2_errors(reference_dir, moving, irpm)
            rows.append((moving, rpm, e_t, e_l))
    print("\nANOPP2 comparison, observer in the rotor plane, max|dp|/p2p(ANOPP2):")
    print(f"{'observer':>9} {'rpm':>6} {'thickness':>10} {'loading':>10}")
    for moving, rpm, e_t, e_l in rows:
        print(f"{'moving' if moving else 'fixed':>9} {rpm:6.0f} {e_t:10.5f} {e_l:10.5f}")
    max_t = max(r[2] for r in rows)
    max_l = max(r[3] for r in rows)
    print(f"max thickness error {max_t:.5f}, max loading error {max_l:.5f} (44 errors, tolerance 0.01)")
    assert max_t < 0.01 and max_l < 0.01


@pytest.mark.slow
def test_anopp2_linear_interpolation(reference_dir):
    errs = [e for moving in (False, True) for irpm in range(1, 12)
            for e in _anopp2_errors(reference_dir, moving, irpm, "linear")[1]]
    print(f"ANOPP2 with linear combination: max error {max(errs):.5f}")
    assert max(errs) < 0.01
