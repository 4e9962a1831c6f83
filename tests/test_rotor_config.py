"""The [rotor] section of a config: a typed, frozen, validating RotorConfig; the problem uses
the config's rotor (blades, radii, polar, control points, baseline); only what changes the
traced function keys the compiled functions."""

from __future__ import annotations

import json
import pathlib
import re
import shutil

import numpy as np
import pytest

import proprotor_jax as pj
from proprotor_jax import problem
from proprotor_jax.settings import CaseSettings, RotorConfig

REPO = pathlib.Path(__file__).resolve().parents[1]
EXPERIMENTS = REPO / "experiments"

ROTOR = """
[rotor]
num_blades = 3
tip_radius = 0.3048
hub_radius = 0.06096
precone_deg = 0.0
polar = "data/naca0012_neuralfoil_360.csv"
num_control_points = 6
control_point_fractions = [0.2, 0.36, 0.52, 0.68, 0.84, 1.0]
reference_chord = 0.0381

[rotor.baseline]
chord_cp = [0.0381, 0.0381, 0.0381, 0.0381, 0.0381, 0.0381]
pitch = 0.4064
"""


def _config(tmp_path, rotor=ROTOR, name="rotor.toml", extra=""):
    if not (tmp_path / "data").is_dir():
        shutil.copytree(EXPERIMENTS / "data", tmp_path / "data")
    path = tmp_path / name
    path.write_text(f'[case]\nname = "mine"\nmodel = "bemt"\n{extra}{rotor}')
    return path


#: the case configs with the polar's "tensor" rule between its Reynolds rows
TENSOR_RULE_CASES = ("case6", "case5_total_noise", "case5_total_noise_10db")


def test_repository_configs_describe_the_study_rotor():
    """Every case config has the study's rotor; it equals RotorConfig() but for the polar's
    path (experiments/data instead of the package copy), whose contents are the same, and for
    the rule between the polar's Reynolds rows of TENSOR_RULE_CASES ("tensor": the default
    stalled SLSQP on case 6, docs/studies.md)."""
    for path in sorted(EXPERIMENTS.glob("case*.toml")):
        if "[rotor]" not in path.read_text():
            continue  # experiments/case5_total_noise.toml until its run ends
        rotor = CaseSettings.from_toml(path).rotor
        rule = "tensor" if path.stem in TENSOR_RULE_CASES else "pchip"
        assert rotor == RotorConfig(polar=str(EXPERIMENTS / "data" / "naca0012_neuralfoil_360.csv"),
                                    reynolds_interpolation=rule), path
        assert pathlib.Path(rotor.polar).read_bytes() == pathlib.Path(RotorConfig().polar).read_bytes()
    base = RotorConfig().baseline_design(7000.0)
    ref = pj.baseline_design()
    for name in ("omega", "chord_cp", "twist_cp", "cp_radii"):
        np.testing.assert_array_equal(getattr(base, name), getattr(ref, name), err_msg=name)


@pytest.mark.parametrize(("old", "new", "key"), [
    ("num_blades = 3", "num_blades = 3\nblades = 3", "blades"),                       # unknown key
    ("pitch = 0.4064", "pitch = 0.4064\ntwist = 1.0", "twist"),                      # unknown in baseline
    ("num_blades = 3", 'num_blades = "3"', "num_blades"),                             # wrong type
    ("tip_radius = 0.3048", 'tip_radius = "big"', "tip_radius"),
    ("control_point_fractions = [0.2,", 'control_point_fractions = ["a",', "control_point_fractions"),
    ('polar = "data/naca0012_neuralfoil_360.csv"', 'polar = "data/nowhere.csv"', "polar"),  # missing file
    ("hub_radius = 0.06096", "hub_radius = 0.4", "hub_radius"),                      # hub >= tip
    ("[0.2, 0.36,", "[0.1, 0.36,", "control_point_fractions"),                       # inside the hub
    ("0.84, 1.0]", "0.84, 1.1]", "control_point_fractions"),                         # beyond the tip
    ("num_control_points = 6", "num_control_points = 5", "num_control_points"),
    ("chord_cp = [0.0381, 0.0381,", "chord_cp = [0.0381,", "chord_cp"),
    ("pitch = 0.4064", "pitch = 0.4064\ntwist_cp_deg = [1, 2, 3, 4, 5, 6]", "baseline"),
    ("reference_chord = 0.0381\n", "", "reference_chord"),                           # missing key
])
def test_bad_rotor_names_the_file_and_the_key(tmp_path, old, new, key):
    text = ROTOR.replace(old, new)
    assert text != ROTOR
    path = _config(tmp_path, text)
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}.*{key}"):
        CaseSettings.from_toml(path)


