"""Measured rotors: DJI 9443 in hover and the Beaver propeller at incidence.

Reference: ../shared/reference/uvlm (Zawodny & Boyd 2016; Sinnige et al. 2019), geometry and
polars from its FLOWUnsteady tables. The bands asserted here are what the models achieve
today, stated against the measurement (docs/verification.md): both models over-predict these
low-Reynolds-number rotors' thrust (DJI: BEMT +9 %, lattice +2 % at 4 chordwise panels and
+7.5 % at 8; Beaver: +18 to +20 %), while the lattice's tones and the shape of the C_T
against incidence curve follow the measurements closely.
The lattice cases are marked slow; the full tables: experiments/validate_rotors.py.
"""

import numpy as np
import pytest
from conftest import REFERENCE

import proprotor_jax as pj
from proprotor_jax.io.rotor_tables import camber_line, read_polar_table, read_rotor_tables

GEOMETRY = REFERENCE / "uvlm" / "flowunsteady_rotor_geometry"
DJI_AIR = pj.Atmosphere(1.0718, 340.29, 1.855e-5)


def test_rotor_tables_read_and_blend():
    tab = read_rotor_tables(GEOMETRY / "DJI9443.csv")
    assert (tab.num_blades, tab.tip_radius) == (2, 0.12)
    rotor, camber = tab.rotor(12)
    assert rotor.num_stations == 12 and camber.shape == (12, 21)
    # chord from the table at a station, linear interpolation (c/R table times R)
    r = float(rotor.radii[5]) / 0.12
    c_tab = np.interp(r, *tab.chord) * 0.12
    assert float(rotor.chord[5]) == pytest.approx(c_tab, rel=1e-12)
    # the blended polar at a tabulated section equals that section's polar inside its range
    polar, _ = tab.section_at(tab.sections[3][0])
    a, cl, _ = read_polar_table(tab.sections[3][2])
    inside = np.abs(a) < np.deg2rad(8)
    np.testing.assert_allclose(np.asarray(polar(a[inside])[0]), cl[inside], atol=0.02)
    # a symmetric contour has no camber; the DJI sections are cambered toward the upper side
    assert np.max(camber_line(tab.sections[3][1])) > 0.02


def test_rotor_tables_airfoil_positions_are_span_fractions():
    """The airfoil table's positions are FLOWUnsteady's (r - Rhub)/(Rtip - Rhub), not r/R:
    the DJI 9443 polars were computed at the chord Reynolds number Omega r c / nu of their
    section at 5400 rpm (the number in each polar's file name), and that number is reproduced
    at r/R = Rhub/R + position (1 - Rhub/R), from the chord table and the reference air alone.
    Read as r/R the inner sections would sit at half (sec2: 6.8e3 against 13131) or less."""
    import re

    tab = read_rotor_tables(GEOMETRY / "DJI9443.csv")
    nu = 1.855e-5 / 1.0718  # the reference README's air
    omega = 5400 * 2 * np.pi / 60
    hub = 0.00624 / 0.12
    rows = [ln.split(",") for ln in (GEOMETRY / "DJI9443_airfoils.csv").read_text().splitlines()[1:] if ln.strip()]
    assert len(rows) == len(tab.sections) == 7
    for (pos, _, polar_name), (frac, _, polar) in zip(rows, tab.sections):
        assert polar.name == polar_name.strip()
        assert frac == pytest.approx(hub + float(pos) * (1 - hub), rel=1e-12)
        re_name = float(re.search(r"Re(\d+)", polar.name).group(1))
        chord = np.interp(frac, *tab.chord) * 0.12
        assert omega * frac * 0.12 * chord / nu == pytest.approx(re_name, rel=0.03), polar.name


def test_rotor_tables_bad_input(tmp_path):
    with pytest.raises(ValueError, match="no file"):
        read_rotor_tables(tmp_path / "missing.csv")
    bad = tmp_path / "rotor.csv"
    bad.write_text("property,file,description\nRtip,0.1,x\n")
    with pytest.raises(ValueError, match="'Rhub'"):
        read_rotor_tables(bad)


