"""Per-station airfoil sections of a config (``[[rotor.section]]``: fraction r / R_tip, polar,
contour): the polars reach the BEMT interpolated linearly in r between the sections, the
contours give the lattice's camber lines, bad input names the file and the key, the compile
key follows the tables' content, and the DJI 9443 example (experiments/dji9443_climb.toml)
gives what the rotor-table validation path gives.
Budget: ~1-1.5 min on a loaded 2-core CPU (a few BEMT solves with per-station polars, one gradient
compile, two tiny lattice runs).
"""

from __future__ import annotations

import dataclasses
import pathlib
import re
import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import REFERENCE, assert_gradient_matches, central_difference_study

import proprotor_jax as pj
from proprotor_jax.airfoil import CAMBER_POINTS, naca4_mean_line
from proprotor_jax.problem import case_air, case_rotor, design_from_scaled, rotor_aerodynamics
from proprotor_jax.settings import SectionConfig

REPO = pathlib.Path(__file__).resolve().parents[1]
EXPERIMENTS = REPO / "experiments"
STUDY_POLAR = EXPERIMENTS / "data" / "naca0012_neuralfoil_360.csv"
GEOMETRY = REFERENCE / "uvlm" / "flowunsteady_rotor_geometry"
POLAR_LINE = 'polar = "data/naca0012_neuralfoil_360.csv"'


def _write_ccblade_polar(path, alpha_deg, cl, cd):
    rows = "\n".join(f"{a:.6f} {c:.12f} {d:.12f}" for a, c, d in zip(alpha_deg, cl, cd))
    path.write_text(f"test polar\n1e5\n0.0\n{rows}\n")
    return path


def _polar_files(folder, cd0_b=0.015):
    """Two single-Re polars on different angle grids, neither quadratic in alpha (Akima then
    is not exact between knots): A symmetric, B cambered (minimum drag ``cd0_b``)."""
    a = np.arange(-180.0, 180.1, 3.0)
    ra = np.deg2rad(a)
    pa = _write_ccblade_polar(folder / "a.dat", a, 2.0 * np.sin(ra) * np.cos(ra) / (1 + 3 * np.sin(ra) ** 2),
                              0.01 + 1.8 * np.sin(ra) ** 2)
    b = np.union1d(np.arange(-180.0, 180.1, 4.0), np.arange(-10.0, 10.1, 1.0))
    rb = np.deg2rad(b)
    pb = _write_ccblade_polar(folder / "b.dat", b, 0.4 * np.cos(rb) + 2.6 * np.sin(rb) * np.cos(rb),
                              cd0_b + 1.9 * np.sin(rb) ** 2 + 0.002 * np.cos(3 * rb))
    return pa, pb


def _section_lines(sections) -> str:
    """TOML of [[rotor.section]] entries from dicts (values written as TOML literals)."""
    out = []
    for sec in sections:
        out.append("[[rotor.section]]")
        out += [f"{k} = {v!r}".replace("'", '"') for k, v in sec.items()]
        out.append("")
    return "\n".join(out)


def _config(tmp_path, sections=None, rotor_extra="", keep_polar=False, name="sectioned.toml"):
    """experiments/case1.toml (the study's rotor, hub 0.2 R_tip) with ``sections`` in place
    of its one polar, written into tmp_path beside a data/ copy of the study polar."""
    text = (EXPERIMENTS / "case1.toml").read_text()
    assert POLAR_LINE in text and "[rotor.baseline]" in text
    (tmp_path / "data").mkdir(exist_ok=True)
    shutil.copy(STUDY_POLAR, tmp_path / "data" / STUDY_POLAR.name)
    if not keep_polar:
        text = text.replace(POLAR_LINE, "")
    text = text.replace("[rotor]\n", "[rotor]\n" + rotor_extra)
    if sections is not None:
        text = text.replace("[rotor.baseline]", _section_lines(sections) + "\n[rotor.baseline]")
    path = tmp_path / name
    path.write_text(text)
    return path


