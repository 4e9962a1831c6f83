"""BEMT against the CCBlade.jl reference cases T1-T5 (../shared/reference/bemt) and the
correction unit checks. Tolerances: docs/validation.md. Budget: ~30 s (compiles included)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import read_csv

import proprotor_jax as pj
from proprotor_jax import bemt

RPM_TO_OMEGA = np.pi / 30.0


def analytic_polar(cl_fun, cd_fun, n=181):
    """A Polar tabulating analytic cl(alpha), cd(alpha) on a uniform grid over +-2 pi.

    Akima on a uniform grid reproduces polynomials up to degree 2 exactly (its knot slopes are
    then the exact derivatives), so the tables equal the reference's analytic functions to
    round-off for the linear / quadratic polars of T1-T3.
    """
    alpha = np.linspace(-2 * np.pi, 2 * np.pi, n)
    cl = cl_fun(alpha)
    return pj.Polar(alpha, cl, cd_fun(alpha, cl))


# ---------------------------------------------------------------------------- T1
def test_t1_ingram_turbine(reference_dir):
    geo = read_csv(reference_dir / "bemt/tests/t1_ingram_turbine_geometry.csv")
    exp = read_csv(reference_dir / "bemt/tests/t1_ingram_turbine_expected.csv")
    polar = analytic_polar(lambda a: 0.084 * np.rad2deg(a), lambda a, cl: 0.0 * a)
    rotor = pj.Rotor(geo["r_m"], geo["chord_m"], np.deg2rad(geo["theta_deg"]), 0.01, 500.0, 3,
                     polar=polar)
    v_inf, tsr = 7.0, 8.0
    omega = tsr * v_inf / 5.0  # the real tip radius; R_tip = 500 only removes the tip loss
    sol = bemt.solve(rotor, v_inf, omega, pj.Atmosphere(density=1.0), turbine=True)
    idx = (exp["station"] - 1).astype(int)
    beta = 90.0 - np.rad2deg(np.asarray(sol.phi))[idx]
    err_a = np.max(np.abs(np.asarray(sol.a)[idx] - exp["a"]))
    err_ap = np.max(np.abs(np.asarray(sol.ap)[idx] - exp["ap"]))
    err_beta = np.max(np.abs(beta - exp["beta_deg"]))
    print(f"T1 max errors: a {err_a:.2e}, a' {err_ap:.2e}, beta {err_beta:.2e} deg")
    assert bool(np.all(sol.converged))
    assert err_a <= 1e-4 and err_ap <= 1e-4 and err_beta <= 1e-3


# ---------------------------------------------------------------------------- T2 / T3
def _a4s_rotor(polar, theta_shift=0.0):
    r = np.linspace(0.08, 0.8, 11)
    theta = np.arctan(1.0 / (2 * np.pi * r)) + theta_shift
    # hub 1e-6 and tip 100 m remove the Prandtl losses, as in the reference
    return pj.Rotor(r, np.full(11, 0.10), theta, 1e-6, 100.0, 2, polar=polar)


def _rectangle(rotor, sol):
    """The reference's rectangle rule: T = B sum Np dr, Q = B sum r Tp dr, dr = r2 - r1."""
    r = np.asarray(rotor.radii)
    dr = r[1] - r[0]
    return (2 * jnp.sum(sol.Np * dr, axis=-1), 2 * jnp.sum(r * sol.Tp * dr, axis=-1))


_A4S_CD = lambda a, cl: 0.008 - 0.003 * cl + 0.01 * cl**2  # noqa: E731
AIR_A4S = pj.Atmosphere(density=1.225)


def _sweep(rotor, speeds, omega):
    """Solutions at several speeds, stacked (eager calls share one compiled solver core)."""
    sols = [bemt.solve(rotor, float(v), omega, AIR_A4S) for v in np.asarray(speeds)]
    return jax.tree_util.tree_map(lambda *x: jnp.stack(x), *sols)


def test_t2_a4s_propeller(reference_dir):
    data = read_csv(reference_dir / "bemt/tests/t2_a4s_prop_TQ_vs_V.csv")
    rotor = _a4s_rotor(analytic_polar(lambda a: 6.2 * a, _A4S_CD))
    omega = 2100 * RPM_TO_OMEGA
    sols = _sweep(rotor, jnp.asarray(data["Vinf_mps"]), omega)
    T, Q = _rectangle(rotor, sols)
    err_t = np.max(np.abs(np.asarray(T) - data["T_N"]))
    err_q = np.max(np.abs(np.asarray(Q) - data["Q_Nm"]))
    # point check at V = 20 m/s, nondimensionalized with D = 1.6 m
    i = int(np.argmin(np.abs(data["Vinf_mps"] - 20.0)))
    n, d, v = omega / (2 * np.pi), 1.6, 20.0
    ct = float(T[i]) / (1.225 * n**2 * d**4)
    cq = float(Q[i]) / (1.225 * n**2 * d**5)
    eta = float(T[i]) * v / (float(Q[i]) * omega)
    e_ct, e_cq = abs(ct - 0.056110238632657), abs(cq - 0.004337202960642)
    e_eta = abs(eta - 0.735350632777002)
    print(f"T2 max errors: T {err_t:.2e} N, Q {err_q:.2e} N m; V=20: CT {e_ct:.2e}, "
          f"CQ {e_cq:.2e}, eta {e_eta:.2e}")
    assert bool(np.all(sols.converged))
    assert err_t <= 1e-2 and err_q <= 2e-3
    assert e_ct <= 1e-7 and e_cq <= 1e-8 and e_eta <= 1e-6


