"""The independent lifting line (proprotor_jax.liftingline) and the lattice checked against it.

1. The lifting line's helical wake against the vortex-cylinder limit (analytic).
2. The lattice's energy budget: for its own circulation Gamma(r), the power that a helical wake
   needs (liftingline.induced_power) equals the lattice's inviscid Q Omega - T V, at the
   baseline and at every committed vortex-lattice optimum.
3. The lattice against the lifting line with the same section law (cl = 2 pi alpha, no drag):
   close on the baseline's slender blade; on the optima's wide inner blades (c / r up to 2,
   where a lifting line is a poor model of a lifting surface) within a wider band.

Coarse lattices (12 stations, 4 chordwise panels, 2 revolutions of 16 steps) keep this module
near a minute; tolerances are stated beside each assertion.
"""

import json

import equinox as eqx
import numpy as np
import pytest
from conftest import REPO_ROOT

import proprotor_jax as pj
from proprotor_jax import liftingline as ll

V = 37.43234
AIR = pj.Atmosphere(1.225, 340.294, 1.7894e-5)
ALPHA = np.deg2rad(np.linspace(-30.0, 30.0, 121))
THIN = pj.Polar(ALPHA, 2 * np.pi * ALPHA, 0 * ALPHA, name="thin airfoil, no drag")
LATTICE = dict(num_revolutions=2, steps_per_revolution=16, num_chord=4)
NUM_STATIONS = 12


def committed_optima():
    """(label, Design) of the baseline and of every committed vortex-lattice case optimum."""
    out = [("baseline", pj.baseline_design())]
    for case in ("case2", "case3", "case4", "case5", "case6"):
        path = REPO_ROOT / "experiments" / "results" / case / "result.json"
        if path.is_file():
            f = json.loads(path.read_text())["final"]
            out.append((case, pj.Design(pj.rpm_to_omega(f["rpm"]), f["chord_cp"], f["twist_cp"])))
    return out


DESIGNS = committed_optima()


@eqx.filter_jit
def inviscid_lattice(rotor, omega):
    sim = pj.uvlm.simulate(rotor=rotor, v_inf=V, omega=omega, air=AIR,
                           corrections=pj.uvlm.Corrections.none(), numerics=pj.uvlm.LatticeNumerics(**LATTICE))
    s = LATTICE["steps_per_revolution"]
    return (sim.mean_thrust_last_revolution, sim.mean_torque_last_revolution,
            sim.rotor_gamma[-s:].mean(axis=(0, 1)))


def lattice_stations(rotor):
    """The lattice's own strips (edges, collocation radii) as lifting-line stations."""
    strips = pj.uvlm.lattice.rotor_strips(rotor)
    return ll.Stations(np.asarray(strips.radii), np.asarray(strips.edges), rotor.num_blades)


def test_helical_wake_matches_the_vortex_cylinder_limit():
    """Many blades of uniform circulation: the tip helices form a semi-infinite vortex cylinder
    of strength B Gamma / h (h the pitch per revolution), whose axial velocity at its end is half
    the infinite cylinder's, B Gamma / (2 h); the hub helices' axial vorticity gives the swirl
    of half an infinite line vortex, B Gamma / (4 pi r)."""
    b, gamma, tan_beta = 60, 0.2, 0.3
    rotor = pj.Rotor(np.linspace(0.12, 0.18, 5), np.full(5, 0.01), np.zeros(5), 0.05, 0.3, b)
    edges = np.asarray(rotor.segment_edges())
    pitch_tan = np.full(edges.shape, tan_beta) * edges[-1] / edges  # one axial pitch for all
    a_x, a_t = ll.influence(rotor, pitch_tan, ll.HelicalWake(length=200.0))
    u_a, u_t = a_x @ np.full(5, gamma), a_t @ np.full(5, gamma)
    h = 2 * np.pi * edges[-1] * tan_beta
    r = np.asarray(rotor.radii)
    print(f"u_a / (B Gamma / 2h) = {(u_a / (b * gamma / (2 * h))).round(4)}; "
          f"u_t / (B Gamma / 4 pi r) = {(u_t / (b * gamma / (4 * np.pi * r))).round(4)}")
    np.testing.assert_allclose(u_a, b * gamma / (2 * h), rtol=0.01)
    np.testing.assert_allclose(u_t, b * gamma / (4 * np.pi * r), rtol=0.01)