def _station_fraction_weight(rotor, i, lo, hi):
    """(r_i / R_tip, w) of station i between sections at lo and hi (r / R_tip), by hand."""
    f = float(rotor.radii[i]) / float(rotor.tip_radius)
    return f, (f - lo) / (hi - lo)


# ---------------------------------------------------------------------------------------
# the BEMT's polars
# ---------------------------------------------------------------------------------------
def test_two_identical_sections_reproduce_the_single_polar(tmp_path):
    """Sections at the hub and the tip with the study's polar (the same file, and a copy at
    another path) give the case-1 baseline's BEMT loads of the one-polar config bit for bit."""
    single = pj.CaseSettings.from_toml(_config(tmp_path, keep_polar=True, name="single.toml"))
    shutil.copy(STUDY_POLAR, tmp_path / "data" / "copy.csv")
    same = [{"fraction": 0.2, "polar": "data/naca0012_neuralfoil_360.csv"},
            {"fraction": 1.0, "polar": "data/naca0012_neuralfoil_360.csv"}]
    copy = [same[0], {"fraction": 1.0, "polar": "data/copy.csv"}]
    design = single.rotor.baseline_design(single.initial_rpm)
    expected = rotor_aerodynamics(case_rotor(design, single), design.omega, single, details=True)
    for sections, name in ((same, "same.toml"), (copy, "copy.toml")):
        s = pj.CaseSettings.from_toml(_config(tmp_path, sections, name=name))
        assert s.rotor.polar is None and len(s.rotor.sections) == 2
        got = rotor_aerodynamics(case_rotor(design, s), design.omega, s, details=True)
        for key in ("thrust", "torque", "Np", "Tp", "cl", "cd"):
            np.testing.assert_array_equal(np.asarray(got[key]), np.asarray(expected[key]), err_msg=key)
    print(f"thrust {float(expected['thrust']):.12f} N from both")


def test_station_polar_is_the_linear_interpolation_of_the_sections(tmp_path):
    """Sections A at r / R_tip = 0.3 and B at 0.9: a station at f between them has
    (1 - w) A + w B with w = (f - 0.3) / 0.6, A and B read directly with pj.Polar.from_file.
    Exact (1e-12) at the union of the two polars' angle knots; between knots within 1e-3 in cl
    and cd (Akima's slopes through the blended values; measured 3.6e-4); below 0.3 exactly A.
    The BEMT's section cl and cd at its solved angles agree to the same 1e-3."""
    pa_file, pb_file = _polar_files(tmp_path)
    sections = [{"fraction": 0.3, "polar": "a.dat"}, {"fraction": 0.9, "polar": "b.dat"}]
    s = pj.CaseSettings.from_toml(_config(tmp_path, sections))
    pa, pb = pj.Polar.from_file(pa_file), pj.Polar.from_file(pb_file)
    design = s.rotor.baseline_design(s.initial_rpm)
    rotor = case_rotor(design, s)
    assert isinstance(rotor.polar, tuple) and len(rotor.polar) == s.num_stations
    knots = np.union1d(np.asarray(pa.alpha), np.asarray(pb.alpha))
    between = 0.5 * (knots[1:] + knots[:-1])
    inside = [i for i in range(s.num_stations) if 0.3 < float(rotor.radii[i]) / 0.3048 < 0.9]
    assert len(inside) >= 10
    worst = 0.0
    for i in inside:
        _, w = _station_fraction_weight(rotor, i, 0.3, 0.9)
        for a_eval, tol in ((knots, 1e-12), (between, 1e-3)):
            got = rotor.polar[i](a_eval)
            for k in (0, 1):
                want = (1 - w) * np.asarray(pa(a_eval)[k]) + w * np.asarray(pb(a_eval)[k])
                err = np.max(np.abs(np.asarray(got[k]) - want))
                assert err < tol, (i, k, err)
                worst = max(worst, err) if tol > 1e-12 else worst
    print(f"between knots: max |blend - (1-w) A - w B| = {worst:.2e}")
    low = 0.1 + 0.5 * np.arange(7)  # deg: a station below the first section is A itself
    for i in range(s.num_stations):
        if float(rotor.radii[i]) / 0.3048 < 0.3:
            np.testing.assert_array_equal(np.asarray(rotor.polar[i](np.deg2rad(low))[0]),
                                          np.asarray(pa(np.deg2rad(low))[0]))
    sol = rotor_aerodynamics(rotor, design.omega, s, details=True)
    for i in inside:
        _, w = _station_fraction_weight(rotor, i, 0.3, 0.9)
        alpha = np.asarray(sol["alpha"])[i]
        cl = (1 - w) * float(pa(alpha)[0]) + w * float(pb(alpha)[0])
        cd = (1 - w) * float(pa(alpha)[1]) + w * float(pb(alpha)[1])
        assert float(sol["cl"][i]) == pytest.approx(cl, abs=1e-3)
        assert float(sol["cd"][i]) == pytest.approx(cd, abs=1e-3)


