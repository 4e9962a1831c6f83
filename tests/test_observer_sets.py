"""Observer sets in configs (proprotor_jax.observer_sets): an arc, a hemisphere and a ground
grid expand to points with the geometry their keys state (radius, angles from the axis, the
ground plane), in a single-point case ([acoustics] noise_observers) and at a multi-point
operating point (observers); bad tables are refused naming the file and the key."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

import proprotor_jax as pj
from proprotor_jax.observer_sets import observers_from_config
from proprotor_jax.settings import CaseSettings

STUDY = pathlib.Path(__file__).resolve().parents[1] / "experiments" / "multipoint" / "hover_cruise.toml"


def test_arc_points_lie_on_the_radius_at_the_angles_from_the_axis():
    pts = np.asarray(observers_from_config({"kind": "arc", "radius": 5.0, "angles_deg": [30, 90, 150],
                                            "plane": "xz", "centre": [0.0, 0.0, 1.0]}, "k"))
    rel = pts - [0.0, 0.0, 1.0]
    assert pts.shape == (3, 3)
    np.testing.assert_allclose(np.linalg.norm(rel, axis=1), 5.0, rtol=1e-14)
    np.testing.assert_allclose(np.rad2deg(np.arccos(rel[:, 0] / 5.0)), [30, 90, 150], atol=1e-12)
    np.testing.assert_allclose(rel[:, 1], 0.0, atol=1e-15)  # in the x-z plane


def test_hemisphere_and_ground_grid_geometry():
    hemi = np.asarray(observers_from_config({"kind": "hemisphere", "radius": 3.0, "num_polar": 4,
                                             "num_azimuthal": 6, "side": -1}, "k"))
    assert hemi.shape == (24, 3)
    np.testing.assert_allclose(np.linalg.norm(hemi, axis=1), 3.0, rtol=1e-14)
    assert np.all(hemi[:, 0] <= 1e-12)  # the upstream half
    grid = np.asarray(observers_from_config({"kind": "ground_grid", "height": 10.0, "x_range": [-20, 20],
                                             "lateral_range": [-5, 5], "num_x": 5, "num_lateral": 3}, "k"))
    assert grid.shape == (15, 3)
    np.testing.assert_allclose(grid[:, 2], -10.0)
    assert sorted(set(np.round(grid[:, 0], 9))) == [-20.0, -10.0, 0.0, 10.0, 20.0]


def test_a_case_config_with_an_arc_equals_its_explicit_list(tmp_path):
    arc = ('[case]\nname = "arc"\n[acoustics.noise_observers]\nkind = "arc"\nradius = 5.0\n'
           'angles_deg = [45.0, 90.0]\n')
    explicit = ('[case]\nname = "arc"\n[acoustics]\nnoise_observers = [[3.5355339059327378, 3.5355339059327373, 0.0],'
                ' [3.061616997868383e-16, 5.0, 0.0]]\n')
    (tmp_path / "a.toml").write_text(arc)
    (tmp_path / "b.toml").write_text(explicit)
    a, b = CaseSettings.from_toml(tmp_path / "a.toml"), CaseSettings.from_toml(tmp_path / "b.toml")
    np.testing.assert_allclose(np.asarray(a.noise_observers), np.asarray(b.noise_observers), atol=1e-12)
    assert len(a.noise_observers) == 2


def test_a_multipoint_point_takes_a_hemisphere(tmp_path):
    text = STUDY.read_text().replace('"../data/', f'"{STUDY.parent.parent}/data/')
    old = "observers = [[4.3456, 2.2735, 2.7095]]\nobserver_moves_with_rotor = true\n\n[[operating_point]]"
    assert old in text
    text = text.replace(old, 'observer_moves_with_rotor = true\nobservers = { kind = "hemisphere", radius = 4.0, '
                             'num_polar = 3, num_azimuthal = 8 }\n\n[[operating_point]]')
    path = tmp_path / "mp.toml"
    path.write_text(text)
    hover = pj.read_multipoint_config(path).point("hover")
    assert len(hover.observers) == 24
    np.testing.assert_allclose(np.linalg.norm(np.asarray(hover.observers), axis=1), 4.0, rtol=1e-14)


@pytest.mark.parametrize("table, message", [
    ('kind = "spiral"', r"noise_observers\.kind must be one of"),
    ('kind = "arc"\nradius = 5.0', r"noise_observers: missing keys \['angles_deg'\]"),
    ('kind = "arc"\nradius = 5.0\nangles_deg = [90.0]\ncolour = "red"', r"noise_observers: unknown keys \['colour'\]"),
    ('kind = "arc"\nradius = "far"\nangles_deg = [90.0]', r"noise_observers\.radius must be a finite number"),
    ('kind = "arc"\nradius = -1.0\nangles_deg = [90.0]', r"noise_observers: radius must be > 0"),
    ('kind = "arc"\nradius = 1.0\nangles_deg = [90.0]\nplane = "yz"', r"noise_observers: plane must be"),
    ('kind = "hemisphere"\nradius = 2.0\nside = 0', r"noise_observers: side must be"),
    ('kind = "ground_grid"\nheight = 5.0\nx_range = [0.0]\nlateral_range = [-1.0, 1.0]',
     r"noise_observers: x_range must have 2 entries"),
])
def test_bad_observer_sets_name_the_file_and_key(tmp_path, table, message):
    path = tmp_path / "bad.toml"
    path.write_text(f'[case]\nname = "bad"\n[acoustics.noise_observers]\n{table}\n')
    with pytest.raises(ValueError, match=rf"bad\.toml.*acoustics\.{message}"):
        CaseSettings.from_toml(path)
