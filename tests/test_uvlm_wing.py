"""UVLM wings: steady lattice vs the reference table, impulsive start vs the PteraSoftware
replica (K&P Fig. 13.34), large-AR trend toward Wagner, bad input.

Budget: about 60 s on 2 cores (the steady lattices run eagerly; two compiled time marches).
"""

import equinox as eqx
import jax
import numpy as np
import pytest
from conftest import read_csv

import proprotor_jax as pj

ALPHA = np.deg2rad(1.0)
# one compilation per mesh (wings of equal panel counts share it)
_steady_cl = eqx.filter_jit(lambda w: pj.uvlm.steady_wing(w, 10.0)["lift_coefficient"])


def _cla(ar, ns, nc, spacing, span_collocation="mapped"):
    w = pj.uvlm.Wing.rectangle(span=float(ar), chord=1.0, incidence=ALPHA, side=1, num_span=ns,
                               num_chord=nc, spacing=spacing, span_collocation=span_collocation)
    return float(_steady_cl(w)) / np.sin(ALPHA)


def _mesh_limit(tab, k):
    """The reference lattice's mesh limit: Richardson extrapolation of its 80x10 and 160x16
    columns, first order in the panel size (its 40x4 -> 80x10 -> 160x16 differences shrink
    by a factor of about 2 per halving)."""
    return 2.0 * tab["vlm_160x16"][k] - tab["vlm_80x10"][k]


def test_steady_rectangular_wings_vs_reference_table(reference_dir):
    tab = read_csv(reference_dir / "uvlm" / "cla_rectangular_wings_numpy_vlm.csv")
    for ar in (4, 8, 20):
        k = int(np.nonzero(tab["AR"] == ar)[0][0])
        limit = _mesh_limit(tab, k)
        # the lattice as shipped: cosine spacing, collocation at the theta midpoints
        meshes = [(12, 2), (24, 4), (48, 8)]
        vals = [_cla(ar, ns, nc, "cosine") for ns, nc in meshes]
        errs = [v / limit - 1 for v in vals]
        # panel-midpoint collocation: the reference lattice's own discretization
        mids = [_cla(ar, ns, nc, "cosine", "midpoint") for ns, nc in ((24, 4), (40, 4))]
        print(f"AR {ar}: table 160x16 {tab['vlm_160x16'][k]:.4f}, its mesh limit {limit:.4f}; mapped: " + "; ".join(
            f"{m[0]}x{m[1]} {v:.4f} ({100 * e:+.2f} %)" for m, v, e in zip(meshes, vals, errs))
            + f"; midpoint 24x4 {mids[0]:.4f} ({100 * (mids[0] / limit - 1):+.2f} %)")
        # within 2 % at 24x4 (of the mesh limit and of the table's finest column itself)
        # and converging with refinement
        assert abs(errs[1]) < 0.02
        assert abs(vals[1] / tab["vlm_160x16"][k] - 1) < 0.02
        assert all(abs(errs[i + 1]) < abs(errs[i]) for i in range(len(errs) - 1))
        assert abs(errs[2]) < 0.002
        # the independent horseshoe lattice at the same mesh and collocation agrees
        np.testing.assert_allclose(mids[1], tab["vlm_40x4"][k], rtol=2e-4)


@pytest.mark.slow
def test_steady_rectangular_wings_fine_mesh(reference_dir):
    tab = read_csv(reference_dir / "uvlm" / "cla_rectangular_wings_numpy_vlm.csv")
    for ar in (4, 8, 20):
        k = int(np.nonzero(tab["AR"] == ar)[0][0])
        val = _cla(ar, 80, 10, "cosine", "midpoint")
        print(f"AR {ar}: 80x10 {val:.4f} ({100 * (val / tab['vlm_160x16'][k] - 1):+.2f} % vs 160x16)")
        np.testing.assert_allclose(val, tab["vlm_80x10"][k], rtol=2e-4)


def test_bertin_smith_swept_wing():
    a = ALPHA
    w = pj.uvlm.Wing(leading_edges=[(2.5, -2.5, 0), (0, 0, 0), (2.5, 2.5, 0)], chords=[1, 1, 1],
                     incidences=[a, a, a], num_span=8, num_chord=1)
    cla = float(_steady_cl(w)) / np.sin(a)
    print(f"Bertin & Smith 4x1 per semispan: {cla:.4f} /rad (textbook 3.443)")
    assert abs(cla / 3.443 - 1) < 0.01


