"""Multi-point config reader (proprotor_jax.multipoint_config): a valid config reads; every bad
input raises ValueError naming the file and the key, before anything is compiled; the compile
key holds only what the traced function reads. No model runs: < 5 s."""

from __future__ import annotations

import pathlib

import pytest

from proprotor_jax.multipoint_config import read_multipoint_config

STUDY = pathlib.Path(__file__).resolve().parents[1] / "experiments" / "multipoint" / "hover_cruise.toml"
POLAR = (STUDY.parent.parent / "data" / "naca0012_neuralfoil_360.csv").resolve()


def write(tmp_path, old=None, new=None, text=None):
    """The study config with ``old`` replaced by ``new`` (once, and it must occur), written
    with an absolute polar path into tmp_path; returns the path."""
    text = text if text is not None else STUDY.read_text()
    text = text.replace('"../data/naca0012_neuralfoil_360.csv"', f'"{POLAR}"')
    if old is not None:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / "mp.toml"
    path.write_text(text)
    return path


def test_study_config_reads(tmp_path):
    s = read_multipoint_config(write(tmp_path))
    hover, cruise = s.point("hover"), s.point("cruise")
    assert (hover.v_inf, hover.thrust_N, hover.thrust_kind, hover.tip_mach_limit) == (0.0, 147.10, "equal", 0.6)
    assert hover.has_collective and not cruise.has_collective
    assert cruise.thrust_N == "baseline" and cruise.v_inf == pytest.approx(37.43234)
    assert [t.kind for t in s.objective.terms] == ["figure_of_merit", "efficiency"]
    assert s.rotor.num_blades == 3 and s.num_stations == 20


BAD = [
    # (old text, new text, what the message must name)
    ('name = "hover"\n', 'name = "hover"\nrpmm = 5000.0\n', "operating_point[0]: unknown keys ['rpmm']"),
    ("v_inf = 0.0\n", 'v_inf = "fast"\n', "operating_point[0].v_inf must be a float"),
    ("rpm_bounds = [3000.0, 9000.0]\ninitial_rpm = 5200.0", "rpm_bounds = [9000.0, 3000.0]\ninitial_rpm = 5200.0",
     "operating_point[0].rpm_bounds: bounds crossed"),
    ("collective_bounds_deg = [-20.0, 20.0]", "collective_bounds_deg = [20.0, -20.0]",
     "operating_point[0].collective_bounds_deg: bounds crossed"),
    ("chord_bounds = [0.0254, 0.127]", "chord_bounds = [0.127, 0.0254]", "design.chord_bounds: bounds crossed"),
    ('thrust_kind = "equal"\nthrust_N = 147.10', 'thrust_kind = "more"\nthrust_N = 147.10',
     "operating_point[0].thrust_kind must be one of"),
    ('thrust_kind = "equal"\nthrust_N = "baseline"', 'thrust_kind = "equal"\nthrust_N = -3.0',
     "operating_point[1].thrust_N must be"),
    ('point = "hover"\nweight = 0.6', 'point = "climb"\nweight = 0.6', "objective.term[0].point: no operating point named 'climb'"),
    ('point = "cruise"\nweight = 0.4', 'point = "hover"\nweight = 0.4', "objective.term[1].point: efficiency needs a flight speed"),
    ("observers = [[4.3456, 2.2735, 2.7095]]\nobserver_moves_with_rotor = true\n\n[[operating_point]]",
     "observers = [[0.0, 0.2, 0.1]]\nobserver_moves_with_rotor = true\n\n[[operating_point]]",
     "operating_point[0].observers[0] = [0.0, 0.2, 0.1] lies inside the rotor disk"),
    ("initial_collective_deg = 0.0", "initial_collective_deg = 30.0", "operating_point[0].initial_collective_deg"),
    ("tip_mach_limit = 0.6", "tip_mach_limit = 1.5", "operating_point[0].tip_mach_limit"),
    ("alpha_limit_deg = 10.0", "alpha_limit_deg = -1.0", "operating_point[0].alpha_limit_deg"),
    ("[corrections]", "[correction]", "unknown sections ['correction']"),
    ("num_stations = 20", "num_stations = 20\nnum_station = 3", "design: unknown keys ['num_station']"),
    ("num_stations = 20", "num_stations = 20.5", "design.num_stations must be a int"),
    ('kind = "weighted"', 'kind = "loudness"', "objective.kind must be one of"),
    ("reference = 0.70", "reference = 0.0", "objective.term[0].reference must be a positive"),
    ('model = "bemt"', 'model = "uvlm"', "case.model must be 'bemt'"),
    ("v_inf = 0.0\n", "v_inf = 0.0\naltitude_m = 1000.0\n", "operating_point[0].altitude_m: give the ISA altitude or"),
]


