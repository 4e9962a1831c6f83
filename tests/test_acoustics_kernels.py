"""Acoustics building blocks: advanced time, F1A kernel vs F1, frames, load derivatives,
combination (reference: ../shared/reference/acoustics/unit_cases)."""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import proprotor_jax as pj
from proprotor_jax import acoustics as ac
from proprotor_jax.acoustics.f1a import f1_thickness_and_loading_integrands

# budget: ~20 s on 2 cores (mostly compile); heavy pieces are jitted so eager dispatch stays cheap
_f1a = jax.jit(ac.f1a)
_combine = jax.jit(ac.combine, static_argnums=(4, 5))
_fd = jax.jit(ac.finite_difference_derivative)
_resample = jax.jit(pj.acoustics.resample_periodic_loads, static_argnums=(4,))
_sources = jax.jit(ac.rotor_source_elements, static_argnames=("sense",))


def _case(reference_dir, name):
    return json.loads((reference_dir / "acoustics" / "unit_cases" / name).read_text())


# --- advanced time --------------------------------------------------------------------------

def test_advanced_time_both_observers(reference_dir):
    d = _case(reference_dir, "adv_time_cases.json")
    se = d["source_element"]
    tau, y, c0 = se["tau_s"], jnp.asarray(se["y_m"]), se["c0_m_s"]
    stat, mov = d["cases"]
    t_s = float(ac.StationaryObserver(stat["x_m"]).advanced_time(tau, y, c0))
    obs = ac.ConstantVelocityObserver(mov["x0_m"], mov["v_m_s"], mov["t0_s"])
    t_m = float(obs.advanced_time(tau, y, c0))
    e_s = abs(t_s - stat["expected_t_s"]) / stat["expected_t_s"]
    e_m = abs(t_m - mov["expected_t_s"]) / mov["expected_t_s"]
    print(f"advanced time rel. errors: stationary {e_s:.2e}, constant velocity {e_m:.2e}")
    assert e_s < 1e-12 and e_m < 1e-12
    # and it is a root of the reception equation |x(t) - y| = c0 (t - tau)
    res = np.linalg.norm(np.asarray(obs.position(t_m)) - np.asarray(y)) - c0 * (t_m - tau)
    assert abs(res) < 1e-12


def test_doppler_factor_cases(reference_dir):
    d = _case(reference_dir, "doppler_factor_cases.json")
    c = d["cases"][1]
    c0 = c["c0"]
    for m in np.arange(-0.9, 0.95, 0.1):
        v = jnp.array([0.0, 0.0, m * c0])
        obs = ac.StationaryObserver(c["x_obs"])
        y = jnp.asarray(c["y0"])
        t = obs.advanced_time(0.0, y, c0)
        val = ac.doppler_factor(v, jnp.zeros(3), y, 0.0, obs, t, c0)
        assert abs(float(val) - 1.0 / (1.0 - m)) < 1e-12
    c = d["cases"][2]
    for mo, ms in ((0.1, 0.3), (-0.2, 0.5), (0.4, -0.6)):
        vo, vs = jnp.array([0, 0, mo * c0]), jnp.array([0, 0, ms * c0])
        obs = ac.ConstantVelocityObserver(c["x_obs"], vo, c["t_obs"])
        y = jnp.asarray(c["y0"])
        t = obs.advanced_time(c["tau"], y, c0)
        val = ac.doppler_factor(vs, vo, y, c["tau"], obs, t, c0)
        assert abs(float(val) - (1 - mo) / (1 - ms)) < 1e-12
    # invariance under a rigid rotation + translation of source and observer
    rng = np.random.default_rng(0)
    a = np.deg2rad([3.0, 4.0, 5.0])
    rx = np.array([[1, 0, 0], [0, np.cos(a[0]), -np.sin(a[0])], [0, np.sin(a[0]), np.cos(a[0])]])
    ry = np.array([[np.cos(a[1]), 0, np.sin(a[1])], [0, 1, 0], [-np.sin(a[1]), 0, np.cos(a[1])]])
    rz = np.array([[np.cos(a[2]), -np.sin(a[2]), 0], [np.sin(a[2]), np.cos(a[2]), 0], [0, 0, 1]])
    rot = rz @ ry @ rx
    x, y, vo, vs = (rng.normal(size=3) * s for s in (10.0, 1.0, 30.0, 50.0))
    def dop(rm, shift):
        obs = ac.ConstantVelocityObserver(rm @ x + shift, rm @ vo, 0.0)
        yy = jnp.asarray(rm @ y + shift)
        t = obs.advanced_time(0.0, yy, 343.0)
        return float(ac.doppler_factor(jnp.asarray(rm @ vs), jnp.asarray(rm @ vo), yy, 0.0, obs, t, 343.0))
    assert abs(dop(rot, np.array([2.0, 3.0, 4.0])) - dop(np.eye(3), np.zeros(3))) < 1e-13


