"""BEMT input validation, flags and special paths: bad input -> ValueError naming the argument,
no bracket -> converged False with finite loads, hover and parked rotor (momentum balance),
no retracing. Budget: ~20 s."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

import proprotor_jax as pj
from proprotor_jax import bemt
from proprotor_jax.bemt import solver

BASE = pj.rotor_from_design(pj.baseline_design())
V_INF, OMEGA = 37.432, 733.04


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(v_inf=float("nan")), "v_inf"),
        (dict(v_inf=jnp.ones(3)), "v_inf"),
        (dict(omega=0.0), "omega"),
        (dict(omega=-100.0), "omega"),
        (dict(omega=float("inf")), "omega"),
        (dict(tip_loss="goldstein"), "tip_loss"),
        (dict(quadrature="simpson"), "quadrature"),
        (dict(turbine="yes"), "turbine"),
        (dict(bracket_points=1), "bracket_points"),
        (dict(reynolds_correction=3.0), "reynolds_correction"),
        (dict(omega=2000.0, mach_correction=True), "mach_correction"),
        (dict(air="sea level"), "air"),
        (dict(pitch=float("nan")), "pitch"),
    ],
)
def test_bad_input_raises(kwargs, name):
    args = dict(v_inf=V_INF, omega=OMEGA) | kwargs
    with pytest.raises(ValueError, match=name):
        bemt.solve(BASE, **args)


def test_bad_inflow_and_rotor():
    with pytest.raises(ValueError, match="vx"):
        bemt.solve_inflow(BASE, jnp.ones(5), jnp.ones(20), omega=OMEGA, v_inf=V_INF)
    with pytest.raises(ValueError, match="vy"):
        bemt.solve_inflow(BASE, jnp.ones(20), jnp.full(20, jnp.nan), omega=OMEGA, v_inf=V_INF)
    with pytest.raises(ValueError, match="rotor"):
        bemt.solve("rotor", V_INF, OMEGA)


def test_no_retrace_for_new_values():
    bemt.solve(BASE, V_INF, OMEGA)
    before = solver._TRACE_COUNT[0]
    for v, om in ((20.0, 700.0), (30.0, 650.0), (jnp.asarray(45.0), jnp.asarray(800.0))):
        bemt.solve(BASE, v, om, air=pj.Atmosphere(density=1.2))
    assert solver._TRACE_COUNT[0] == before


def test_hover_momentum_balance():
    """Hover (V = 0) uses the Vx = 0 residual; at the root, blade element and momentum agree:
    B Np = 4 pi r rho u^2 with the reported u (= u_raw sqrt(F))."""
    sol = bemt.solve(BASE, 0.0, OMEGA)
    r = np.asarray(BASE.radii)
    lhs = BASE.num_blades * np.asarray(sol.Np)
    rhs = 4 * np.pi * r * 1.225 * np.asarray(sol.u) ** 2
    err = np.max(np.abs(lhs - rhs)) / np.max(np.abs(lhs))
    print(f"hover momentum balance: max relative mismatch {err:.2e}, thrust {float(sol.thrust):.2f} N")
    assert bool(np.all(sol.converged)) and float(sol.thrust) > 0 and err < 1e-10
    assert float(sol.efficiency) == 0.0  # V = 0: no useful power
    # near the normal path's V -> 0 limit, but not equal: the Vx = 0 residual (CCBlade.jl's)
    # drops the swirl (a' = 0), the normal residual keeps tan(phi) = Vx (1 + a) / (Vy (1 - a'))
    near = bemt.solve(BASE, 1e-3, OMEGA)
    gap = abs(float(near.thrust - sol.thrust)) / float(sol.thrust)
    print(f"hover vs V = 1e-3 m/s thrust: {float(sol.thrust):.2f} vs {float(near.thrust):.2f} N")
    assert bool(np.all(near.converged)) and gap < 0.1


def test_parked_rotor_momentum_balance():
    """Parked rotor (Omega = 0, wind along the axis) uses the Vy = 0 residual; at the root the
    torque balance B Tp = 4 pi r rho Vx v holds with the reported v (= v_raw F)."""
    vx, vy = 10.0 * jnp.ones(20), jnp.zeros(20)
    sol = bemt.solve_inflow(BASE, vx, vy, omega=0.0, v_inf=10.0)
    r = np.asarray(BASE.radii)
    lhs = BASE.num_blades * np.asarray(sol.Tp)
    rhs = 4 * np.pi * r * 1.225 * 10.0 * np.asarray(sol.v)
    err = np.max(np.abs(lhs - rhs)) / np.max(np.abs(lhs))
    print(f"parked torque balance: max relative mismatch {err:.2e}")
    assert bool(np.all(sol.converged)) and err < 1e-10
    assert np.all(np.isfinite(np.asarray(sol.Np)))


def test_no_bracket_is_flagged():
    """A lift-free section in hover has no root away from phi = 0 (R = sign(phi) in every
    sampled quadrant): the stations are flagged, the loads stay finite."""
    base = BASE.polar  # same table shapes as the default polar: reuses the compiled solver
    shape = base.cl_table.shape
    polar = pj.Polar(base.alpha, np.zeros(shape), np.full(shape, 0.01),
                     reynolds=10 ** np.asarray(base.log10_reynolds), name=base.name)
    rotor = pj.Rotor(BASE.radii, BASE.chord, BASE.twist, BASE.hub_radius, BASE.tip_radius, 3,
                     polar=polar)
    sol = bemt.solve(rotor, 0.0, OMEGA)
    assert not bool(np.any(sol.converged))
    for name in ("thrust", "torque", "Np", "Tp", "phi", "W"):
        assert np.all(np.isfinite(np.asarray(getattr(sol, name))))