def _impulsive(ar, steps, free):
    w = pj.uvlm.Wing.rectangle(span=float(ar), chord=1.0, incidence=np.deg2rad(5.0), side=1,
                               num_span=26, num_chord=4)
    kw = dict(wing=w, v_inf=10.0, corrections=pj.uvlm.Corrections.none(),
              numerics=pj.uvlm.LatticeNumerics(num_steps=steps, dt=1.0 / 16 / 10.0, free_wake=free,
                                               wake_chunks=2))
    return np.asarray(jax.jit(lambda: pj.uvlm.simulate(**kw).wing_lift_coefficient)())


@pytest.mark.parametrize("wake,ar,steps", [("prescribed", 8, 32), ("free", 4, 24)])
def test_impulsive_start_vs_pterasoftware(reference_dir, wake, ar, steps):
    ref = read_csv(reference_dir / "uvlm" / f"kp_fig13_34_ptera_replica_{wake}.csv")[f"CL_AR{ar}"][:steps]
    cl = _impulsive(ar, steps, wake == "free")
    err = np.abs(cl / ref - 1)
    print(f"{wake} AR{ar}: step 0 {cl[0]:.5f} vs {ref[0]:.5f}; max rel err steps >= 1: {err[1:].max():.2e}")
    assert err[1:].max() < 0.02
    assert err[0] < 0.02  # the apparent-mass spike of the first step, too


@pytest.mark.slow
def test_impulsive_start_vs_pterasoftware_full_history(reference_dir):
    for wake in ("prescribed", "free"):
        ref = read_csv(reference_dir / "uvlm" / f"kp_fig13_34_ptera_replica_{wake}.csv")
        for ar in (4, 8, 12, 20):
            cl = _impulsive(ar, 160, wake == "free")
            err = np.abs(cl / ref[f"CL_AR{ar}"] - 1)
            print(f"{wake} AR{ar}: max rel err steps >= 1: {err[1:].max():.2e}")
            assert err[1:].max() < 0.02


def test_large_aspect_ratio_tends_to_wagner(reference_dir):
    wg = read_csv(reference_dir / "uvlm" / "wagner_table.csv")

    @eqx.filter_jit
    def run(w):
        steady = pj.uvlm.steady_wing(w, 1.0)["lift_coefficient"]
        sim = pj.uvlm.simulate(wing=w, v_inf=1.0, corrections=pj.uvlm.Corrections.none(),
                               numerics=pj.uvlm.LatticeNumerics(num_steps=41, dt=1.0 / 8, free_wake=False,
                                                                wake_chunks=1))
        return sim.wing_lift_coefficient / steady, sim.time

    worst = []
    for ar in (8, 100):
        w = pj.uvlm.Wing.rectangle(span=float(ar), chord=1.0, incidence=np.deg2rad(2.0), side=1,
                                   num_span=16, num_chord=4, spacing="cosine")
        ratio, time = (np.asarray(x) for x in run(w))
        s = 2.0 * time
        phi = np.interp(s, wg["s_semichords"], wg["phi_exact_numeric"])
        err = np.abs(ratio - phi)[4:]  # s >= 1
        worst.append(err.max())
        print(f"AR {ar}: CL/CL_steady at s = 1, 4, 10: {ratio[[4, 16, 40]].round(3)}, "
              f"Wagner {phi[[4, 16, 40]].round(3)}, max |diff| (s >= 1) {err.max():.3f}")
    assert worst[1] < worst[0]
    assert worst[1] < 0.08


def test_wing_bad_input():
    with pytest.raises(ValueError, match="num_span"):
        pj.uvlm.Wing.rectangle(span=1.0, chord=0.2, incidence=0.0, num_span=0)
    with pytest.raises(ValueError, match="chords"):
        pj.uvlm.Wing(leading_edges=[(0, 0, 0), (0, 1, 0)], chords=[0.2, -0.1], incidences=[0, 0])
    with pytest.raises(ValueError, match="side"):
        pj.uvlm.Wing.rectangle(span=1.0, chord=0.2, incidence=0.0, side=0)
    w = pj.uvlm.Wing.rectangle(span=1.0, chord=0.2, incidence=0.05)
    numerics = pj.uvlm.LatticeNumerics
    with pytest.raises(ValueError, match="num_steps"):
        numerics(num_steps=0, dt=0.01)
    with pytest.raises(ValueError, match="num_steps, dt"):
        pj.uvlm.simulate(wing=w, v_inf=10.0, numerics=numerics(num_steps=10))
    with pytest.raises(ValueError, match="dt"):
        numerics(num_steps=10, dt=-0.01)
    with pytest.raises(ValueError, match="core_radius"):
        numerics(num_steps=10, dt=0.01, core_radius=-1.0)
    with pytest.raises(ValueError, match="squire"):
        numerics(num_steps=10, dt=0.01, squire=-1.0)
    with pytest.raises(ValueError, match="trailing_edge_offset"):
        numerics(num_steps=10, dt=0.01, trailing_edge_offset=0.0)
    with pytest.raises(ValueError, match="span_spacing"):
        numerics(span_spacing="x")
    with pytest.raises(ValueError, match="snapshot_steps"):
        numerics(snapshot_steps=(-1,))
    with pytest.raises(ValueError, match="initial_wake"):
        pj.uvlm.simulate(wing=w, v_inf=10.0, numerics=numerics(num_steps=10, dt=0.01, initial_wake="helix"))
    with pytest.raises(ValueError, match="numerics"):
        pj.uvlm.simulate(wing=w, v_inf=10.0, numerics=dict(num_steps=10, dt=0.01))