def test_crossed_bounds_and_a_coned_lattice_name_the_file_and_the_key(tmp_path):
    path = _config(tmp_path, extra="[design]\nchord_bounds = [0.1, 0.05]\n")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}.*chord_bounds"):
        CaseSettings.from_toml(path)
    coned = _config(tmp_path, ROTOR.replace("precone_deg = 0.0", "precone_deg = 2.0"), "coned.toml")
    assert CaseSettings.from_toml(coned).rotor.precone == pytest.approx(np.deg2rad(2.0))
    lattice = coned.read_text().replace('model = "bemt"', 'model = "uvlm"')
    coned.write_text(lattice)
    with pytest.raises(ValueError, match=rf"{re.escape(str(coned))}.*precone_deg"):
        CaseSettings.from_toml(coned)


def test_another_rotor_from_its_config(tmp_path):
    """A rotor that is not the study's (4 blades, 5 control points, listed baseline twist,
    another radius): the design vector has 1 + 2 x 5 entries and the problem evaluates it on
    that rotor."""
    fractions = [0.25, 0.45, 0.65, 0.85, 1.0]
    twist = [40.0, 30.0, 22.0, 17.0, 14.0]
    rotor = (ROTOR.replace("num_blades = 3", "num_blades = 4")
             .replace("tip_radius = 0.3048", "tip_radius = 0.25").replace("hub_radius = 0.06096", "hub_radius = 0.05")
             .replace("num_control_points = 6", "num_control_points = 5")
             .replace("[0.2, 0.36, 0.52, 0.68, 0.84, 1.0]", str(fractions))
             .replace("chord_cp = [0.0381, 0.0381, 0.0381, 0.0381, 0.0381, 0.0381]", "chord_cp = [0.03, 0.035, 0.035, 0.03, 0.026]")
             .replace("pitch = 0.4064", f"twist_cp_deg = {twist}"))
    path = _config(tmp_path, rotor)
    prob = pj.DesignProblem.from_config(path, track_oaspl=False)
    assert prob.num_variables == 11
    assert prob.control_point_groups() == [[1, 2, 3, 4, 5], [6, 7, 8, 9, 10]]
    x = prob.initial_point()
    design = prob.design_from_x(x)
    np.testing.assert_allclose(design.cp_radii, 0.25 * np.asarray(fractions), rtol=1e-15)
    np.testing.assert_allclose(design.twist_cp, np.deg2rad(twist), rtol=1e-12)
    rotor_now = problem.case_rotor(design, prob.settings)
    assert rotor_now.num_blades == 4 and float(rotor_now.tip_radius) == 0.25
    out = prob.evaluate(x)
    direct = pj.bemt.solve(rotor_now, v_inf=prob.settings.v_inf, omega=design.omega,
                           air=pj.Atmosphere(prob.settings.density, prob.settings.speed_of_sound,
                                             prob.settings.viscosity), iterations=40)
    assert out["thrust"] == pytest.approx(float(direct.thrust), rel=1e-12)
    assert out["thrust"] > 0
    _, _, df, dg = prob.objective_and_constraints(x)
    assert df.shape == (11,) and dg.shape == (1, 11)


def test_edits_that_do_not_change_the_model_share_the_compilation(case1_problem):
    """name, description, design sources, targets and optimizer options are not part of
    the compile key; a model setting is."""
    s = case1_problem.settings
    same = s.replace(name="renamed", description="edited", maxiter=3, stationarity_tol=1e-3,
                     feasibility_tol=1e-3, method="auglag", thrust_target=50.0, oaspl_reduction_db=9.0,
                     reference_design="baseline")
    assert s.compile_key() == same.compile_key()
    for make in (lambda t: problem._compiled_values(t, False, False),  # noqa: SLF001
                 lambda t: problem._compiled_outputs_and_jacobian(t, False, False)):  # noqa: SLF001
        assert make(s) is make(same)
    assert s.compile_key() != s.replace(ks_rho=50.0).compile_key()
    assert s.compile_key() != s.replace(rotor=RotorConfig(num_blades=4)).compile_key()
    assert problem._compiled_values(s, False, False) is not problem._compiled_values(  # noqa: SLF001
        s.replace(v_inf=30.0), False, False)