# --- compact F1A vs compact F1 (observer-time finite differences) ---------------------------

def test_f1a_matches_f1_at_second_order(reference_dir):
    d = _case(reference_dir, "f1a_vs_f1_single_element.json")["inputs"]
    rho0, c0, r, dr, area = d["rho0_kg_m3"], d["c0_m_s"], d["radius_m"], d["dr_m"], d["area_m2"]
    w, fn, fc = d["omega_rad_s"], d["fn_N_m"], d["fc_N_m"]
    x = np.array([0.0, 0.0, 30.48])

    def y_of(tau):
        return np.array([0.0, r * np.cos(w * tau), r * np.sin(w * tau)])

    def retarded(t):  # Newton on t = tau + |x - y(tau)|/c0
        tau = t - np.linalg.norm(x) / c0
        for _ in range(50):
            rv = x - y_of(tau)
            rr = np.linalg.norm(rv)
            y1 = np.array([0.0, -r * w * np.sin(w * tau), r * w * np.cos(w * tau)])
            g = tau + rr / c0 - t
            dg = 1.0 - np.dot(rv, y1) / (rr * c0)
            step = g / dg
            tau -= step
            if abs(step) < 1e-17:
                break
        return tau

    def elements(tau):
        return ac.rotor_source_elements(
            jnp.array([r]), jnp.array([dr]), jnp.array([area]), jnp.array([[-fn, 0.0, fc]]), w,
            jnp.array([tau]), jnp.array([0.0]), sense=1)

    def f1_integrands(t):
        tau = retarded(t)
        se = elements(tau)
        return np.array([float(v.squeeze()) for v in f1_thickness_and_loading_integrands(
            se.y0, se.y1, se.f0, se.dr, se.area, jnp.asarray(x), rho0, c0)])

    tau0 = retarded(0.0)
    t_obs, p_t, p_l, _ = ac.f1a(elements(tau0), ac.StationaryObserver(x), rho0, c0)
    assert abs(float(t_obs.squeeze())) < 1e-14
    p_t, p_l = float(p_t.squeeze()), float(p_l.squeeze())
    g0 = f1_integrands(0.0)
    h0 = (60.0 / 2200.0) * 0.5**4
    hs = h0 * 0.5 ** np.arange(7)
    err_t, err_l = [], []
    for h in hs:
        gm, gp = f1_integrands(-h), f1_integrands(h)
        fd_t = (gm[0] - 2 * g0[0] + gp[0]) / h**2
        fd_l = (gp[1] - gm[1]) / (2 * h) + g0[2]
        err_t.append(abs(fd_t - p_t))
        err_l.append(abs(fd_l - p_l))
    s_t = np.polyfit(np.log(hs), np.log(err_t), 1)[0]
    s_l = np.polyfit(np.log(hs), np.log(err_l), 1)[0]
    print(f"F1A: p_T = {p_t:.12e} Pa, p_L = {p_l:.12e} Pa; F1-FD slopes: thickness {s_t:.4f}, "
          f"loading {s_l:.4f}")
    for h, et, el in zip(hs, err_t, err_l):
        print(f"  h = {h:.3e} s: |err_T| = {et:.3e}, |err_L| = {el:.3e}")
    assert abs(s_t - 2.0) < 0.1 and abs(s_l - 2.0) < 0.1
    # the independent re-implementation's kernel values
    ref = _case(reference_dir, "f1a_vs_f1_single_element.json")["reimplementation_values"]
    assert abs(tau0 - ref["tau_ret_for_t0_s"]) < 1e-14
    assert abs(p_t - ref["p_thickness_F1A_Pa"]) < 1e-10 * abs(ref["p_thickness_F1A_Pa"])
    assert abs(p_l - ref["p_loading_F1A_Pa"]) < 1e-10 * abs(ref["p_loading_F1A_Pa"])


# --- frames: the independent re-implementation's per-source snapshot -----------------------

AA_AXIS_MAP = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # cols: x->z, y->y, z->-x


