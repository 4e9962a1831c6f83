"""Hover figure of merit of the multi-point problem's BEMT path, against references that are
not this code's output: momentum theory (an ideal, drag-free, loss-free rotor with uniform
inflow over its annulus has FM = sqrt(1 - (R_hub/R)^2) on the full disk area), the closed-form
blade element momentum inflow of a linear-lift rotor in hover (Leishman, Principles of
Helicopter Aerodynamics, 2nd ed., eq. 3.131: lambda(r) = sigma a / 16 (sqrt(1 + 32 theta r /
(sigma a)) - 1)), and the bound FM < 1 (with tip loss and drag, below the ideal) over the
study's operating range. Budget: ~30 s."""

from __future__ import annotations

import numpy as np
import pytest

import proprotor_jax as pj
from proprotor_jax.multipoint import (
    figure_of_merit,
    helical_tip_mach,
)

R, R_HUB, B, RHO = 0.3048, 0.06096, 3, 1.225
CHORD = 0.0381


def thin_airfoil_rotor(twist, num_stations=60):
    """Constant-chord blade, stations at segment midpoints, lift 2 pi sin(a) cos(a), no drag."""
    edges = np.linspace(R_HUB, R, num_stations + 1)
    r = 0.5 * (edges[1:] + edges[:-1])
    a = np.linspace(-np.pi, np.pi, 721)
    polar = pj.Polar(alpha=a, cl=2 * np.pi * np.sin(a) * np.cos(a), cd=np.zeros_like(a))
    return pj.Rotor(radii=r, chord=np.full(num_stations, CHORD), twist=twist(r / R), hub_radius=R_HUB,
                    tip_radius=R, num_blades=B, polar=polar)


def swirl_momentum_figure_of_merit(inflow_ratio: float) -> float:
    """FM of a drag-free annulus R_hub..R at uniform inflow ratio lambda = u / (Omega R), swirl
    included (Glauert's momentum theory, no blade elements): a'(1 - a') = lambda^2 / x^2,
    dT ~ x lambda^2, dP ~ x lambda^3 / (1 - a'), FM on the full disk area."""
    x = np.linspace(R_HUB / R, 1.0, 20001)
    swirl = 0.5 * (1.0 - np.sqrt(1.0 - 4.0 * inflow_ratio**2 / x**2))
    thrust = np.trapezoid(x * inflow_ratio**2, x)  # in units of 4 pi rho R^2 (Omega R)^2
    power = np.trapezoid(x * inflow_ratio**3 / (1.0 - swirl), x)  # 4 pi rho R^2 (Omega R)^3
    return float((4 * np.pi) ** 1.5 * thrust**1.5 / (np.sqrt(2 * np.pi) * 4 * np.pi * power))


def test_ideal_twist_rotor_reaches_momentum_theory_figure_of_merit():
    """theta = theta_tip R / r gives nearly uniform inflow; no drag, no tip loss: the losses are
    swirl (about 0.8 % at this inflow, Glauert's momentum theory) and the trapezoid's zero load
    at the hub and tip stations (about 0.4 % at 60 stations)."""
    rotor = thin_airfoil_rotor(lambda x: np.deg2rad(4.0) / x)
    sol = pj.bemt.solve(rotor, v_inf=0.0, omega=500.0, tip_loss=False, iterations=100)
    assert bool(np.all(sol.converged))
    fm = float(figure_of_merit(sol.thrust, sol.power, RHO, np.pi * R**2))
    no_swirl = np.sqrt(1.0 - (R_HUB / R) ** 2)
    # the inflow of the same thrust on the annulus, uniform: T = 2 rho A_annulus u^2
    annulus = np.pi * (R**2 - R_HUB**2)
    inflow = np.sqrt(float(sol.thrust) / (2 * RHO * annulus)) / (500.0 * R)
    with_swirl = swirl_momentum_figure_of_merit(inflow)
    x = np.asarray(rotor.radii) / R
    lam = x * np.tan(np.asarray(sol.phi))  # u / (Omega R (1 - a'))
    print(f"ideal-twist rotor: FM {fm:.5f}; momentum theory {with_swirl:.5f} with swirl, "
          f"{no_swirl:.5f} without; inflow spread {lam.min():.5f}..{lam.max():.5f}")
    assert fm == pytest.approx(with_swirl, rel=5e-3)
    assert fm < with_swirl < no_swirl - 5e-3  # swirl costs power, and the BEMT charges it
    assert lam.max() / lam.min() - 1 < 0.03  # uniform inflow


def test_hover_is_the_limit_of_slow_climb():
    """The hover branch (V = 0: R = sign(phi) - k, swirl from k') gives the loads of the
    general branch at V -> 0+ (R = sin phi / (1 + a) - (V / Vy) cos phi / (1 - a'), a different
    formula): thrust and torque agree to the O(V / u) of the climb speed."""
    rotor = thin_airfoil_rotor(lambda x: np.deg2rad(12.0 - 6.0 * x))
    hover = pj.bemt.solve(rotor, v_inf=0.0, omega=500.0, iterations=100)
    for v_inf in (1e-3, 1e-2):
        climb = pj.bemt.solve(rotor, v_inf=v_inf, omega=500.0, iterations=100)
        u = float(np.max(np.asarray(climb.u)))
        tol = 3 * v_inf / u
        assert float(hover.thrust) == pytest.approx(float(climb.thrust), rel=tol)
        assert float(hover.torque) == pytest.approx(float(climb.torque), rel=tol)
        np.testing.assert_allclose(np.asarray(hover.v), np.asarray(climb.v), rtol=tol, atol=1e-9)