def test_case6_wing_from_its_config(tmp_path):
    """case6.toml describes the study's wing in [wing] (equal to WingConfig(), so the committed
    result's settings compare equal); a bad [wing] names the file and the key."""
    from proprotor_jax.settings import WingConfig

    s = CaseSettings.from_toml(EXPERIMENTS / "case6.toml")
    assert s.wing and s.wing_geometry == WingConfig()
    text = (EXPERIMENTS / "case6.toml").read_text()
    shutil.copytree(EXPERIMENTS / "data", tmp_path / "data")
    for old, new, key in (("chord = 0.2801112", "chord = -0.1", "chord"),
                          ("incidence_deg = 5.0 ", "incidence_deg = 5.0\nsweep_deg = 1.0 ", "sweep_deg"),
                          ("tip_leading_edge = [0.0762, 0.0, 0.0]", "tip_leading_edge = [0.0762, 0.0]",
                           "tip_leading_edge")):
        assert old in text
        path = tmp_path / "wing.toml"
        path.write_text(text.replace(old, new))
        with pytest.raises(ValueError, match=rf"{re.escape(str(path))}.*wing.*{key}"):
            CaseSettings.from_toml(path)


def test_committed_settings_stay_resumable(tmp_path):
    """Every committed results folder's settings.json (written before [rotor] and [wing]
    existed) compares equal with its config today: a resume is not refused. Checked on a
    mirror of experiments/ (the check rewrites settings.json)."""
    from proprotor_jax.resume_guard import record_case_settings

    mirror = tmp_path / "experiments"
    shutil.copytree(EXPERIMENTS / "data", mirror / "data")
    for config in EXPERIMENTS.glob("*.toml"):
        shutil.copy(config, mirror / config.name)
    checked = []
    for stored in sorted(EXPERIMENTS.glob("results/*/settings.json")):
        folder = mirror / "results" / stored.parent.name
        folder.mkdir(parents=True)
        shutil.copy(stored, folder / "settings.json")
        name = json.loads(stored.read_text())["name"]
        settings = CaseSettings.from_toml(mirror / f"{name}.toml")
        record_case_settings(settings, folder / "settings.json", resume=True)
        checked.append(name)
    assert {"case1", "case2", "case3", "case6"} <= set(checked)
    # another rotor is another problem; so is another polar file's content at the same path
    case1 = CaseSettings.from_toml(mirror / "case1.toml")
    folder = mirror / "results" / "case1"
    shutil.copy(EXPERIMENTS / "results" / "case1" / "settings.json", folder / "settings.json")
    with pytest.raises(ValueError, match="rotor"):
        record_case_settings(case1.replace(rotor=RotorConfig(num_blades=4)), folder / "settings.json",
                                resume=True)
    record_case_settings(case1, folder / "settings.json", resume=False)  # records today's rotor
    polar = mirror / "data" / "naca0012_neuralfoil_360.csv"
    polar.write_text(polar.read_text() + "\n# edited\n")
    with pytest.raises(ValueError, match="rotor"):
        record_case_settings(case1, folder / "settings.json", resume=True)


def test_sweep_start_points_follow_the_base_rotor(tmp_path):
    """A sweep's start points have the base config's design-vector length (1 + 2 n_cp); the
    rotor is not a sweep setting."""
    from proprotor_jax.sweeps import SweepSpec

    rotor = (ROTOR.replace("num_control_points = 6", "num_control_points = 4")
             .replace("[0.2, 0.36, 0.52, 0.68, 0.84, 1.0]", "[0.2, 0.5, 0.75, 1.0]")
             .replace("chord_cp = [0.0381, 0.0381, 0.0381, 0.0381, 0.0381, 0.0381]", "chord_cp = [0.04, 0.04, 0.035, 0.03]"))
    base = _config(tmp_path, rotor, "four.toml")
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'[sweep]\nbase = "{base.name}"\n[starts]\nrandom = 2\npoints = [[0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]]\n')
    tasks = SweepSpec.from_toml(sweep).tasks()
    assert [len(t.x0) for t in tasks] == [9, 9, 9]
    sweep.write_text(f'[sweep]\nbase = "{base.name}"\n[starts]\npoints = [[0.5, 0.5, 0.5]]\n')
    with pytest.raises(ValueError, match=r"sweep\.toml.*starts\.points\[0\].*9"):
        SweepSpec.from_toml(sweep)
    sweep.write_text(f'[sweep]\nbase = "{base.name}"\n[settings]\nrotor = 1\n[starts]\nrandom = 1\n')
    with pytest.raises(ValueError, match=r"sweep\.toml.*rotor"):
        SweepSpec.from_toml(sweep)