def test_reynolds_dependent_section_blends_on_the_union_of_rows(tmp_path):
    """The study's Re-dependent NACA 0012 (at 0.3) and the one-Re polar B (at 0.9): the station
    polar has the NACA 0012's Reynolds rows and, at every row and the union of angle knots,
    (1 - w) NACA0012(alpha, Re) + w B(alpha) to 1e-12."""
    _, pb_file = _polar_files(tmp_path)
    sections = [{"fraction": 0.3, "polar": "data/naca0012_neuralfoil_360.csv"},
                {"fraction": 0.9, "polar": "b.dat"}]
    s = pj.CaseSettings.from_toml(_config(tmp_path, sections))
    pa, pb = pj.Polar.from_csv(STUDY_POLAR), pj.Polar.from_file(pb_file)
    rotor = case_rotor(s.rotor.baseline_design(s.initial_rpm), s)
    i = 10
    _, w = _station_fraction_weight(rotor, i, 0.3, 0.9)
    assert 0 < w < 1
    reynolds = 10.0 ** np.asarray(pa.log10_reynolds)
    assert reynolds.size > 1 and rotor.polar[i].num_reynolds == reynolds.size
    knots = np.union1d(np.asarray(pa.alpha), np.asarray(pb.alpha))
    got = rotor.polar[i](knots[None, :], reynolds[:, None])
    for k in (0, 1):
        want = (1 - w) * np.asarray(pa(knots[None, :], reynolds[:, None])[k]) + w * np.asarray(pb(knots)[k])[None]
        np.testing.assert_allclose(np.asarray(got[k]), want, rtol=0, atol=1e-12)


def test_bemt_thrust_gradient_with_sectioned_polars(tmp_path):
    """d thrust / dx (scaled design vector, random direction, at the case-1 baseline with a
    tapered chord) of the BEMT with sections A (0.3) and B (0.9), 10 stations, by reverse
    mode against central differences: the error
    falls from h = 1e-2, reaches <= 1e-6 relative, and rises again toward h = 1e-7."""
    _polar_files(tmp_path)
    sections = [{"fraction": 0.3, "polar": "a.dat"}, {"fraction": 0.9, "polar": "b.dat"}]
    s = pj.CaseSettings.from_toml(_config(tmp_path, sections)).replace(num_stations=10)

    @jax.jit
    def thrust(x):
        design = design_from_scaled(x, s)
        return rotor_aerodynamics(case_rotor(design, s), design.omega, s)["thrust"]

    base = s.rotor.baseline_design(s.initial_rpm)  # the case-1 baseline, scaled by hand
    lower = np.array([s.rpm_bounds[0]] + [s.chord_bounds[0]] * 6 + [s.twist_bounds[0]] * 6)
    upper = np.array([s.rpm_bounds[1]] + [s.chord_bounds[1]] * 6 + [s.twist_bounds[1]] * 6)
    physical = np.concatenate([[s.initial_rpm], np.asarray(base.chord_cp), np.asarray(base.twist_cp)])
    x0 = (physical - lower) / (upper - lower)
    # a tapered chord (2.2 to 1.4 in): the baseline's equal chord points are PCHIP ties, a
    # kink of the control points -> stations map where no directional derivative is linear
    x0[1:7] = np.linspace(0.3, 0.1, 6)
    direction = np.random.default_rng(7).uniform(-1, 1, 13)
    exact = float(jax.grad(thrust)(jnp.asarray(x0)) @ direction)
    steps = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7)
    study = central_difference_study(lambda x: float(thrust(jnp.asarray(x))), x0, direction, steps=steps)
    errors = assert_gradient_matches(exact, study, rtol=1e-6, label="d thrust / dx, sections")
    values = [e for _, e in errors]
    best = int(np.argmin(values))
    assert 0 < best < len(values) - 1, values  # falls, then rises: the minimum is interior
    assert values[0] > 10 * values[best] and values[-1] > values[best]