@pytest.mark.parametrize("theta_of_x", [lambda x: np.deg2rad(4.0) / x, lambda x: np.deg2rad(12.0 - 6.0 * x)],
                         ids=["ideal twist", "linear twist"])
def test_bemt_hover_inflow_matches_closed_form(theta_of_x):
    rotor = thin_airfoil_rotor(theta_of_x)
    sol = pj.bemt.solve(rotor, v_inf=0.0, omega=500.0, tip_loss=False, iterations=100)
    x = np.asarray(rotor.radii) / R
    sigma = B * CHORD / (np.pi * R)
    a = 2 * np.pi
    closed = sigma * a / 16 * (np.sqrt(1 + 32 * theta_of_x(x) * x / (sigma * a)) - 1)
    lam = x * np.tan(np.asarray(sol.phi))
    err = np.max(np.abs(lam / closed - 1))
    print(f"hover inflow vs closed-form BEM: max relative difference {err:.2e}")
    assert err < 0.02  # the closed form's small-angle and no-swirl approximations


def test_study_blade_figure_of_merit_below_one_and_below_ideal():
    """The study's baseline blade (NACA 0012 polar, Prandtl tip and hub loss) over rpm and
    collective in hover at tip Mach <= 0.6: 0 < FM < sqrt(1 - (R_hub/R)^2) < 1."""
    base = pj.rotor_from_design(pj.baseline_design())
    ideal = np.sqrt(1.0 - (R_HUB / R) ** 2)
    fms = []
    for rpm in (3500.0, 5000.0, 6390.0):
        omega = rpm * np.pi / 30
        assert float(helical_tip_mach(omega, 0.0, R, 340.294)) <= 0.6
        for collective_deg in (-10.0, -5.0, 0.0, 3.0):
            sol = pj.bemt.solve(base, v_inf=0.0, omega=omega, pitch=np.deg2rad(collective_deg), iterations=40)
            fms.append(float(figure_of_merit(sol.thrust, sol.power, RHO, np.pi * R**2)))
    print(f"baseline blade hover FM over the grid: {min(fms):.4f}..{max(fms):.4f}")
    assert all(0.0 < fm < ideal for fm in fms)


def test_figure_of_merit_and_tip_mach_formulas():
    """FM = T^1.5 / (sqrt(2 rho A) P) at a hand-computed point, 0 for no thrust; helical tip
    Mach of the study's cruise (Omega R = 223.4 m/s, V = 37.43 m/s: 0.666)."""
    t, p, area = 100.0, 2000.0, np.pi * R**2
    assert float(figure_of_merit(t, p, RHO, area)) == pytest.approx(1000.0 / (np.sqrt(2 * RHO * area) * 2000.0))
    assert float(figure_of_merit(-1.0, p, RHO, area)) == 0.0
    assert float(helical_tip_mach(733.038, 37.43234, R, 340.294)) == pytest.approx(
        np.hypot(733.038 * R, 37.43234) / 340.294)
    assert float(helical_tip_mach(733.038, 37.43234, R, 340.294)) == pytest.approx(0.6657, abs=1e-4)


@pytest.mark.parametrize("root_finder", ["jax", "native"])
def test_negative_pitch_in_hover_pushes_air_up_and_still_takes_power(root_finder):
    """At negative local pitch in hover (baseline blade, 6390 rpm, collective -20 and -30 deg:
    the outer stations' theta < 0) CCBlade.jl searches Q2 = [-pi/2, 0) first: the flow goes up
    through those stations, the thrust reverses, and the shaft still supplies power (still air
    gives none: P > 0), within momentum theory's bound |T|^1.5 / (sqrt(2 rho A) P) < 1. (A
    swapped hover search order once took roots near phi = 180 deg there: T > 0 at P < 0.)"""
    from proprotor_jax.bemt import native

    if root_finder == "native" and not native.available():
        pytest.skip(f"native root finder: {native.unavailable_reason()}")
    base = pj.rotor_from_design(pj.baseline_design())
    omega = 6390.0 * np.pi / 30
    for collective_deg in (-20.0, -30.0):
        pitch = np.deg2rad(collective_deg)
        sol = pj.bemt.solve(base, v_inf=0.0, omega=omega, pitch=pitch, root_finder=root_finder)
        theta = np.asarray(base.twist) + pitch
        phi = np.asarray(sol.phi)
        bound = abs(float(sol.thrust)) ** 1.5 / (np.sqrt(2 * RHO * np.pi * R**2) * float(sol.power))
        print(f"collective {collective_deg}: thrust {float(sol.thrust):.1f} N, power {float(sol.power):.0f} W, "
              f"phi {np.rad2deg(phi.min()):.1f}..{np.rad2deg(phi.max()):.1f} deg, |T|^1.5/(sqrt(2 rho A) P) {bound:.3f}")
        assert bool(np.all(sol.converged))
        assert np.all(np.abs(phi) < np.pi / 2)  # no swirl in hover: the blade's own speed leads
        assert np.all(phi[theta < 0] < 0)
        assert float(sol.thrust) < 0 and float(sol.power) > 0
        assert 0 < bound < 1