def _crotor(reference_dir, irpm):
    g = json.loads((reference_dir / "acoustics" / "crotor_ccblade" / "geometry.json").read_text())
    from conftest import read_csv
    c = read_csv(reference_dir / "acoustics" / "crotor_ccblade" / f"ccblade_omega{irpm:02d}.csv")
    rotor = pj.Rotor(g["radii_m"], g["chord_m"], np.zeros(len(g["radii_m"])), g["Rhub_m"], g["Rtip_m"],
                     g["num_blades"])
    return rotor, c


def _problem_to_aa(v):
    """Problem rotor frame (x downstream axis, rotation about -x) -> AcousticAnalogies' global
    frame of the ANOPP2 cases (flight +z, rotation about +z): (x, y, z)_AA = (z, y, -x)_p."""
    v = np.asarray(v)
    return np.stack([v[..., 2], v[..., 1], -v[..., 0]], axis=-1)


@pytest.mark.parametrize("frame", ["aa_global", "problem"])
def test_source_snapshot_term_by_term(reference_dir, frame):
    snap = _case(reference_dir, "reimpl_source_snapshot_2200rpm.json")
    rotor, c = _crotor(reference_dir, 11)
    omega = snap["omega_rad_s"]
    bpp = 2 * np.pi / omega / 2
    tau = np.arange(256) * (5 * bpp / 255)
    dr = rotor.segment_lengths()
    area = 0.064 * rotor.chord**2
    az = jnp.array([0.0, np.pi])
    if frame == "aa_global":
        loads = ac.fluid_loads_from_blade_loads(c["Np"], c["Tp"], thrust_direction_x=1.0)
        se = _sources(rotor.radii, dr, area, loads, omega, jnp.asarray(tau), az, sense=1,
                      hub_velocity=jnp.array([0.0, 0.0, 5.0]), axis_map=jnp.asarray(AA_AXIS_MAP))
        conv = np.asarray
    else:  # the convention steady_rotor_noise uses, mapped to the AA frame afterwards
        loads = ac.fluid_loads_from_blade_loads(c["Np"], c["Tp"], thrust_direction_x=-1.0)
        se = _sources(rotor.radii, dr, area, loads, omega, jnp.asarray(tau), az, sense=-1,
                      hub_velocity=jnp.array([-5.0, 0.0, 0.0]))
        conv = _problem_to_aa
    worst = {}
    for case in snap["cases"]:
        i, j, k = case["i_time"], case["j_radial"], case["k_blade"]
        assert abs(tau[i] - case["tau_s"]) < 1e-15
        ob = case["observer"]
        x0 = np.asarray(ob["x_obs_at_t0"])
        if frame == "problem":
            x0 = np.array([-x0[2], x0[1], x0[0]])  # AA -> problem
            v = np.array([-float(ob["v_obs"][2]), 0.0, 0.0])  # AA +z flight = problem -x
        else:
            v = np.asarray(ob["v_obs"], dtype=float)
        obs = ac.StationaryObserver(x0) if ob["stationary"] else ac.ConstantVelocityObserver(x0, v, ob["t0_obs"])
        t, pt, pl, _ = _f1a(se, obs, snap["rho_kg_m3"], snap["c0_m_s"])
        for name in ("y0", "y1", "y2", "y3", "f0", "f1"):
            ours = conv(getattr(se, name)[i, k, j])
            ref = np.asarray(case[name])
            scale = max(np.max(np.abs(ref)), 1e-30)
            worst[name] = max(worst.get(name, 0.0), float(np.max(np.abs(ours - ref)) / scale))
        for name, ours, ref in (("t_obs", t[i, k, j], case["t_obs_s"]),
                                ("p_thickness", pt[i, k, j], case["p_thickness_Pa"]),
                                ("p_loading", pl[i, k, j], case["p_loading_Pa"])):
            worst[name] = max(worst.get(name, 0.0), abs(float(ours) - ref) / abs(ref))
    print(f"snapshot ({frame} frame) max relative differences: "
          + ", ".join(f"{k}={v:.1e}" for k, v in worst.items()))
    assert max(worst.values()) < 1e-10


# --- frame and constructor cases -------------------------------------------------------------

def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_theta_rotation_invariance(reference_dir):
    d = _case(reference_dir, "frame_and_constructor_cases.json")["cases"][0]
    ref = d["theta0_source"]
    for th in np.deg2rad(d["thetas_deg"]):
        se = ac.rotor_source_elements(jnp.array([2.0]), jnp.array([0.1]), jnp.array([0.2]),
                                      jnp.array([[2.0, 3.0, 4.0]]), 0.0, jnp.array([0.1]),
                                      jnp.array([th]), sense=1)
        back = _rot_x(-th)
        for name, key in (("y0", "y0"), ("f0", "f0"), ("y1", "y1"), ("y2", "y2"), ("y3", "y3"), ("f1", "f1")):
            got = back @ np.asarray(getattr(se, name)[0, 0, 0])
            np.testing.assert_allclose(got, ref[key], atol=1e-14)