def test_vtk_export_of_lattice_and_wake(tmp_path):
    from proprotor_jax.uvlm import vtk

    w = pj.uvlm.Wing.rectangle(span=4.0, chord=1.0, incidence=0.1, side=1, num_span=4, num_chord=2)
    sim = pj.uvlm.simulate(wing=w, v_inf=1.0, corrections=pj.uvlm.Corrections.none(),
                           numerics=pj.uvlm.LatticeNumerics(num_steps=5, dt=0.25, free_wake=False,
                                                            snapshot_steps=(3, 5)))
    paths = vtk.export_snapshots(sim, str(tmp_path / "wing"))
    assert [p[-9:] for p in paths] == ["00003.vtk", "00005.vtk"]
    text = open(paths[1]).read()
    # 2 x 4 bound rings + 5 shed wake rows x 4 rings
    assert "POLYGONS 28 140" in text and "SCALARS gamma double 1" in text


def _theodorsen_run(ar, k, num_chord=8, num_span=16, cycles=4):
    """Complex CL amplitude of the last of ``cycles`` plunge cycles, z = h0 sin(w t), at the
    convective step (U dt = chordwise panel length) with a vortex core small against the
    panels: the discretization under which the ring lattice converges to Theodorsen
    (experiments/theodorsen_discretization.py; the default core, 0.03 c, is sized for rotor
    blades and spoils fine chordwise meshes)."""
    c, u, h0 = 1.0, 1.0, 0.01
    w_rad = 2.0 * k * u / c
    per_cycle = int(round(2.0 * np.pi / w_rad / (c / num_chord / u)))
    dt = 2.0 * np.pi / w_rad / per_cycle
    wing = pj.uvlm.Wing.rectangle(span=float(ar), chord=c, incidence=0.0, side=1, num_span=num_span,
                                  num_chord=num_chord, spacing="cosine")
    numerics = pj.uvlm.LatticeNumerics(num_steps=cycles * per_cycle, dt=dt, free_wake=False, wake_chunks=2,
                                       core_radius=1e-4 * c)
    sim = eqx.filter_jit(lambda wg: pj.uvlm.simulate(
        wing=wg, v_inf=u, plunge=(h0, w_rad), corrections=pj.uvlm.Corrections.none(),
        numerics=numerics))(wing)
    t = np.asarray(sim.time)[-per_cycle:]
    cl = np.asarray(sim.wing_lift_coefficient)[-per_cycle:]
    # least-squares fit cl = Re(A e^{i w t}) on the last cycle
    m = np.stack([np.cos(w_rad * t), -np.sin(w_rad * t), np.ones_like(t)], 1)
    coef = np.linalg.lstsq(m, cl, rcond=None)[0]
    return coef[0] + 1j * coef[1], h0 / (0.5 * c)


@pytest.mark.slow
def test_plunging_wing_vs_theodorsen(reference_dir):
    """AR 40 (the ladder asks AR >= 20) within 5 % in amplitude and phase at k = 0.2 and 0.5;
    at AR 20 the finite-wing deficit is twice as large (it scales with 1/AR), and the
    extrapolation in 1/AR meets Theodorsen within 1 %."""
    tab = read_csv(reference_dir / "uvlm" / "theodorsen_table.csv")
    for k in (0.2, 0.5):
        i = int(np.argmin(np.abs(tab["k"] - k)))
        assert abs(tab["k"][i] - k) < 1e-12
        clhat = tab["plunge_CL_per_h0b_re"][i] + 1j * tab["plunge_CL_per_h0b_im"][i]
        ratios = {}
        for ar, num_span in ((20, 16), (40, 32)):
            amp, h_over_b = _theodorsen_run(ar, k, num_span=num_span)
            # z = h0 sin(w t) (up) is Theodorsen's h (down) = Re(i h0 e^{i w t})
            ref = clhat * 1j * h_over_b
            ratios[ar] = abs(amp) / abs(ref)
            dphase = np.degrees(np.angle(amp / ref))
            print(f"k = {k}, AR {ar}: |CL| {abs(amp):.5f} vs Theodorsen {abs(ref):.5f} "
                  f"(ratio {ratios[ar]:.4f}), phase difference {dphase:+.2f} deg")
            if ar == 40:
                assert abs(ratios[ar] - 1) < 0.05
                assert abs(np.radians(dphase)) < 0.05 * abs(np.angle(ref))
        # a finite wing lifts less than the 2-D section, by a deficit ~ 1/AR
        d20, d40 = 1 - ratios[20], 1 - ratios[40]
        assert d20 > d40 > 0
        assert 1.6 < d20 / d40 < 2.4
        assert abs(2 * ratios[40] - ratios[20] - 1) < 0.01