# ---------------------------------------------------------------------------------------
# contours: the lattice's camber lines
# ---------------------------------------------------------------------------------------
def _naca4_contour(path, m=0.04, p=0.4, t=0.12, n=81):
    """A NACA 4-digit contour from its analytic definition (Abbott & von Doenhoff sec. 6.4,
    thickness normal to the mean line), trailing edge over the upper surface to the leading
    edge and back, cosine-spaced: written independently of naca4_mean_line."""
    x = 0.5 * (1 - np.cos(np.linspace(0.0, np.pi, n)))
    yt = 5 * t * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2 + 0.2843 * x**3 - 0.1015 * x**4)
    fore = x < p
    yc = np.where(fore, m / p**2 * (2 * p * x - x**2), m / (1 - p) ** 2 * (1 - 2 * p + 2 * p * x - x**2))
    dyc = np.where(fore, 2 * m / p**2 * (p - x), 2 * m / (1 - p) ** 2 * (p - x))
    th = np.arctan(dyc)
    xu, yu = x - yt * np.sin(th), yc + yt * np.cos(th)
    xl, yl = x + yt * np.sin(th), yc - yt * np.cos(th)
    xs = np.concatenate([xu[::-1], xl[1:]])
    ys = np.concatenate([yu[::-1], yl[1:]])
    path.write_text("x/c,y/c\n" + "\n".join(f"{a:.17g},{b:.17g}" for a, b in zip(xs, ys)) + "\n")
    return path


def test_naca4412_contour_gives_the_naca_mean_line(tmp_path):
    """The camber line of a NACA 4412 contour file (analytic coordinates) at every station
    against naca4_mean_line("naca4412"): within 3e-3 chord (measured 2.5e-3, 6 % of the
    maximum camber) and the lattice's thin-airfoil zero-lift angle within 0.2 deg (measured
    -4.01 against -4.14 deg). The difference is the contour convention of camber_line (the
    mean of the two surfaces at equal x / c, the chord from the contour's foremost point),
    which the normal thickness offset of a 12 % section shifts by O(thickness): the same mean
    line under a 1e-9-thick contour is within 5e-5 chord (the linear interpolation)."""
    from proprotor_jax.uvlm.lattice import thin_airfoil_zero_lift_angle

    _naca4_contour(tmp_path / "naca4412.dat")
    _naca4_contour(tmp_path / "thin4412.dat", t=1e-9)
    sections = [{"fraction": 0.2, "polar": "data/naca0012_neuralfoil_360.csv", "contour": "naca4412.dat"},
                {"fraction": 1.0, "polar": "data/naca0012_neuralfoil_360.csv", "contour": "naca4412.dat"}]
    s = pj.CaseSettings.from_toml(_config(tmp_path, sections))
    lines = s.rotor.camber_lines(7)
    assert lines.shape == (7, CAMBER_POINTS)
    mean_line = naca4_mean_line("naca4412")
    err = np.max(np.abs(lines - mean_line[None]))
    angles = np.rad2deg(np.asarray(thin_airfoil_zero_lift_angle(jnp.asarray(lines))))
    exact = np.rad2deg(float(thin_airfoil_zero_lift_angle(mean_line)))
    print(f"contour camber line vs NACA 4412 mean line: max {err:.2e} chord; zero-lift angle "
          f"{angles[0]:.3f} vs {exact:.3f} deg")
    assert err < 3e-3
    assert np.max(np.abs(angles - exact)) < 0.2
    thin = [{**d, "contour": "thin4412.dat"} for d in sections]
    thin_lines = pj.CaseSettings.from_toml(_config(tmp_path, thin, name="thin.toml")).rotor.camber_lines(7)
    assert np.max(np.abs(thin_lines - mean_line[None])) < 5e-5
    flat = pj.CaseSettings.from_toml(_config(tmp_path, [{k: v for k, v in d.items() if k != "contour"}
                                                         for d in sections], name="flat.toml"))
    assert flat.rotor.camber_lines(7) is None  # no contours, no camber key: flat sections