@pytest.mark.parametrize("label,design", DESIGNS, ids=[d[0] for d in DESIGNS])
def test_lattice_energy_budget_matches_its_helical_wake(label, design):
    """Energy: Q Omega - T V of the inviscid lattice equals the induced power that its own
    circulation needs on a helical wake, to 2.5 % (measured +0.5 % at the baseline, +1.5 to
    +1.9 % at the committed optima),
    and Kutta-Joukowski on that circulation at the quarter chord gives its thrust to 2.5 %
    (measured up to 1.5 %: the lattice's bound vorticity is spread over the chord and sees
    the induced velocity there, a lifting line's sits at the quarter chord)."""
    rotor = pj.rotor_from_design(design, num_stations=NUM_STATIONS)
    omega = float(design.omega)
    thrust, torque, gamma = (np.asarray(x) for x in inviscid_lattice(rotor, design.omega))
    thrust, torque = float(thrust), float(torque)
    loss = float(torque) * omega - float(thrust) * V
    p_i, t_kj, _, _ = ll.induced_power(lattice_stations(rotor), gamma, V, omega, AIR)
    print(f"{label}: lattice Q Omega - T V {loss:.1f} W, helical-wake budget {p_i:.1f} W "
          f"({loss / p_i - 1:+.4f}); T {float(thrust):.2f} N vs KJ {t_kj:.2f} N")
    assert loss == pytest.approx(p_i, rel=0.025)
    assert float(thrust) == pytest.approx(t_kj, rel=0.025)


@pytest.mark.parametrize("label,design", DESIGNS, ids=[d[0] for d in DESIGNS])
def test_lattice_agrees_with_lifting_line(label, design):
    """Same section law on both sides (cl = 2 pi alpha, no drag). Baseline (slender blade,
    c / r <= 0.63): thrust within 5 %, efficiency within 0.005 (measured -1.4 %, +0.0025).
    The committed optima are slender too (measured -1.4 to -2.5 %, +0.0022 to +0.0025).
    Wide-root designs (c / r up to 2 at the hub, where the lifting line's single bound vortex
    at the quarter chord is a poor model of the blade): thrust within 12 %, efficiency
    within 0.02."""
    rotor = pj.rotor_from_design(design, num_stations=NUM_STATIONS, polar=THIN)
    omega = float(design.omega)
    line = ll.solve(rotor, V, omega, AIR, viscous=False)
    thrust, torque, _ = inviscid_lattice(rotor, design.omega)
    thrust, torque = float(thrust), float(torque)
    eta = thrust * V / (torque * omega)
    print(f"{label}: lattice T {thrust:.2f} N eta {eta:.4f} | lifting line T {line.thrust:.2f} N "
          f"eta {line.efficiency:.4f} ({line.iterations} wake updates)")
    slender = float(np.max(np.asarray(rotor.chord) / np.asarray(rotor.radii))) < 0.7
    rel_t, d_eta = (0.05, 0.005) if slender else (0.12, 0.02)
    assert thrust == pytest.approx(line.thrust, rel=rel_t)
    assert eta == pytest.approx(line.efficiency, abs=d_eta)


def test_lifting_line_bad_input():
    rotor = pj.rotor_from_design(pj.baseline_design(), num_stations=8)
    with pytest.raises(ValueError, match="omega"):
        ll.solve(rotor, V, -1.0)
    with pytest.raises(ValueError, match="v_inf"):
        ll.solve(rotor, float("nan"), 700.0)
    with pytest.raises(ValueError, match="HelicalWake"):
        ll.HelicalWake(length=-1.0)
