"""Convergence of the vortex lattice in every numerical parameter, at the baseline and the
committed optima of cases 2-6.

From the cases' settings (20 stations, 8 chordwise panels, 3 revolutions of 20 steps, the
cases' corrections: Prandtl-Glauert off, section drag and stall limit on), each parameter is
refined alone: the vortex cores divided by 3 (``core_scale``), the chordwise panels doubled,
the stations doubled (the design's PCHIP sampled at twice as many stations, one lattice strip each), the
steps per revolution doubled, the revolutions doubled. Isolated rotor in axial flow, the cases'
operating point (case 6's blade without its wing). Prints and writes the thrust and torque
changes against the settings' values.

    python experiments/lattice_convergence.py [--designs baseline case2 ...] [--out DIR] [--merge]
        [--spacing stations|tip_cosine] [--stations N] [--core-radius M]
        [--convection-core-radius M] [--refinements "2 x stations" ...]

``--spacing tip_cosine`` starts from tip-clustered strips (one per station) instead of one
strip at each uniformly spaced station; ``--refinements`` runs a subset (names as in the table;
"4 x stations" only on request); ``--stations N`` refines from N stations instead of 20;
``--core-radius M`` sets the initial wake core radius [m] and ``--convection-core-radius M`` the
smoothing radius of the wake's convection (both divided by 3 in "cores / 3").

Writes DIR/results.json and DIR/table.md (default experiments/results/lattice_convergence).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import equinox as eqx

import proprotor_jax as pj
from proprotor_jax.problem import case_settings, design_from_result

ROOT = pathlib.Path(__file__).resolve().parent
SETTINGS = dict(num_stations=20, num_chord=8, num_revolutions=3, steps_per_revolution=20)
REFINEMENTS = {
    "cores / 3": dict(core_scale=1.0 / 3.0),
    "2 x chordwise panels": dict(num_chord=16),
    "2 x stations": dict(num_stations=2),  # a multiple of --stations
    "2 x steps per revolution": dict(steps_per_revolution=40),
    "2 x revolutions": dict(num_revolutions=6),
    "4 x stations": dict(num_stations=4),  # a multiple of --stations
}
DEFAULT_REFINEMENTS = [name for name in REFINEMENTS if name != "4 x stations"]


def station_multiple(change: dict, num_stations: int) -> dict:
    """A refinement with its station multiple turned into a station count."""
    if "num_stations" not in change:
        return change
    return {**change, "num_stations": change["num_stations"] * num_stations}


def design_of(label: str, case) -> pj.Design:
    """The baseline of the case's rotor, or a committed result's final design on it."""
    if label == "baseline":
        return case.rotor.baseline_design(case.initial_rpm)
    return design_from_result(ROOT / "results" / label / "result.json", case.rotor)


@eqx.filter_jit
def loads(rotor, omega, v_inf, air, num_chord, num_revolutions, steps_per_revolution, core_scale, spacing,
          core_radius, convection_core_radius):
    strips = None if spacing == "stations" else rotor.num_stations
    numerics = pj.uvlm.LatticeNumerics(num_chord=num_chord, num_revolutions=num_revolutions,
                                       steps_per_revolution=steps_per_revolution, core_scale=core_scale,
                                       core_radius=core_radius, convection_core_radius=convection_core_radius,
                                       span_spacing=spacing, span_strips=strips)
    sim = pj.uvlm.simulate(rotor=rotor, v_inf=v_inf, omega=omega, air=air, numerics=numerics,
                           corrections=pj.uvlm.Corrections(prandtl_glauert=False))
    return sim.mean_thrust_last_revolution, sim.mean_torque_last_revolution


def evaluate(design, air, v_inf, num_stations, num_chord, num_revolutions, steps_per_revolution, core_scale=1.0,
             spacing="stations", core_radius=None, convection_core_radius=None):
    rotor = pj.rotor_from_design(design, num_stations=num_stations)
    thrust, torque = loads(rotor, design.omega, v_inf, air, num_chord, num_revolutions, steps_per_revolution,
                           core_scale, spacing, core_radius, convection_core_radius)
    return float(thrust), float(torque)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--designs", nargs="+", default=["baseline", "case2", "case3", "case4", "case5", "case6"])
    ap.add_argument("--out", default=str(ROOT / "results" / "lattice_convergence"))
    ap.add_argument("--merge", action="store_true", help="keep the other designs of an existing results.json")
    ap.add_argument("--spacing", choices=["stations", "tip_cosine"], default="stations")
    ap.add_argument("--refinements", nargs="+", choices=list(REFINEMENTS), default=DEFAULT_REFINEMENTS)
    ap.add_argument("--stations", type=int, default=SETTINGS["num_stations"],
                    help="stations (one lattice strip each) of the settings refined from (default 20)")
    ap.add_argument("--core-radius", type=float, default=None,
                    help="initial wake core radius [m] (default: the lattice's, 0.002 x the tip radius)")
    ap.add_argument("--convection-core-radius", type=float, default=None,
                    help="smoothing radius [m] of the free wake's convection (default: none)")
    args = ap.parse_args()
    if args.convection_core_radius is not None and not args.convection_core_radius > 0:
        ap.error(f"--convection-core-radius must be > 0 m, got {args.convection_core_radius}")
    if args.core_radius is not None and not args.core_radius > 0:
        ap.error(f"--core-radius must be > 0 m, got {args.core_radius}")
    if args.stations < 2:
        ap.error(f"--stations must be >= 2, got {args.stations}")
    refinements = {name: station_multiple(REFINEMENTS[name], args.stations) for name in args.refinements}
    settings = {**SETTINGS, "num_stations": args.stations, "spacing": args.spacing, "core_radius": args.core_radius,
                "convection_core_radius": args.convection_core_radius}
    case = case_settings("case2")
    air = pj.Atmosphere(case.density, case.speed_of_sound, case.viscosity)
    out = pathlib.Path(args.out)
    rows = {}
    if args.merge and (out / "results.json").is_file():
        rows = json.loads((out / "results.json").read_text())["designs"]
    for label in args.designs:
        if label != "baseline" and not (ROOT / "results" / label / "result.json").is_file():
            print(f"{label}: no committed result, skipped")
            continue
        design = design_of(label, case)
        t0 = time.time()
        base = evaluate(design, air, case.v_inf, **settings)
        rows[label] = {"settings": dict(thrust=base[0], torque=base[1])}
        print(f"{label}: thrust {base[0]:.3f} N, torque {base[1]:.5f} N m", flush=True)
        for name, change in refinements.items():
            t, q = evaluate(design, air, case.v_inf, **{**settings, **change})
            rows[label][name] = dict(thrust=t, torque=q, thrust_change=t / base[0] - 1, torque_change=q / base[1] - 1)
            print(f"  {name:26} thrust {t / base[0] - 1:+.2%}  torque {q / base[1] - 1:+.2%}", flush=True)
        print(f"  ({time.time() - t0:.0f} s)", flush=True)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(dict(settings=settings, designs=rows), indent=1))
    strips = "one strip per station" if args.spacing == "stations" else "tip-clustered strips, one per station"
    lines = ["# Vortex-lattice convergence (thrust / torque change against the cases' settings)", "",
             f"Settings: {args.stations} stations ({strips}), 8 chordwise panels, 3 revolutions x 20 steps; isolated rotor at "
             "the cases' operating point, Prandtl-Glauert off, section drag and stall limit on. Written by "
             "`python experiments/lattice_convergence.py"
             + ("" if args.spacing == "stations" else " --spacing tip_cosine")
             + ("" if args.stations == SETTINGS["num_stations"] else f" --stations {args.stations}")
             + ("" if args.core_radius is None else f" --core-radius {args.core_radius:g}")
             + ("" if args.convection_core_radius is None
                else f" --convection-core-radius {args.convection_core_radius:g}") + "`."
             + (" Wake core radius " + ("0.002 x the tip radius (the default)" if args.core_radius is None
                                        else f"{args.core_radius * 1e3:.3g} mm") + "; wake convection "
                + ("unsmoothed." if args.convection_core_radius is None
                   else f"smoothed at {args.convection_core_radius * 1e3:.3g} mm.")), "",
             "| design | T [N] | Q [N m] | " + " | ".join(refinements) + " |",
             "|---|---|---|" + "---|" * len(refinements)]
    for label, r in rows.items():
        cells = [f"{r[n]['thrust_change']:+.2%} / {r[n]['torque_change']:+.2%}" if n in r else "-"
                 for n in refinements]
        lines.append(f"| {label} | {r['settings']['thrust']:.2f} | {r['settings']['torque']:.4f} | " + " | ".join(cells) + " |")
    (out / "table.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