def _half_and_full(num_half=6, incidence=np.deg2rad(5.0)):
    full = pj.uvlm.Wing.rectangle(span=6.0, chord=1.0, incidence=incidence, tip_leading_edge=(0, -3.0, 0),
                                  side=1, num_span=2 * num_half, num_chord=3)
    half = pj.uvlm.Wing.rectangle(span=3.0, chord=1.0, incidence=incidence, tip_leading_edge=(0, 3.0, 0),
                                  side=-1, num_span=num_half, num_chord=3, symmetric=True)
    return full, half


def test_symmetric_half_wing_equals_the_full_wing():
    """The mirrored half lattice (images about y = 0) reproduces the full lattice: steady
    lift and induced drag, and a free-wake impulsive start (every step, and the strip forces
    of the modelled half)."""
    full, half = _half_and_full()
    assert half.mirror_column == 0
    # default wake length: 1000 spans of the whole wing for both
    st = [eqx.filter_jit(lambda w: pj.uvlm.steady_wing(w, 10.0))(w) for w in (full, half)]
    for key in ("lift_coefficient", "induced_drag_coefficient"):
        np.testing.assert_allclose(float(st[1][key]), float(st[0][key]), rtol=1e-12)
    kw = dict(v_inf=10.0, numerics=pj.uvlm.LatticeNumerics(num_steps=16, dt=1.0 / 160.0),
              corrections=pj.uvlm.Corrections.none())
    sims = [eqx.filter_jit(lambda w: pj.uvlm.simulate(wing=w, **kw))(w) for w in (full, half)]
    np.testing.assert_allclose(sims[1].wing_lift_coefficient, sims[0].wing_lift_coefficient, rtol=1e-11)
    np.testing.assert_allclose(sims[1].wing_drag_coefficient, sims[0].wing_drag_coefficient, rtol=1e-10)
    # the half spans y in [0, 3]: strips 6..11 of the full wing
    np.testing.assert_allclose(sims[1].wing_strip_force, sims[0].wing_strip_force[:, 6:], rtol=1e-10,
                               atol=1e-12 * float(np.abs(sims[0].wing_strip_force).max()))
    print(f"free-wake CL at step 16: full {float(sims[0].wing_lift_coefficient[-1]):.12f}, "
          f"half + mirror {float(sims[1].wing_lift_coefficient[-1]):.12f}")


def test_symmetric_wing_lift_gradient_vs_central_differences():
    """d CL / d incidence of the mirrored steady lattice vs central FD (step-size study)."""
    @jax.jit
    def cl(inc):
        _, half = _half_and_full(incidence=inc)
        return pj.uvlm.steady_wing(half, 10.0, wake_length=600.0)["lift_coefficient"]

    x0 = 0.07
    exact = float(jax.jit(jax.grad(cl))(x0))
    errs = []
    for h in (1e-2, 3e-3, 1e-3):
        fd = (float(cl(x0 + h)) - float(cl(x0 - h))) / (2 * h)
        errs.append(abs(fd / exact - 1))
    print(f"d CL/d incidence {exact:.10f}; FD rel. errors at h = 1e-2, 3e-3, 1e-3: {errs}")
    assert errs[1] < 0.2 * errs[0]  # truncation error falls as h^2
    assert min(errs) < 1e-6


def test_symmetric_wing_bad_input():
    with pytest.raises(ValueError, match="end section on y = 0"):
        pj.uvlm.Wing.rectangle(span=2.0, chord=0.5, incidence=0.0, tip_leading_edge=(0, 3.0, 0), side=-1,
                               symmetric=True)
    with pytest.raises(ValueError, match="one side of y = 0"):
        pj.uvlm.Wing.rectangle(span=4.0, chord=0.5, incidence=0.0, tip_leading_edge=(0, 2.0, 0), side=-1,
                               symmetric=True)
    _, half = _half_and_full()
    with pytest.raises(ValueError, match="symmetric"):
        pj.uvlm.simulate(rotor=pj.rotor_from_design(pj.baseline_design(), num_stations=6), wing=half,
                         v_inf=37.4, omega=700.0,
                         numerics=pj.uvlm.LatticeNumerics(num_revolutions=1, steps_per_revolution=8))