# ---------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------
GOOD = [{"fraction": 0.3, "polar": "a.dat"}, {"fraction": 0.9, "polar": "b.dat"}]


@pytest.mark.parametrize(("sections", "extra", "keep_polar", "key"), [
    ([GOOD[0], {"fraction": 0.9, "polar": "missing.dat"}], "", False, r"rotor\.section\[1\]\.polar: no polar file"),
    ([GOOD[0], {**GOOD[1], "contour": "missing.dat"}], "", False, r"rotor\.section\[1\]\.contour: no contour file"),
    ([GOOD[0], {**GOOD[1], "contour": "a.dat"}], "", False, r"rotor\.section\[1\]\.contour: .*two numeric columns"),
    ([GOOD[0], {**GOOD[1], "polar": "sectioned.toml"}], "", False, r"rotor\.section\[1\]\.polar: .*parse"),
    ([GOOD[1], GOOD[0]], "", False, r"rotor\.section: fractions must be strictly increasing"),
    ([GOOD[0], {**GOOD[1], "fraction": 0.3}], "", False, r"rotor\.section: fractions must be strictly increasing"),
    ([{**GOOD[0], "fraction": 0.1}, GOOD[1]], "", False, r"rotor\.section: fractions must lie on the blade"),
    ([GOOD[0], {**GOOD[1], "fraction": 1.2}], "", False, r"rotor\.section: fractions must lie on the blade"),
    (None, "section = []\n", False, r"rotor\.section must be one or more"),
    ([GOOD[0], {**GOOD[1], "chord": 0.1}], "", False, r"rotor\.section\[1\]: unknown keys \['chord'\]"),
    ([{"polar": "a.dat"}, GOOD[1]], "", False, r"rotor\.section\[0\]: missing keys \['fraction'\]"),
    ([{"fraction": "0.3", "polar": "a.dat"}, GOOD[1]], "", False, r"rotor\.section\[0\]\.fraction must be"),
    (GOOD, "", True, r"rotor\.polar and rotor\.section are mutually exclusive"),
    (None, "", False, r"rotor: missing key polar"),
    ([{**GOOD[0], "contour": "c.dat"}, GOOD[1]], "", False, r"rotor\.section\[1\]\.contour: give a contour"),
    ([{**GOOD[0], "contour": "c.dat"}, {**GOOD[1], "contour": "c.dat"}], 'camber = "naca4412"\n', False,
     r"rotor\.camber and section contours are mutually exclusive"),
])
def test_bad_sections_name_the_file_and_the_key(tmp_path, sections, extra, keep_polar, key):
    _polar_files(tmp_path)
    _naca4_contour(tmp_path / "c.dat")
    path = _config(tmp_path, sections, rotor_extra=extra, keep_polar=keep_polar)
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}.*{key}"):
        pj.CaseSettings.from_toml(path)