def test_ccblade_style_helper_equivalence(reference_dir):
    """steady_rotor_noise (problem frame) == a manual AA-style construction (rotation about +z,
    flight +z) of the same ANOPP2 rotor: the frame change must not change the pressure."""
    from test_acoustics_reference import ANOPP2_KW  # same discretization: shares its compile

    rotor, c = _crotor(reference_dir, 11)
    omega = float(c["omega_rad_s"][0])
    air = pj.Atmosphere(1.226, 340.0)
    nt, srev = ANOPP2_KW["num_src_times"], ANOPP2_KW["src_revolutions"]
    no, orev = ANOPP2_KW["num_obs_times"], ANOPP2_KW["obs_revolutions"]
    x_aa = np.array([21.0, 3.0, -20.0])
    x_p = np.array([-x_aa[2], x_aa[1], x_aa[0]])
    tau = jnp.arange(nt) * (srev * 2 * np.pi / omega / (nt - 1))
    loads = ac.fluid_loads_from_blade_loads(c["Np"], c["Tp"], thrust_direction_x=1.0)
    se = _sources(rotor.radii, rotor.segment_lengths(), 0.064 * rotor.chord**2, loads,
                  omega, tau, jnp.array([0.0, np.pi]), sense=1,
                  hub_velocity=jnp.array([0.0, 0.0, 5.0]), axis_map=jnp.asarray(AA_AXIS_MAP))
    for moves in (False, True):
        h = ac.steady_rotor_noise(rotor, c["Np"], c["Tp"], omega, 5.0, x_p, moves, air, 0.064, **ANOPP2_KW)
        # the same observer class for both (v = 0 is a stationary observer) keeps one compile
        obs = ac.ConstantVelocityObserver(x_aa, (0.0, 0.0, 5.0 if moves else 0.0))
        t, pt, pl, _ = _f1a(se, obs, 1.226, 340.0)
        tc, ptc, plc, _ = _combine(t, pt, pl, orev * 2 * np.pi / omega, no, "akima")
        np.testing.assert_allclose(h.t, tc, rtol=1e-13)
        np.testing.assert_allclose(h.p_thickness, ptc, rtol=1e-9, atol=1e-11 * np.ptp(ptc))
        np.testing.assert_allclose(h.p_loading, plc, rtol=1e-9, atol=1e-11 * np.ptp(plc))


# --- loading time derivatives ----------------------------------------------------------------

def test_finite_difference_load_derivative_second_order(reference_dir):
    d = _case(reference_dir, "loading_time_derivative_case.json")
    T = d["test_functions"]["T"]
    r = 0.5 * (np.linspace(1, 2, 5)[1:] + np.linspace(1, 2, 5)[:-1])
    b = np.array(d["test_functions"]["b"], dtype=float)

    def fn(t):
        a = 2 * np.pi / T * t[:, None, None] * r[None, :, None] * b[None, None, :]
        return 0.2 * np.sin(a + 0.1 * np.pi) + 0.3 * np.cos(2 * a + 0.2 * np.pi), \
            (0.2 * np.cos(a + 0.1 * np.pi) - 0.6 * np.sin(2 * a + 0.2 * np.pi)) * (a / np.maximum(t[:, None, None], 1e-300))

    errs, ns = [], np.arange(120, 151, 10)
    for n in ns:
        t = 0.3 + np.arange(n) * T / n
        f, df = fn(t)
        got = np.asarray(_fd(jnp.asarray(f), jnp.asarray(t)))
        errs.append(np.sqrt(np.mean((got - df) ** 2)))
    slope = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    # non-uniform steps: still second order
    errs_nu, ns_nu = [], np.array([200, 400, 800])
    for n in ns_nu:
        s = np.arange(n) / n
        t = 0.3 + T * (s + 0.05 * np.sin(2 * np.pi * s))
        f, df = fn(t)
        got = np.asarray(_fd(jnp.asarray(f), jnp.asarray(t)))
        errs_nu.append(np.sqrt(np.mean((got - df) ** 2)))
    slope_nu = -np.polyfit(np.log(ns_nu), np.log(errs_nu), 1)[0]
    print(f"FD load derivative: L2 slope {slope:.4f} (errors {errs}), non-uniform slope {slope_nu:.4f}")
    assert abs(slope - 2.0) < 0.02
    assert abs(slope_nu - 2.0) < 0.1


