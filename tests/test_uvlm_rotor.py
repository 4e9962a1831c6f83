"""UVLM rotor: symmetry, periodicity, BEMT comparison, rotor + wing, bad input, no retrace.

Coarse configurations (6-8 stations, 1-2 revolutions of 8-12 steps): about 90 s on 2 cores.
The paper-size baseline run is marked slow.
"""

import dataclasses

import equinox as eqx
import numpy as np
import pytest

import proprotor_jax as pj

V, OMEGA = 37.432, 733.04


def _rotor(n):
    return pj.rotor_from_design(pj.baseline_design(), num_stations=n)


@eqx.filter_jit
def _run(rotor, wing=None, corrections=None, **numerics):
    """A run at (V, OMEGA); ``numerics``: fields of :class:`pj.uvlm.LatticeNumerics`."""
    return pj.uvlm.simulate(rotor=rotor, wing=wing, v_inf=V, omega=OMEGA, corrections=corrections,
                            numerics=pj.uvlm.LatticeNumerics(**numerics))


def test_symmetry_equals_full_blade_set():
    r = _rotor(6)
    kw = dict(num_revolutions=1, steps_per_revolution=8, wake_chunks=1, initial_wake_revolutions=0.5)
    sym = _run(r, symmetry=True, **kw)
    full = _run(r, symmetry=False, **kw)
    np.testing.assert_allclose(np.asarray(sym.thrust), np.asarray(full.thrust), rtol=1e-10)
    np.testing.assert_allclose(np.asarray(sym.Np), np.asarray(full.Np), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(np.asarray(sym.Tp), np.asarray(full.Tp), rtol=1e-9, atol=1e-9)
    # every blade carries the same loads in axial flow; thrust = sum over blades of Np dr
    dr = np.asarray(r.segment_lengths())
    np.testing.assert_allclose(np.asarray(full.thrust), (np.asarray(full.Np) * dr).sum(axis=(1, 2)), rtol=1e-12)


@pytest.mark.skipif(not pj.uvlm.native.available(), reason="native kernel unavailable")
def test_native_kernel_run_equals_jax_kernel_run(monkeypatch):
    """The native kernel (one wake capacity, empty slots skipped at run time) and the JAX
    kernel (three chunked capacities, every slot summed) give the same free-wake runs: a rotor
    with its initial helix and an impulsively started wing (no initial wake), rotor + wing."""
    r = _rotor(6)
    rt = float(r.tip_radius)
    wing = pj.uvlm.Wing.rectangle(span=2 * rt, chord=0.919 * rt, incidence=np.deg2rad(5.0),
                                  tip_leading_edge=(rt / 4, 0.0, 0.0), side=-1, num_span=6, num_chord=2)
    kw = dict(num_revolutions=2, steps_per_revolution=6, initial_wake_revolutions=0.5)
    runs = {}
    for backend in ("native", "jax"):
        if backend == "jax":
            monkeypatch.setattr(pj.uvlm.native, "available", lambda: False)
        runs[backend] = (_run(r, **kw), _run(r, wing, **kw),
                         eqx.filter_jit(pj.uvlm.simulate)(
                             wing=wing, v_inf=10.0, numerics=pj.uvlm.LatticeNumerics(num_steps=9, dt=0.004)))
    for a, b in zip(runs["native"], runs["jax"]):
        for name in ("thrust", "torque", "Np", "wing_lift_coefficient", "wing_strip_force"):
            x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
            atol = 1e-12 * max(1.0, np.abs(y).max(initial=0.0))
            np.testing.assert_allclose(x, y, rtol=1e-10, atol=atol, err_msg=name)


def test_coarse_rotor_periodic_and_close_to_bemt():
    r = _rotor(8)
    sim = _run(r, num_revolutions=2, steps_per_revolution=12, wake_chunks=1)
    per = sim.periodicity()
    t, q = float(sim.mean_thrust_last_revolution), float(sim.mean_torque_last_revolution)
    bemt = pj.bemt.solve(r, v_inf=V, omega=OMEGA, mach_correction=True, quadrature="segments")
    print(f"coarse UVLM T {t:.3f} N Q {q:.4f} N m eta {float(sim.efficiency_last_revolution):.4f}; "
          f"BEMT(PG, segments) T {float(bemt.thrust):.3f} Q {float(bemt.torque):.4f}; "
          f"ratios {t / float(bemt.thrust):.3f} {q / float(bemt.torque):.3f}; periodicity {per}")
    assert per["blade_passage"] < 0.01
    assert 0.9 < t / float(bemt.thrust) < 1.3 and 0.9 < q / float(bemt.torque) < 1.3
    np_, tp_ = sim.last_revolution_loads()
    assert np_.shape == (12, 3, 8) and tp_.shape == (12, 3, 8)
    assert np.all(np.asarray(np_) > 0) and np.all(np.asarray(tp_) > 0)


def test_corrections_switch_and_act_as_documented():
    r = _rotor(6)
    kw = dict(num_revolutions=1, steps_per_revolution=8, wake_chunks=1, initial_wake_revolutions=0.5)
    none = _run(r, corrections=pj.uvlm.Corrections.none(), **kw)
    pg = _run(r, corrections=pj.uvlm.Corrections(viscous=False, stall=False), **kw)
    allc = _run(r, **kw)
    t0, t1, t2 = (float(s.mean_thrust_last_revolution) for s in (none, pg, allc))
    q0, q2 = float(none.mean_torque_last_revolution), float(allc.mean_torque_last_revolution)
    print(f"thrust inviscid {t0:.3f}, +PG {t1:.3f}, +viscous+stall {t2:.3f}; torque {q0:.4f} -> {q2:.4f}")
    assert t1 > 1.03 * t0  # compressibility raises the loads (tip Mach ~0.67)
    assert t2 < t1 and q2 > q0  # section drag lowers thrust, raises torque


def _actuator_disk_efficiency(thrust, rotor, air):
    """Froude's ideal propulsive efficiency 2 / (1 + sqrt(1 + T / (q A))), q = rho V^2 / 2: an
    upper bound for any propeller in inviscid flow (momentum and energy in the far wake)."""
    area = np.pi * float(rotor.tip_radius) ** 2
    return 2.0 / (1.0 + np.sqrt(1.0 + 2.0 * thrust / (air.density * area * V**2)))


@pytest.mark.parametrize("label", ["baseline", "wide_root"])
def test_inviscid_rotor_efficiency_below_actuator_disk_limit(label):
    """Energy conservation: the potential-flow lattice may not beat the actuator disk.

    "wide_root" is a design an earlier case-2 optimizer reached (5 in chord over the inner
    third, twist falling from 65 deg to 6 deg within 0.2 R_tip, 8641 rpm): with its sections as
    flat plates tangent to their cylinders at the quarter chord, this coarse lattice reported
    eta = 6.5 against an ideal 0.92. With every section on its cylinder and every bound leg
    loaded it stays below the ideal (docs/theory.md)."""
    air = pj.Atmosphere()
    if label == "baseline":
        design = pj.baseline_design()
    else:
        base = pj.baseline_design()
        design = pj.Design(pj.rpm_to_omega(8641.0), np.array([5.0, 5.0, 1.02, 1.0, 1.0, 1.0]) * 0.0254,
                           np.deg2rad([65.2, 5.9, 12.2, 9.5, 15.7, 5.0]), base.cp_radii)
    rotor = pj.rotor_from_design(design, num_stations=12)
    numerics = pj.uvlm.LatticeNumerics(num_revolutions=2, steps_per_revolution=12, num_chord=4)
    sim = eqx.filter_jit(pj.uvlm.simulate)(rotor=rotor, v_inf=V, omega=design.omega, air=air,
                                           numerics=numerics, corrections=pj.uvlm.Corrections.none())
    thrust, torque = float(sim.mean_thrust_last_revolution), float(sim.mean_torque_last_revolution)
    assert thrust > 0 and torque > 0
    eta = thrust * V / (torque * float(design.omega))
    ideal = _actuator_disk_efficiency(thrust, rotor, air)
    print(f"{label}: T {thrust:.2f} N, Q {torque:.4f} N m, eta {eta:.4f}, actuator disk {ideal:.4f}")
    assert eta < ideal


def test_rotor_with_wing_couples_both_ways():
    r = _rotor(6)
    rt = float(r.tip_radius)
    wing = pj.uvlm.Wing.rectangle(span=2 * rt, chord=0.919 * rt, incidence=np.deg2rad(5.0),
                                  tip_leading_edge=(rt / 4, 0.0, 0.0), side=-1, num_span=8,
                                  num_chord=2)
    kw = dict(num_revolutions=1, steps_per_revolution=12, wake_chunks=1, initial_wake_revolutions=0.5)
    both = _run(r, wing, **kw)
    alone = _run(r, **kw)
    cl_both = np.asarray(both.wing_lift_coefficient)
    print(f"wing CL with rotor {cl_both[-6:].round(4)}; rotor T with wing "
          f"{float(both.mean_thrust_last_revolution):.3f} vs alone {float(alone.mean_thrust_last_revolution):.3f}")
    assert np.all(np.isfinite(cl_both)) and np.all(np.isfinite(np.asarray(both.thrust)))
    # the wing's lift changes with the rotor (its slipstream and swirl) and varies with azimuth
    assert np.ptp(cl_both[-6:]) > 1e-4
    assert abs(float(both.mean_thrust_last_revolution) / float(alone.mean_thrust_last_revolution) - 1) > 1e-4
    # blades differ in the presence of the wing (no symmetry)
    assert np.max(np.abs(np.asarray(both.Np[-1, 0] - both.Np[-1, 1]))) > 1e-6


def test_bad_rotor_input():
    r = _rotor(6)
    rt = float(r.tip_radius)
    with pytest.raises(ValueError, match="omega"):
        pj.uvlm.simulate(rotor=r, v_inf=V, omega=-1.0)
    with pytest.raises(ValueError, match="omega"):
        pj.uvlm.simulate(rotor=r, v_inf=V)
    with pytest.raises(ValueError, match="num_revolutions"):
        pj.uvlm.LatticeNumerics(num_revolutions=0)
    with pytest.raises(ValueError, match="steps_per_revolution"):
        pj.uvlm.LatticeNumerics(steps_per_revolution=2.5)
    with pytest.raises(ValueError, match="Mach"):
        pj.uvlm.simulate(rotor=r, v_inf=V, omega=1200.0)
    with pytest.raises(ValueError, match="initial_wake_revolutions"):
        pj.uvlm.LatticeNumerics(initial_wake_revolutions=-1)
    with pytest.raises(ValueError, match="max_wake_rows"):
        pj.uvlm.LatticeNumerics(max_wake_rows=0)
    with pytest.raises(ValueError, match="wake_velocity"):
        pj.uvlm.LatticeNumerics(wake_velocity="radial")
    bad = pj.uvlm.Wing.rectangle(span=2 * rt, chord=0.3, incidence=0.0, tip_leading_edge=(0.0, 0.1, 0.0))
    with pytest.raises(ValueError, match="wing"):
        pj.uvlm.simulate(rotor=r, wing=bad, v_inf=V, omega=OMEGA)
    good = pj.uvlm.Wing.rectangle(span=2 * rt, chord=0.3, incidence=0.0, tip_leading_edge=(rt / 4, 0, 0))
    with pytest.raises(ValueError, match="symmetry"):
        pj.uvlm.simulate(rotor=r, wing=good, v_inf=V, omega=OMEGA,
                         numerics=pj.uvlm.LatticeNumerics(symmetry=True))
    with pytest.raises(ValueError, match="num_steps, dt"):
        pj.uvlm.simulate(rotor=r, v_inf=V, omega=OMEGA, numerics=pj.uvlm.LatticeNumerics(num_steps=10))
    with pytest.raises(TypeError, match="num_chord"):  # numerical settings go in numerics=
        pj.uvlm.simulate(rotor=r, v_inf=V, omega=OMEGA, num_chord=4)
    with pytest.raises(ValueError, match="rotor and wing"):
        pj.uvlm.simulate(v_inf=V)


@pytest.mark.slow
def test_paper_size_baseline_vs_bemt_and_periodic():
    r = _rotor(20)
    sim = _run(r, num_revolutions=3, steps_per_revolution=20)
    per = sim.periodicity()
    bemt = pj.bemt.solve(r, v_inf=V, omega=OMEGA, mach_correction=True, quadrature="segments")
    t, q = float(sim.mean_thrust_last_revolution), float(sim.mean_torque_last_revolution)
    print(f"paper size: UVLM T {t:.3f} Q {q:.4f}; BEMT T {float(bemt.thrust):.3f} Q {float(bemt.torque):.4f}; {per}")
    assert per["blade_passage"] < 0.01
    assert 0.85 < t / float(bemt.thrust) < 1.2


def test_case_wake_core_radius_reaches_the_lattice():
    """CaseSettings.wake_core_radius is the lattice's initial wake core: None is the lattice's
    default (0.002 R_tip), a value is passed as LatticeNumerics.core_radius."""
    from proprotor_jax.problem import case_rotor, rotor_aerodynamics
    from proprotor_jax.settings import CaseSettings

    base = CaseSettings(model="uvlm", num_stations=6, num_revolutions=1, steps_per_revolution=8,
                        num_chordwise_panels=2)
    rotor = case_rotor(base.rotor.baseline_design(base.initial_rpm), base)
    omega = pj.rpm_to_omega(base.initial_rpm)

    def thrust(core):
        s = dataclasses.replace(base, wake_core_radius=core)
        return float(rotor_aerodynamics(rotor, omega, s)["thrust"])

    direct = _run_at(rotor, omega, base, core_radius=0.01 * base.rotor.tip_radius)
    assert thrust(0.01 * base.rotor.tip_radius) == pytest.approx(direct, rel=1e-12)
    assert thrust(None) == pytest.approx(thrust(0.002 * base.rotor.tip_radius), rel=1e-12)
    assert abs(thrust(0.01 * base.rotor.tip_radius) / thrust(None) - 1) > 1e-6


def _run_at(rotor, omega, settings, **numerics):
    """Mean last-revolution thrust of the case's lattice called directly at omega."""
    sim = pj.uvlm.simulate(rotor=rotor, v_inf=settings.v_inf, omega=omega,
                           air=pj.Atmosphere(settings.density, settings.speed_of_sound, settings.viscosity),
                           corrections=pj.uvlm.Corrections(prandtl_glauert=settings.mach_correction),
                           numerics=pj.uvlm.LatticeNumerics(
                               num_revolutions=settings.num_revolutions,
                               steps_per_revolution=settings.steps_per_revolution,
                               num_chord=settings.num_chordwise_panels, **numerics))
    return float(np.mean(np.asarray(sim.thrust)[-settings.steps_per_revolution:]))


def test_convection_core_splits_the_velocity_call_exactly():
    """With a vanishing convection core the two kernel calls (load points with the own cores,
    wake nodes with the smoothed ones) give the one-call run; a real one moves only the wake."""
    r = _rotor(6)
    kw = dict(num_revolutions=1, steps_per_revolution=8, wake_chunks=1, initial_wake_revolutions=0.5)
    one = _run(r, **kw)
    split = _run(r, convection_core_radius=1e-12, **kw)
    np.testing.assert_allclose(np.asarray(split.thrust), np.asarray(one.thrust), rtol=1e-10)
    np.testing.assert_allclose(np.asarray(split.torque), np.asarray(one.torque), rtol=1e-10)
    smooth = _run(r, convection_core_radius=0.003, **kw)
    assert not np.allclose(np.asarray(smooth.thrust), np.asarray(one.thrust), rtol=1e-9)
    # a prescribed wake is not convected by induced velocities: the smoothing changes nothing
    fixed = _run(r, free_wake=False, **kw)
    fixed_smooth = _run(r, free_wake=False, convection_core_radius=0.003, **kw)
    np.testing.assert_array_equal(np.asarray(fixed_smooth.thrust), np.asarray(fixed.thrust))
    with pytest.raises(ValueError, match="convection_core_radius"):
        pj.uvlm.LatticeNumerics(convection_core_radius=-1.0)