# ---------------------------------------------------------------------------------------
# compile key and resume
# ---------------------------------------------------------------------------------------
def test_compile_key_follows_the_tables_content(tmp_path):
    """The same tables at other paths share a compile key (and compare equal on resume); an
    edited polar or contour file, or a moved section, does not."""
    from proprotor_jax.resume_guard import comparable_case_settings

    pa, pb = _polar_files(tmp_path)
    _naca4_contour(tmp_path / "c.dat")
    sections = [{**GOOD[0], "contour": "c.dat"}, {**GOOD[1], "contour": "c.dat"}]
    base = pj.CaseSettings.from_toml(_config(tmp_path, sections))
    other = tmp_path / "elsewhere"
    other.mkdir()
    for f in (pa, pb, tmp_path / "c.dat"):
        shutil.copy(f, other / f.name)
    moved = pj.CaseSettings.from_toml(_config(other, sections))
    assert moved.rotor.sections[0].polar != base.rotor.sections[0].polar
    assert moved.compile_key() == base.compile_key() and hash(moved.compile_key()) == hash(base.compile_key())
    assert comparable_case_settings(moved.to_json(), other) == comparable_case_settings(base.to_json(), tmp_path)
    shifted = [{**sections[0], "fraction": 0.31}, sections[1]]
    assert pj.CaseSettings.from_toml(_config(tmp_path, shifted, name="s.toml")).compile_key() != base.compile_key()
    _polar_files(other, cd0_b=0.016)  # B's drag edited
    assert pj.CaseSettings.from_toml(_config(other, sections)).compile_key() != base.compile_key()
    _naca4_contour(other / "c.dat", m=0.02)
    edited = pj.CaseSettings.from_toml(_config(other, sections))
    assert edited.rotor.sections[0].contour_sha256 != base.rotor.sections[0].contour_sha256


def test_resume_refuses_an_edited_section_polar(tmp_path):
    from proprotor_jax.resume_guard import record_case_settings

    _polar_files(tmp_path)
    s = pj.CaseSettings.from_toml(_config(tmp_path, GOOD))
    stored = tmp_path / "out" / "settings.json"
    stored.parent.mkdir()
    record_case_settings(s, stored, resume=False)
    record_case_settings(s, stored, resume=True)  # unchanged: accepted
    _polar_files(tmp_path, cd0_b=0.016)  # B's drag edited
    edited = pj.CaseSettings.from_toml(_config(tmp_path, GOOD))
    with pytest.raises(ValueError, match="rotor"):
        record_case_settings(edited, stored, resume=True)