def test_t3_cambered(reference_dir):
    a0 = np.deg2rad(-3.0)
    polar = analytic_polar(lambda a: 6.2 * (a - a0), _A4S_CD)
    omega = 2100 * RPM_TO_OMEGA
    speeds = jnp.asarray([5.0])
    rotor = _a4s_rotor(polar)
    sol = _sweep(rotor, speeds, omega)  # same shapes and options as T2: no new compile
    T, Q = (float(x[0]) for x in _rectangle(rotor, sol))
    expected = dict(Np=427.3902632382494, Tp=122.38414345762305, a=2.2845512476210943,
                    ap=0.05024950801920044, u=11.422756238105471, v=3.2709314141649575,
                    phi=0.2596455971546484, alpha=0.23369406105568025, W=63.96697566502531,
                    cl=1.773534419416163, cd=0.03413364011028978, cn=1.7053239640124302,
                    ct=0.48832327407767123, F=1.0, G=1.0)
    rel = {k: abs(float(getattr(sol, k)[0, 3]) - v) / abs(v) for k, v in expected.items()}
    rel["T"] = abs(T - 1223.0506862888788) / 1223.0506862888788
    rel["Q"] = abs(Q - 113.79919472569034) / 113.79919472569034
    worst = max(rel, key=rel.get)
    print(f"T3 max relative error {rel[worst]:.2e} ({worst})")
    assert all(e <= 1e-8 for e in rel.values()), rel
    # consistency: theta shifted by -3 deg gives T2 at V = 5
    shifted = _a4s_rotor(polar, theta_shift=a0)
    T5, Q5 = (float(x[0]) for x in _rectangle(shifted, _sweep(shifted, speeds, omega)))
    print(f"T3 shifted-twist check: T {abs(T5 - 962.407923825140):.2e} N, "
          f"Q {abs(Q5 - 81.3015017103876):.2e} N m")
    assert abs(T5 - 962.407923825140) <= 1e-3 and abs(Q5 - 81.3015017103876) <= 1e-4


# ---------------------------------------------------------------------------- T4
def test_t4_nrel5mw(reference_dir):
    base = reference_dir / "bemt"
    geo = read_csv(base / "tests/t4_nrel5mw_geometry.csv")
    cache = {}
    polars = tuple(cache.setdefault(f, pj.Polar.from_file(base / f, angle_unit="deg"))
                   for f in geo["airfoil_file"])
    precone = np.deg2rad(2.5)
    rotor = pj.Rotor(geo["r_m"], geo["chord_m"], np.deg2rad(geo["theta_deg"]), 1.5, 63.0, 3,
                     polar=polars, precone=precone)
    air = pj.Atmosphere(density=1.225)
    v_hub, rotor_r = 10.0, 63.0 * np.cos(precone)
    cp_ref = read_csv(base / "tests/t4_nrel5mw_cpct_vs_tsr.csv")
    loads_ref = read_csv(base / "tests/t4_nrel5mw_loads_V10_tsr7p55.csv")
    # one batch: 20 tsr x 4 azimuths for CP/CT, plus the loads point (tsr 7.55, azimuth 0)
    tsr = np.concatenate([np.repeat(cp_ref["tsr"], 4), [7.55]])
    azimuth = np.deg2rad(np.concatenate([np.tile([0.0, 90.0, 180.0, 270.0], 20), [0.0]]))
    omega = v_hub * tsr / rotor_r

    @jax.jit
    def run(rotor, omega, azimuth):
        def one(om, az):
            vx, vy = bemt.windturbine_inflow(rotor, v_hub, om, tilt=np.deg2rad(5.0), azimuth=az,
                                             hub_height=90.0, shear_exponent=0.2)
            return bemt.solve_inflow(rotor, vx, vy, air, omega=om, v_inf=v_hub, turbine=True)
        return jax.vmap(one)(omega, azimuth)

    sols = run(rotor, jnp.asarray(omega), jnp.asarray(azimuth))
    assert bool(np.all(sols.converged))
    err_np = np.max(np.abs(np.asarray(sols.Np[-1]) / 1e3 - loads_ref["Np_kN_per_m"]))
    err_tp = np.max(np.abs(np.asarray(sols.Tp[-1]) / 1e3 - loads_ref["Tp_kN_per_m"]))
    T = np.asarray(sols.thrust[:-1]).reshape(20, 4).mean(axis=1)
    Q = np.asarray(sols.torque[:-1]).reshape(20, 4).mean(axis=1)
    cp, ct, _ = bemt.windturbine_coefficients(T, Q, v_hub, omega[:-1:4], 1.225, rotor)
    err_cp = np.max(np.abs(np.asarray(cp) - cp_ref["CP"]))
    err_ct = np.max(np.abs(np.asarray(ct) - cp_ref["CT"]))
    print(f"T4 max errors: Np {err_np:.2e} kN/m, Tp {err_tp:.2e} kN/m, CP {err_cp:.2e}, "
          f"CT {err_ct:.2e}")
    assert max(err_np, err_tp, err_cp, err_ct) <= 1e-3