@pytest.mark.parametrize(("old", "new", "message"), BAD, ids=[b[2][:40] for b in BAD])
def test_bad_config_names_file_and_key(tmp_path, old, new, message):
    path = write(tmp_path, old, new)
    with pytest.raises(ValueError) as err:
        read_multipoint_config(path)
    text = str(err.value)
    print(text)
    assert str(path) in text
    assert message in text


def test_single_objective_efficiency_at_hover_names_objective_point(tmp_path):
    head = STUDY.read_text().split("[objective]")[0]
    tail = '[objective]\nkind = "efficiency"\npoint = "hover"\n'
    path = write(tmp_path, text=head + tail)
    with pytest.raises(ValueError, match="objective.point: efficiency needs a flight speed") as err:
        read_multipoint_config(path)
    assert str(path) in str(err.value)


def test_isa_altitude_gives_the_standard_atmosphere(tmp_path):
    """altitude_m instead of explicit air: U.S. Standard Atmosphere 1976 table values at 1000 m
    (1.1117 kg/m^3, 336.434 m/s, 1.7579e-5 Pa s) and 5000 m (0.73612 kg/m^3, 320.529 m/s,
    1.6282e-5 Pa s); sea level is the study's air."""
    from proprotor_jax.atmosphere import isa_atmosphere

    air = "density = 1.225\nspeed_of_sound = 340.294\nviscosity = 1.7894e-5\nrpm_bounds = [3000.0, 9000.0]\ninitial_rpm = 5200.0"
    s = read_multipoint_config(write(tmp_path, air, "altitude_m = 1000.0\nrpm_bounds = [3000.0, 9000.0]\ninitial_rpm = 5200.0"))
    hover = s.point("hover")
    assert hover.density == pytest.approx(1.1117, rel=1e-4)
    assert hover.speed_of_sound == pytest.approx(336.434, rel=1e-5)
    assert hover.viscosity == pytest.approx(1.7579e-5, rel=1e-4)
    high = isa_atmosphere(5000.0)
    assert (float(high.density), float(high.speed_of_sound)) == (pytest.approx(0.73612, rel=1e-4),
                                                                 pytest.approx(320.529, rel=1e-5))
    assert float(high.viscosity) == pytest.approx(1.6282e-5, rel=1e-4)
    sea = isa_atmosphere(0.0)
    assert (float(sea.density), float(sea.speed_of_sound), float(sea.viscosity)) == (
        pytest.approx(1.225, rel=1e-6), pytest.approx(340.294, rel=1e-6), pytest.approx(1.7894e-5, rel=1e-4))
    with pytest.raises(ValueError, match="altitude_m: altitude must be a number in"):
        read_multipoint_config(write(tmp_path, air, "altitude_m = 20000.0\nrpm_bounds = [3000.0, 9000.0]\ninitial_rpm = 5200.0"))


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ValueError, match="config: no file at"):
        read_multipoint_config(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[case\n")
    with pytest.raises(ValueError, match="not valid TOML"):
        read_multipoint_config(bad)


def test_compile_key_excludes_host_only_fields(tmp_path):
    s = read_multipoint_config(write(tmp_path))
    hover = s.point("hover")
    host_only = s.replace(name="other", description="x", stationarity_tol=1e-3, maxiter=5,
                          objective=s.objective.with_weights([0.1, 0.9]), chord_bounds=(0.02, 0.2),
                          points=(hover.__class__(**{**hover.__dict__, "thrust_N": 120.0, "description": "renamed",
                                                     "tip_mach_limit": 0.5, "rpm_bounds": (2000.0, 8000.0)}),
                                  s.point("cruise")))
    assert host_only.compile_key() == s.compile_key()
    moved = s.replace(points=(hover.__class__(**{**hover.__dict__, "v_inf": 5.0}), s.point("cruise")))
    assert moved.compile_key() != s.compile_key()
    louder = s.replace(points=(hover.__class__(**{**hover.__dict__, "oaspl_limit_db": 70.0}), s.point("cruise")))
    assert louder.compile_key() != s.compile_key()  # the OASPL is then differentiated: another program