# ---------------------------------------------------------------------------------------
# the example: DJI 9443 against the rotor-table validation path
# ---------------------------------------------------------------------------------------
def test_dji9443_config_gives_the_rotor_table_path(reference_dir):
    """experiments/dji9443_climb.toml against read_rotor_tables(DJI9443.csv).rotor(20), what
    experiments/validate_rotors.py evaluates (same 20 stations). The design's six PCHIP points
    cannot follow the tables' piecewise-linear chord and twist, so the comparison is of the
    section data and of the BEMT with the tables' chord and twist on the config's polars:
    same r and alpha -> same cl, cd (1e-12); same camber lines; hover C_T at 5400 rpm within
    1e-6 relative (measured equal to round-off, 0.07804). The config's own baseline (six
    points) is within 3 % of it (measured -2.0 %)."""
    import equinox as eqx

    from proprotor_jax.io.rotor_tables import read_rotor_tables

    s = pj.CaseSettings.from_toml(EXPERIMENTS / "dji9443_climb.toml")
    assert len(s.rotor.sections) == 7 and s.num_stations == 20
    tab = read_rotor_tables(GEOMETRY / "DJI9443.csv")
    design = s.rotor.baseline_design(5400.0)
    mine = case_rotor(design, s)
    theirs, camber = tab.rotor(20)
    np.testing.assert_allclose(np.asarray(mine.radii), np.asarray(theirs.radii), rtol=1e-14)
    alpha = np.deg2rad(np.linspace(-30.0, 30.0, 241))
    for i in range(20):
        for k in (0, 1):
            np.testing.assert_allclose(np.asarray(mine.polar[i](alpha, 3e4)[k]),
                                       np.asarray(theirs.polar[i](alpha, 3e4)[k]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.rotor.camber_lines(20), camber, rtol=0, atol=1e-12)
    air = case_air(s)
    omega = 5400.0 * 2 * np.pi / 60

    def ct(rotor):
        thrust = float(pj.bemt.solve(rotor, v_inf=0.0, omega=omega, air=air).thrust)
        return thrust / (s.density * 90.0**2 * 0.24**4)

    reference = ct(theirs)
    on_tables = ct(eqx.tree_at(lambda r: (r.chord, r.twist), mine, (theirs.chord, theirs.twist)))
    baseline = ct(mine)
    print(f"DJI 9443 hover 5400 rpm C_T: rotor tables {reference:.6f}, config sections on the tables' "
          f"blade {on_tables:.6f}, config baseline (6 PCHIP points) {baseline:.6f} "
          f"({baseline / reference - 1:+.2%})")
    assert on_tables == pytest.approx(reference, rel=1e-6)
    assert baseline == pytest.approx(reference, rel=0.03)


def test_dji9443_lattice_takes_the_contours(reference_dir):
    """A tiny lattice (6 stations, 2 chordwise panels, one revolution of 8 steps, axial wake)
    of the DJI config's baseline at 5400 rpm: with the contours' camber lines it makes more
    thrust than with flat sections (the same polars), so the contours reach the lattice
    (measured 1.95 N against 1.40 N)."""
    s = pj.CaseSettings.from_toml(EXPERIMENTS / "dji9443_climb.toml").replace(
        model="uvlm", num_stations=6, num_revolutions=1, steps_per_revolution=8, num_chordwise_panels=2,
        wake_velocity="axial")
    flat_sections = tuple(SectionConfig(x.fraction, x.polar) for x in s.rotor.sections)
    flat = s.replace(rotor=dataclasses.replace(s.rotor, sections=flat_sections))
    assert s.rotor.camber_lines(6).shape == (6, CAMBER_POINTS) and flat.rotor.camber_lines(6) is None
    design = s.rotor.baseline_design(s.initial_rpm)
    rotor = case_rotor(design, s)
    thrust = {name: float(rotor_aerodynamics(rotor, design.omega, case)["thrust"])
              for name, case in (("contours", s), ("flat", flat))}
    print(f"tiny lattice thrust: {thrust}")
    assert np.isfinite(thrust["contours"]) and thrust["contours"] > 1.2 * thrust["flat"] > 0


def test_span_interval_and_blend_weights(tmp_path):
    """span_interval's (k, w) by hand at, between and beyond the sections; blend_polars
    rejects a weight outside [0, 1] and returns the end polars themselves at w = 0 and 1."""
    from proprotor_jax.sections import blend_polars, span_interval

    f = [0.2, 0.5, 1.0]
    assert span_interval(f, 0.35) == (0, pytest.approx(0.5))
    assert span_interval(f, 0.6) == (1, pytest.approx(0.2))
    assert span_interval(f, 0.1) == (0, 0.0) and span_interval(f, 1.0) == (1, 1.0)
    assert span_interval([0.4], 0.9) == (0, 0.0)
    pa_file, pb_file = _polar_files(tmp_path)
    pa, pb = pj.Polar.from_file(pa_file), pj.Polar.from_file(pb_file)
    assert blend_polars(pa, pb, 0.0) is pa and blend_polars(pa, pb, 1.0) is pb
    for bad in (-0.1, 1.5, float("nan")):
        with pytest.raises(ValueError, match="weight"):
            blend_polars(pa, pb, bad)