# ---------------------------------------------------------------------------- T5
def test_t5_prop3in(reference_dir):
    base = reference_dir / "bemt"
    geo = read_csv(base / "tests/t5_prop3in_geometry.csv")
    polar = pj.Polar.from_file(base / "airfoils/nrel5mw/NACA64_A17.dat", angle_unit="deg")
    rotor = pj.Rotor(geo["r_m"], geo["chord_m"], np.deg2rad(geo["theta_deg"]), 0.0254 * 0.5,
                     0.0254 * 3.0, 2, polar=polar)
    loads = read_csv(base / "tests/t5_prop3in_loads_V10_8000rpm.csv")
    curve = read_csv(base / "tests/t5_prop3in_CT_CP_eta_vs_J.csv")
    omega = 8000 * RPM_TO_OMEGA
    n, d = omega / (2 * np.pi), 2 * 0.0254 * 3.0
    speeds = jnp.asarray(np.concatenate([[10.0], curve["J"] * n * d]))
    sols = _sweep(rotor, speeds, omega)
    assert bool(np.all(sols.converged))
    errs = {
        "Np": np.max(np.abs(np.asarray(sols.Np[0]) - loads["Np_N_per_m"])),
        "Tp": np.max(np.abs(np.asarray(sols.Tp[0]) - loads["Tp_N_per_m"])),
        "u/V": np.max(np.abs(np.asarray(sols.u[0]) / 10.0 - loads["u_over_Vinf"])),
        "v/V": np.max(np.abs(np.asarray(sols.v[0]) / 10.0 - loads["v_over_Vinf"])),
        "CT": np.max(np.abs(np.asarray(sols.CT[1:]) - curve["CT"])),
        "CP": np.max(np.abs(np.asarray(sols.CP[1:]) - curve["CP"])),
        "eta": np.max(np.abs(np.asarray(sols.efficiency[1:]) - curve["eta"])),
        "J": np.max(np.abs(np.asarray(sols.J[1:]) - curve["J"])),
    }
    print("T5 max errors: " + ", ".join(f"{k} {v:.2e}" for k, v in errs.items()))
    assert all(v <= 1e-3 for v in errs.values()), errs


# ---------------------------------------------------------------------------- corrections
def test_prandtl_glauert_unit():
    cl, cd = bemt.prandtl_glauert(0.5, 0.001, 0.6)
    print(f"Prandtl-Glauert: cl error {abs(float(cl) - 0.625):.1e}")
    assert float(cl) == pytest.approx(0.625, abs=1e-12) and float(cd) == 0.001


def test_skin_friction_unit():
    corr = bemt.turbulent_skin_friction(1e6)
    _, cd_hi = bemt.skin_friction(0.5, 0.001, 2e6, corr)
    cl, cd_lo = bemt.skin_friction(0.5, 0.001, 0.5e6, corr)
    assert abs(float(cd_hi) - 0.000870551) <= 1e-6 and abs(float(cd_lo) - 0.001148698) <= 1e-6
    assert float(cl) == 0.5


def test_mach_correction_raises_thrust():
    """Prandtl-Glauert on the study's propeller raises thrust (about +8 %).
    (The correction is a value in the compiled solver: both calls share one compile.)"""
    rotor = pj.rotor_from_design(pj.baseline_design())
    base = bemt.solve(rotor, 37.432, 733.04)
    pg = bemt.solve(rotor, 37.432, 733.04, mach_correction=True)
    ratio = float(pg.thrust / base.thrust)
    print(f"thrust with / without Prandtl-Glauert: {ratio:.4f}")
    assert bool(np.all(pg.converged)) and 1.0 < ratio < 1.2