def test_dji9443_bemt_thrust_coefficient():
    """BEMT, 30 stations, Prandtl tip and hub loss: measured C_T 0.072 +- 0.0018 at 5400 rpm.
    Today +3.2 % (0.0743; +9 % while the hover branch dropped the swirl); asserted within 5 %
    (the issue's goal is 3 %)."""
    rotor, _ = read_rotor_tables(GEOMETRY / "DJI9443.csv").rotor(30)
    sol = pj.bemt.solve(rotor, v_inf=0.0, omega=5400 * 2 * np.pi / 60, air=DJI_AIR)
    ct = float(sol.thrust) / (float(DJI_AIR.density) * 90.0**2 * 0.24**4)
    print(f"DJI 9443 5400 rpm: BEMT C_T {ct:.4f} (measured 0.072, {ct / 0.072 - 1:+.1%})")
    assert ct == pytest.approx(0.072, rel=0.05)


@pytest.mark.slow
def test_dji9443_lattice_thrust_and_tones():
    """Lattice in hover, 12 revolutions, camber from the contours: C_T within 12 % of 0.072,
    converged in revolutions (the last 4 revolutions within 1 %); BPF1 from its loads within
    3 dB of the measured directivity at every angle (measured: within 1 dB)."""
    import jax.numpy as jnp

    from proprotor_jax.acoustics import harmonic_spl, unsteady_rotor_noise

    rotor, camber = read_rotor_tables(GEOMETRY / "DJI9443.csv").rotor(20)
    spr, nrev = 18, 12
    sim = pj.uvlm.simulate(rotor=rotor, v_inf=0.0, omega=5400 * 2 * np.pi / 60, air=DJI_AIR,
                           camber=jnp.asarray(camber),
                           numerics=pj.uvlm.LatticeNumerics(num_revolutions=nrev, steps_per_revolution=spr,
                                                            num_chord=4))
    ct_rev = np.asarray(sim.thrust).reshape(nrev, spr).mean(axis=1) / (float(DJI_AIR.density) * 90.0**2 * 0.24**4)
    print(f"DJI 9443 lattice C_T per revolution {ct_rev.round(4)}")
    assert np.ptp(ct_rev[-4:]) < 0.01 * ct_rev[-1]
    assert ct_rev[-1] == pytest.approx(0.072, rel=0.12)
    rows = [ln.split(",") for ln in (REFERENCE / "uvlm" / "zawodny2016_dji9443" /
                                    "zawodny_fig14_topright_exp00.csv").read_text().splitlines() if ln.strip()]
    for level, angle in ((float(a), float(b)) for a, b in rows):
        th = np.deg2rad(angle)
        mic = jnp.array([-1.905 * np.sin(th), 1.905 * np.cos(th), 0.0])
        hist = unsteady_rotor_noise(rotor, sim.Np[-spr:], sim.Tp[-spr:], float(sim.omega), 0.0, mic,
                                    observer_moves_with_rotor=False, air=DJI_AIR)
        bpf1 = float(harmonic_spl(hist, 2, 1.0, num_harmonics=1)[0])
        print(f"BPF1 at {angle:+.1f} deg: measured {level:.1f} dB, predicted {bpf1:.1f} dB")
        assert abs(bpf1 - level) < 3.0


@pytest.mark.slow
def test_beaver_thrust_against_incidence():
    """Beaver, J = 0.9, V = 40 m/s, lattice with the free stream at 0, 10 and 20 deg: the rise
    of C_T with incidence within 5 % of the measured ratio C_T(i) / C_T(0) (measured: within
    3 %); the level within 25 % (today +15 to +20 %)."""
    import jax.numpy as jnp

    tab = read_rotor_tables(GEOMETRY / "beaver.csv")
    rotor, camber = tab.rotor(20)
    air = pj.Atmosphere(1.225, 340.29, 1.81e-5)
    d = 2 * tab.tip_radius
    n = 40.0 / (0.9 * d)
    measured = {-0.2: 0.0541, 9.81: 0.061, 19.8: 0.0731}  # rows of the reference CSV
    ct = {}
    for inc in measured:
        sim = pj.uvlm.simulate(rotor=rotor, v_inf=40.0, omega=2 * np.pi * n, air=air, camber=jnp.asarray(camber),
                               incidence=np.deg2rad(inc),
                               numerics=pj.uvlm.LatticeNumerics(num_revolutions=3, steps_per_revolution=24,
                                                                num_chord=4))
        ct[inc] = float(np.mean(np.asarray(sim.thrust)[-24:])) / (float(air.density) * n**2 * d**4)
        print(f"Beaver incidence {inc} deg: lattice C_T {ct[inc]:.4f}, measured {measured[inc]:.4f}")
    for inc in measured:
        assert ct[inc] == pytest.approx(measured[inc], rel=0.25)
        assert ct[inc] / ct[-0.2] == pytest.approx(measured[inc] / measured[-0.2], rel=0.05)
