"""Atmosphere, Polar parsing and lookup, Design/Rotor validation and the baseline geometry."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.interpolate as si
from conftest import assert_gradient_matches, central_difference_study, read_csv

import proprotor_jax as pj


def test_atmosphere_defaults_and_validation():
    air = pj.Atmosphere()
    assert (air.density, air.speed_of_sound, air.viscosity) == (1.225, 340.294, 1.7894e-5)
    for kw in ({"density": -1.0}, {"speed_of_sound": 0.0}, {"viscosity": float("nan")}):
        with pytest.raises(ValueError, match=list(kw)[0]):
            pj.Atmosphere(**kw)


def test_polar_from_ccblade_file_matches_scipy_akima(reference_dir):
    path = reference_dir / "bemt/airfoils/naca4412_ccbladejl.dat"
    polar = pj.Polar.from_file(path, angle_unit="rad")
    data = np.loadtxt(path, skiprows=3)
    aq = np.linspace(-0.5, 0.5, 301)
    cl, cd = polar(aq)
    np.testing.assert_allclose(np.asarray(cl), si.Akima1DInterpolator(data[:, 0], data[:, 1])(aq), atol=1e-12)
    np.testing.assert_allclose(np.asarray(cd), si.Akima1DInterpolator(data[:, 0], data[:, 2])(aq), atol=1e-12)


def test_polar_reynolds_interpolation_hits_rows_and_clamps(reference_dir):
    polar = jax.jit(pj.naca0012().__call__)  # eager op-by-op dispatch is slow; one compile
    raw = read_csv(reference_dir / "bemt/airfoils/naca0012_neuralfoil_360.csv")
    for re in (5e4, 2e5, 1e6):
        rows = {k: v[raw["Re"] == re] for k, v in raw.items()}
        cl, cd = polar(np.deg2rad(rows["alpha_deg"]), re)
        np.testing.assert_allclose(np.asarray(cl), rows["CL"], atol=1e-12)
        np.testing.assert_allclose(np.asarray(cd), rows["CD"], atol=1e-12)
    # clamped outside the table: below 5e4 equals 5e4, above 1e6 equals 1e6
    a = np.deg2rad(4.0)
    assert float(polar(a, 1e4)[0]) == pytest.approx(float(polar(a, 5e4)[0]), abs=1e-14)
    assert float(polar(a, 5e6)[1]) == pytest.approx(float(polar(a, 1e6)[1]), abs=1e-14)
    # between rows the value lies between the neighbouring rows (PCHIP does not overshoot)
    lo, hi = float(polar(a, 2e5)[1]), float(polar(a, 3e5)[1])
    mid = float(polar(a, 2.45e5)[1])
    assert min(lo, hi) <= mid <= max(lo, hi)


def test_polar_gradient_in_alpha_and_reynolds():
    polar = pj.naca0012()
    x0 = np.array([np.deg2rad(3.3), np.log(2.7e5)])
    f = jax.jit(lambda x: jnp.stack(polar(x[0], jnp.exp(x[1]))))
    for d in (np.array([1.0, 0.0]), np.array([0.0, 1.0])):
        exact = jax.jacfwd(f)(jnp.asarray(x0)) @ d
        exact_rev = jnp.stack([jax.grad(lambda x, i=i: f(x)[i])(jnp.asarray(x0)) @ d for i in range(2)])
        np.testing.assert_allclose(np.asarray(exact), np.asarray(exact_rev), rtol=1e-12)
        assert_gradient_matches(exact_rev, central_difference_study(f, x0, d, steps=(1e-4, 1e-5, 1e-6)),
                                1e-6, label="polar")


def test_polar_bad_input(tmp_path):
    bad = tmp_path / "bad.dat"
    bad.write_text("info\nnot-a-number\n0\n0 0 0\n1 1 1\n")
    with pytest.raises(ValueError, match="path"):
        pj.Polar.from_file(bad)
    bad.write_text("info\n1e5\n0\n0 0.1 0.01\n1 x 0.01\n2 0.3 0.02\n")
    with pytest.raises(ValueError, match="path"):
        pj.Polar.from_file(bad)
    with pytest.raises(ValueError, match="path"):
        pj.Polar.from_file(tmp_path / "missing.dat")
    with pytest.raises(ValueError, match="angle_unit"):
        pj.Polar.from_file(bad, angle_unit="grad")
    csv = tmp_path / "bad.csv"
    csv.write_text("alpha,Re,CL\n0,1e5,0.1\n")
    with pytest.raises(ValueError, match="path"):
        pj.Polar.from_csv(csv)
    with pytest.raises(ValueError, match="alpha"):
        pj.Polar(alpha=[0.0, 0.0, 1.0], cl=[0, 0, 1], cd=[0, 0, 0])
    with pytest.raises(ValueError, match="cl"):
        pj.Polar(alpha=[0.0, 1.0], cl=[0.0, np.nan], cd=[0, 0])


def test_baseline_design_and_rotor():
    d = pj.baseline_design()
    assert float(d.omega) == pytest.approx(7000 * 2 * np.pi / 60)
    np.testing.assert_allclose(np.asarray(d.cp_radii) / 0.3048, [0.2, 0.36, 0.52, 0.68, 0.84, 1.0])
    np.testing.assert_allclose(np.asarray(d.chord_cp), 1.5 * 0.0254)
    np.testing.assert_allclose(np.asarray(d.twist_cp), np.arctan(16 * 0.0254 / (2 * np.pi * np.asarray(d.cp_radii))))
    rotor = pj.rotor_from_design(d, num_stations=20)
    r = np.asarray(rotor.radii)
    assert r.shape == (20,) and r[0] > 0.06096 and r[-1] < 0.3048
    np.testing.assert_allclose(np.diff(r), (0.3048 - 0.06096) / 20)
    np.testing.assert_allclose(np.asarray(rotor.segment_lengths()).sum(), 0.3048 - 0.06096)
    # twist at the stations is PCHIP through the control points (as SciPy)
    ref = si.PchipInterpolator(np.asarray(d.cp_radii), np.asarray(d.twist_cp))(r)
    np.testing.assert_allclose(np.asarray(rotor.twist), ref, rtol=1e-12)


def _rotor_kwargs():
    return dict(radii=np.linspace(0.1, 0.9, 5), chord=np.full(5, 0.1), twist=np.full(5, 0.2),
                hub_radius=0.05, tip_radius=1.0, num_blades=3)


@pytest.mark.parametrize(
    "change, name",
    [
        ({"chord": np.array([0.1, -0.1, 0.1, 0.1, 0.1])}, "chord"),
        ({"radii": np.linspace(0.01, 0.9, 5)}, "radii"),
        ({"radii": np.linspace(0.1, 1.2, 5)}, "radii"),
        ({"twist": np.array([0.1, np.nan, 0.1, 0.1, 0.1])}, "twist"),
        ({"num_blades": 0}, "num_blades"),
        ({"num_blades": 2.5}, "num_blades"),
        ({"hub_radius": 1.0}, "hub_radius"),
        ({"chord": np.full(4, 0.1)}, "chord"),
        ({"polar": "naca"}, "polar"),
    ],
)
def test_rotor_bad_input(change, name):
    kw = _rotor_kwargs()
    kw.update(change)
    with pytest.raises(ValueError, match=name):
        pj.Rotor(**kw)


def test_design_bad_input():
    d = pj.baseline_design()
    with pytest.raises(ValueError, match="omega"):
        pj.Design(-1.0, d.chord_cp, d.twist_cp)
    with pytest.raises(ValueError, match="chord_cp"):
        pj.Design(d.omega, -d.chord_cp, d.twist_cp)
    with pytest.raises(ValueError, match="twist_cp"):
        pj.Design(d.omega, d.chord_cp, d.twist_cp[:4])


def test_polar_lookup_matches_scipy_between_rows_and_outside_the_table():
    """Akima in alpha per row (SciPy Akima1DInterpolator, extrapolating) then PCHIP across the
    rows in log10 Re (SciPy PchipInterpolator, Re clamped to the table): random angles over and
    beyond +-180 deg, tabulated angles hit exactly, Re between, on and outside the rows."""
    polar = pj.naca0012()
    rng = np.random.default_rng(1)
    alpha = rng.uniform(-3.5, 3.5, 1500)
    knots_a = np.asarray(polar.alpha)
    alpha[:200] = knots_a[rng.integers(0, knots_a.size, 200)]
    log_re = np.asarray(polar.log10_reynolds)
    re = 10 ** rng.uniform(log_re[0] - 0.4, log_re[-1] + 0.3, alpha.size)
    re[:60] = 10 ** log_re[rng.integers(0, log_re.size, 60)]
    cl, cd = jax.jit(polar.__call__)(alpha, re)
    q = np.clip(np.log10(re), log_re[0], log_re[-1])
    for got, table in ((cl, polar.cl_table), (cd, polar.cd_table)):
        table = np.asarray(table)
        rows = np.stack([si.Akima1DInterpolator(knots_a, row)(alpha, extrapolate=True) for row in table])
        want = np.array([si.PchipInterpolator(log_re, rows[:, i])(q[i]) for i in range(alpha.size)])
        np.testing.assert_allclose(np.asarray(got), want, rtol=0, atol=1e-12)
    # a per-station Reynolds number (n, 1) against (n, m) angles gives the broadcast result
    a2 = jnp.asarray(rng.uniform(-0.5, 1.5, (6, 5)))
    re2 = jnp.asarray(10 ** rng.uniform(4.5, 6.2, (6, 1)))
    narrow, wide = polar(a2, re2), polar(a2, jnp.broadcast_to(re2, (6, 5)))
    np.testing.assert_array_equal(np.asarray(narrow[0]), np.asarray(wide[0]))
    np.testing.assert_array_equal(np.asarray(narrow[1]), np.asarray(wide[1]))


def test_baseline_design_can_be_built_inside_jit():
    """The baseline is data: building it inside a traced function gives the same numbers
    (it used to convert a traced array to NumPy and fail)."""
    eager = pj.baseline_design()
    traced = jax.jit(lambda: pj.baseline_design().twist_cp)()
    np.testing.assert_array_equal(np.asarray(traced), np.asarray(eager.twist_cp))
    # and it is the study's 16-inch pitch: tan(theta) = P / (2 pi r)
    np.testing.assert_allclose(np.tan(np.asarray(eager.twist_cp)) * 2 * np.pi * np.asarray(eager.cp_radii),
                               16 * 0.0254, rtol=1e-14)


def test_station_lookup_equals_each_station_in_its_own_polar():
    """One polar per station, vectorized over the stations (grouped by table layout: here a
    Reynolds table, a one-row polar and a scaled copy of the table) against each station
    looked up in its own polar; a wrong station axis is refused."""
    from proprotor_jax.airfoil import station_coefficients, station_max_lift

    table = pj.naca0012()
    re = 10.0 ** np.asarray(table.log10_reynolds)
    scaled = pj.Polar(table.alpha, 1.1 * np.asarray(table.cl_table), np.asarray(table.cd_table), reynolds=re)
    one_row = pj.Polar(table.alpha, np.asarray(table.cl_table)[2], np.asarray(table.cd_table)[2])
    polars = [table, one_row, scaled, table, one_row]
    alpha = np.deg2rad(np.linspace(-12.0, 18.0, 15)).reshape(5, 3)
    reynolds = np.array([6e4, 2e5, 3.3e5, 8e5, 1.2e6])[:, None]
    cl, cd = jax.jit(station_coefficients)(polars, alpha, reynolds)
    cl_max = jax.jit(station_max_lift)(polars, reynolds[:, 0])
    for i, p in enumerate(polars):
        cl_i, cd_i = p(alpha[i], reynolds[i])
        np.testing.assert_allclose(np.asarray(cl[i]), np.asarray(cl_i), rtol=0, atol=1e-14)
        np.testing.assert_allclose(np.asarray(cd[i]), np.asarray(cd_i), rtol=0, atol=1e-14)
        np.testing.assert_allclose(float(cl_max[i]), float(p.max_lift(reynolds[i, 0])), rtol=0, atol=1e-14)
    with pytest.raises(ValueError, match="leading axis of 5 stations"):
        station_coefficients(polars, alpha[:4], reynolds[:4])
