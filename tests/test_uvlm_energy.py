"""Energy conservation of the potential-flow lattice over the whole design space.

With every strip correction off the lattice is an inviscid model, and no inviscid rotor beats
the actuator disk: for thrust T > 0 at flight speed V its efficiency T V / (Q Omega) lies
below the Froude ideal 2 / (1 + sqrt(1 + T / (rho V^2 A / 2))), and whatever the thrust the
induced power Q Omega - T V is not negative (the air cannot hand energy to a passive rotor
beyond what the rotor takes out of it). Checked at 100 seeded random designs within the
study's bounds, at the study's baseline and at every committed vortex-lattice optimum
(experiments/results/case2..case6; coarse lattice in the default run, the cases' converged mesh
in a slow test). A violation is a modelling error (the flat-plate strips of an
earlier lattice gave eta = 6.5 on a wide-root design; docs/theory.md).

Also: the default vortex cores do not depend on the design (the wake core is a fixed length
per rotor, the bound cores follow the local panel size only).
"""

import json

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import REPO_ROOT

import proprotor_jax as pj
from proprotor_jax.geometry import TIP_RADIUS
from proprotor_jax.uvlm.simulate import WAKE_CORE_PER_TIP_RADIUS

V = 37.43234
AIR = pj.Atmosphere(1.225, 340.294, 1.7894e-5)
BOUNDS = dict(rpm=(3000.0, 9000.0), chord=(0.0254, 0.127), twist_deg=(5.0, 85.0))
COARSE = dict(num_stations=8, num_chord=4, num_revolutions=2, steps_per_revolution=12)
# the cases' mesh (experiments/case2.toml): 40 tip-clustered strips, smoothed wake convection
PAPER = dict(num_stations=40, num_chord=8, num_revolutions=3, steps_per_revolution=20,
             span_spacing="tip_cosine", convection_core_radius=0.03 * TIP_RADIUS)


def random_designs(count, seed=0):
    rng = np.random.default_rng(seed)
    base = pj.baseline_design()
    out = []
    for _ in range(count):
        rpm = rng.uniform(*BOUNDS["rpm"])
        chord = rng.uniform(*BOUNDS["chord"], size=6)
        twist = np.deg2rad(rng.uniform(*BOUNDS["twist_deg"], size=6))
        out.append(pj.Design(pj.rpm_to_omega(rpm), chord, twist, base.cp_radii))
    return out


def committed_optima():
    """The final designs of the committed vortex-lattice cases (result.json of cases 2-6)."""
    out = []
    for case in ("case2", "case3", "case4", "case5", "case6"):
        path = REPO_ROOT / "experiments" / "results" / case / "result.json"
        final = json.loads(path.read_text())["final"]
        out.append(pj.Design(pj.rpm_to_omega(final["rpm"]), final["chord_cp"], final["twist_cp"]))
    return out


def froude_efficiency(thrust, tip_radius):
    area = np.pi * tip_radius**2
    return 2.0 / (1.0 + np.sqrt(1.0 + 2.0 * thrust / (AIR.density * area * V**2)))


def make_runner(num_stations, num_chord, num_revolutions, steps_per_revolution,
                span_spacing="stations", convection_core_radius=None):
    template = pj.rotor_from_design(pj.baseline_design(), num_stations=num_stations)

    @eqx.filter_jit
    def run(chord, twist, omega):
        rotor = eqx.tree_at(lambda r: (r.chord, r.twist), template, (chord, twist))
        numerics = pj.uvlm.LatticeNumerics(
            num_chord=num_chord, num_revolutions=num_revolutions, steps_per_revolution=steps_per_revolution,
            span_spacing=span_spacing, span_strips=None if span_spacing == "stations" else num_stations,
            convection_core_radius=convection_core_radius)
        sim = pj.uvlm.simulate(rotor=rotor, v_inf=V, omega=omega, air=AIR,
                               corrections=pj.uvlm.Corrections.none(), numerics=numerics)
        return sim.mean_thrust_last_revolution, sim.mean_torque_last_revolution

    def evaluate(design):
        rotor = pj.rotor_from_design(design, num_stations=num_stations)
        thrust, torque = run(rotor.chord, rotor.twist, design.omega)
        return float(thrust), float(torque)

    return evaluate


def check_designs(settings, designs, label):
    evaluate = make_runner(**settings)
    ratios, negative_thrust, violations = [], 0, []
    for i, design in enumerate(designs):
        thrust, torque = evaluate(design)
        omega = float(design.omega)
        assert np.isfinite(thrust) and np.isfinite(torque), f"design {i}: non-finite loads"
        loss = torque * omega - thrust * V
        if loss < 0:
            violations.append((i, "Q Omega - T V < 0", thrust, torque))
        if thrust > 0:
            ratio = thrust * V / (torque * omega) / froude_efficiency(thrust, TIP_RADIUS)
            ratios.append(ratio)
            if not ratio < 1.0:
                violations.append((i, f"eta / ideal = {ratio:.4f}", thrust, torque))
        else:
            negative_thrust += 1
    print(f"{label}: {len(designs)} designs, {len(ratios)} with T > 0 ({negative_thrust} with T <= 0); "
          f"largest eta / Froude ideal {max(ratios):.4f}; violations: {len(violations)}")
    assert not violations, violations
    return ratios


def test_inviscid_lattice_never_beats_the_actuator_disk_coarse():
    designs = [pj.baseline_design()] + committed_optima() + random_designs(100)
    ratios = check_designs(COARSE, designs, "coarse lattice")
    assert len(ratios) >= 50  # most random designs produce thrust: the check is not vacuous


@pytest.mark.slow
def test_inviscid_lattice_never_beats_the_actuator_disk_paper_size():
    designs = [pj.baseline_design()] + committed_optima() + random_designs(100)
    ratios = check_designs(PAPER, designs, "the cases' lattice mesh")
    assert len(ratios) >= 50


def test_default_cores_do_not_depend_on_the_design():
    """A wider blade keeps the same wake core (a fixed length per rotor), and the bound cores
    are fractions of the local panel chord: the run equals one with those cores given."""
    base = pj.baseline_design()
    wide = pj.Design(base.omega, base.chord_cp * jnp.array([3.0, 2.0, 1.0, 1.0, 1.0, 1.0]), base.twist_cp,
                     base.cp_radii)
    kw = dict(v_inf=V, omega=base.omega, air=AIR)
    lattice = dict(num_revolutions=1, steps_per_revolution=8, num_chord=2)
    given = pj.uvlm.LatticeNumerics(core_radius=WAKE_CORE_PER_TIP_RADIUS * TIP_RADIUS, **lattice)
    for design in (base, wide):
        rotor = pj.rotor_from_design(design, num_stations=6)
        default = eqx.filter_jit(pj.uvlm.simulate)(rotor=rotor, numerics=pj.uvlm.LatticeNumerics(**lattice), **kw)
        explicit = eqx.filter_jit(pj.uvlm.simulate)(rotor=rotor, numerics=given, **kw)
        np.testing.assert_allclose(np.asarray(default.thrust), np.asarray(explicit.thrust), rtol=1e-13)