def test_periodic_resampling_fourier_exact_and_akima_converges():
    rng = np.random.default_rng(1)
    coef = rng.normal(size=(2, 9))  # harmonics 1..9: band-limited below 20/2

    def sig(th):
        k = np.arange(1, 10)
        return coef[0] @ np.cos(np.outer(k, th)) + coef[1] @ np.sin(np.outer(k, th)) + 0.7

    def dsig(th):
        k = np.arange(1, 10)
        return (-coef[0] * k) @ np.sin(np.outer(k, th)) + (coef[1] * k) @ np.cos(np.outer(k, th))

    omega = 733.0
    tau = jnp.linspace(0.0, 2 * 2 * np.pi / omega, 97)
    th_q = omega * np.asarray(tau) - 0.3
    samples = sig(0.0 + 2 * np.pi * np.arange(20) / 20)
    f, df = _resample(jnp.asarray(samples), omega, tau, 0.3, "fourier")
    e_f = np.max(np.abs(np.asarray(f) - sig(th_q)))
    e_df = np.max(np.abs(np.asarray(df) - omega * dsig(th_q))) / omega
    errs = []
    for N in (40, 80, 160):
        s = sig(2 * np.pi * np.arange(N) / N)
        fa, dfa = _resample(jnp.asarray(s), omega, tau, 0.3, "akima")
        errs.append(np.max(np.abs(np.asarray(fa) - sig(th_q))))
    print(f"Fourier re-sampling (20 samples, harmonics <= 9): value err {e_f:.1e}, derivative err "
          f"{e_df:.1e}; periodic Akima errors N=40,80,160: {errs}")
    assert e_f < 1e-12 and e_df < 1e-11
    assert errs[2] < errs[1] < errs[0]


# --- combination ---------------------------------------------------------------------------

@pytest.mark.parametrize("method", ["akima", "linear"])
def test_combine_case(reference_dir, method):
    fa = lambda t: np.sin(2 * np.pi * t) + 0.2 * np.cos(4 * np.pi * (t - 0.1))  # noqa: E731
    fb = lambda t: np.cos(6 * np.pi * t) + 0.3 * np.sin(8 * np.pi * (t - 0.2))  # noqa: E731
    dt = 0.01
    t1 = np.linspace(0, 1, 101)
    t1 = t1 + 0.49 * dt * np.cos(2 * np.pi * t1)
    t2 = np.linspace(0.1, 1.1, 101)
    t2 = t2 + 0.45 * dt * np.cos(4 * np.pi * t2)
    ts = jnp.asarray(np.stack([t1, t2], axis=1))
    pm = jnp.asarray(np.stack([fa(t1), fb(t2)], axis=1))
    pd = jnp.asarray(np.stack([2 * fa(t1), 3 * fb(t2)], axis=1))
    tc, pmc, pdc, margin = _combine(ts, pm, pd, 0.5, 51, method)
    offset = float(tc[0]) - max(t1[0], t2[0])
    exact_t = max(t1[0], t2[0]) + np.arange(51) * 0.5 / 51
    em = np.max(np.abs(np.asarray(pmc) - (fa(exact_t) + fb(exact_t)))) / np.ptp(fa(exact_t) + fb(exact_t))
    ed = np.max(np.abs(np.asarray(pdc) - (2 * fa(exact_t) + 3 * fb(exact_t)))) / np.ptp(2 * fa(exact_t) + 3 * fb(exact_t))
    # against the exact functions on our own (KS-start) grid: interpolation error alone
    em_own = np.max(np.abs(np.asarray(pmc) - (fa(np.asarray(tc)) + fb(np.asarray(tc))))) / np.ptp(fa(exact_t) + fb(exact_t))
    print(f"combine ({method}): KS start offset {offset:.4e} s, err p_m {em:.2e}, p_d {ed:.2e}, "
          f"own-grid p_m {em_own:.2e}, window margin {float(margin):.3e} s")
    assert abs(offset - 5.092e-5) < 1e-8
    assert em < 0.01 and ed < 0.01
    assert float(margin) > 0


def test_combine_flags_extrapolation():
    t = jnp.linspace(0.0, 1.0, 50)[:, None] + jnp.array([0.0, 0.5])[None, :]
    p = jnp.sin(t)
    _, _, _, margin = _combine(t, p, p, 0.9, 32, "akima")
    assert float(margin) < 0  # the 0.9 s window does not fit in the 0.5 s overlap
