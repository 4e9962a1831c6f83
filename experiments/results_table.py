"""The results table of every committed case (experiments/results/<case>/result.json).

Prints a Markdown table, per case: rpm, efficiency, thrust and OASPL before -> after, the active
constraints, the KKT measures (stationarity of the scaled problem, feasibility), iterations,
function / gradient evaluations, optimizer wall time, and what the reference study reported
(the study gives no tables, only qualitative results). Cases without a committed result are
listed as "not run"; a case with a history but no result yet shows its first .. latest iterate
as "unfinished".

    python experiments/results_table.py            # print the table
    python experiments/results_table.py --write    # also replace the table in README.md

The README keeps the table between the markers ``<!-- results-table:start -->`` and
``<!-- results-table:end -->``.
"""

from __future__ import annotations

import argparse
import json
import pathlib

EXPERIMENTS = pathlib.Path(__file__).resolve().parent
README = EXPERIMENTS.parent / "README.md"
START, END = "<!-- results-table:start -->", "<!-- results-table:end -->"
CASES = ("case1", "case1_noise", "case1_total_noise", "case1_total_noise_10db", "case2", "case3", "case4",
         "case5", "case5_total_noise", "case5_total_noise_10db", "case6", "apc10x5", "apc10x5_uvlm")
# what the study reported (qualitative; docs/theory.md §6 states the problem)
STUDY = {
    "case1": "rpm lowered, twist up ~uniformly, chord at its lower bound at hub and tip; ~350 SNOPT iterations",
    "case1_noise": "(not in the study: case 1 with the -4 dB OASPL limit)",
    "case1_total_noise": "(not in the study: case 5's constraints on the BEMT, tonal + broadband dBA <= baseline - 4 dB)",
    "case1_total_noise_10db": "(not in the study: as case1_total_noise with the limit 10 dB below the baseline)",
    "case2": "rpm ~5000, twist up, non-smooth chord/twist with a dip; not optimal after 1000 iterations",
    "case3": "same UVLM-preferred design as case 2 (rpm ~4100)",
    "case4": "concavity constraints active, wiggles removed",
    "case5": "rpm fell less than expected (blamed on FD gradients)",
    "case5_total_noise": "(not in the study: case 5 with tonal + broadband dBA <= baseline - 4 dB; warm start at case 5)",
    "case5_total_noise_10db": "(not in the study: as case5_total_noise with the limit 10 dB below the baseline)",
    "case6": "like case 4, rpm ~4200, chord up mid-blade",
    "apc10x5": "(not in the study: the APC 10x5 example rotor at J = 0.4, thrust of the measured blade)",
    "apc10x5_uvlm": "(not in the study: apc10x5 on the lattice, NACA 4412 camber lines)",
}


def _arrow(result, key, fmt):
    # "before" is the reference design where a run was warm-started elsewhere (case 6)
    a, b = (result.get("reference") or result["initial"]).get(key), result["final"].get(key)
    if a is None or b is None:
        return "-"
    return f"{fmt.format(a)} -> {fmt.format(b)}"


def _grouped(names):
    """Per-station constraint names folded per curve: chord_concavity[3], chord_concavity[4]
    -> "chord_concavity at stations 3, 4"."""
    from proprotor_jax.plotting.design import group_station_names

    return [n if idx is None else f"{n} at stations {', '.join(idx)}" for n, idx in group_station_names(names)]


def row(case: str) -> str:
    path = EXPERIMENTS / "results" / case / "result.json"
    if not path.is_file():
        history = path.parent / "history.jsonl"
        lines = history.read_text().splitlines() if history.is_file() else []
        inner = path.parent / "history.inner.json"
        if not lines and inner.is_file():
            # an augmented-Lagrangian run still inside its first outer iteration
            state = json.loads(inner.read_text())
            return (f"| {case} | unfinished (inside outer iteration {state['outer'] + 1}) | | | | | | | "
                    f"0 | {state['function_evaluations']} / {state['function_evaluations']} | "
                    f"{state['wall_time_s']:.0f} s | {STUDY[case]} |")
        if not lines:
            return f"| {case} | not run | | | | | | | | | | {STUDY[case]} |"
        first, last = json.loads(lines[0]), json.loads(lines[-1])
        # an unfinished run (history only): its latest iterate, never called converged
        return (f"| {case} | unfinished (history only) | {first['rpm']:.0f} .. {last['rpm']:.0f} | "
                f"{first['efficiency']:.4f} .. {last['efficiency']:.4f} | {last['thrust']:.2f} | "
                f"{'-' if last.get('oaspl') is None else format(last['oaspl'], '.2f')} | - | "
                f"{last['stationarity']:.1e} / {last['feasibility']:.1e} | {last['iteration']} | "
                f"{last['function_evaluations']} / {last['gradient_evaluations']} | "
                f"{last['wall_time_s']:.0f} s | {STUDY[case]} |")
    r = json.loads(path.read_text())
    kkt = r["kkt"]
    bounds = kkt.get("active_bounds", {})
    active = _grouped(r.get("active_constraints", []))
    active += [f"x{i} lower" for i in bounds.get("lower", [])]
    active += [f"x{i} upper" for i in bounds.get("upper", [])]
    status = "converged" if r["success"] else "NOT converged"
    return (f"| {case} ({r['model']}, {r['method']}) | {status} | {_arrow(r, 'rpm', '{:.0f}')} | "
            f"{_arrow(r, 'efficiency', '{:.4f}')} | {_arrow(r, 'thrust', '{:.2f}')} | "
            f"{_arrow(r, 'oaspl', '{:.2f}')} | {', '.join(active) or '-'} | "
            f"{kkt['stationarity']:.1e} / {kkt['feasibility']:.1e} | {r['iterations']} | "
            f"{r['function_evaluations']} / {r['gradient_evaluations']} | "
            f"{r['wall_time_s']:.0f} s | {STUDY[case]} |")


def table() -> str:
    head = ("| case | status | rpm | efficiency | thrust [N] | noise [dB] | active constraints and bounds "
            "| stationarity / feasibility | iterations | evaluations (f / grad) | wall time | study reported |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|")
    note = ("\nx0 is the rpm, x1-x6 the chord and x7-x12 the twist control points (hub to tip); "
            "stationarity is the KKT measure of the bound-scaled problem (tolerance 1e-6), "
            "feasibility the largest constraint violation. Noise: the tonal OASPL [dB] at the study microphone "
            "(for apc10x5, its direction at the same distance in tip radii), "
            "for the *_total_noise cases the tonal + broadband A-weighted level [dBA]. Wall time: optimizer time on the 2-core CPU "
            "development machine, which ran other jobs beside the vortex-lattice cases (they took 2-4 "
            "times longer than on a quiet machine). Cases 2-6 run on the converged lattice mesh (40 "
            "tip-clustered strips, smoothed wake convection), each warm-started at its optimum on the former "
            "20 uniform strips (case 5 at the new case-4 optimum; case 6 at the 17th iterate of a run from "
            "there that stalled with the polar's default rule between Reynolds rows, its own run using the "
            "kink-free \"tensor\" rule): their iterations and times are those of "
            "the warm-started runs, their first rpm and efficiency the reference design's. "
            "The case5_total_noise cases run on that mesh too, with the \"tensor\" rule, warm-started "
            "at the case-5 optimum and at the 10 dB case's former optimum; apc10x5_uvlm is on 20 "
            "uniform strips.")
    return head + "\n" + "\n".join(row(c) for c in CASES) + "\n" + note


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="replace the table in README.md")
    args = parser.parse_args(argv)
    text = table()
    print(text)
    if args.write:
        readme = README.read_text()
        if START not in readme or END not in readme:
            raise SystemExit(f"README.md lacks the markers {START} ... {END}")
        before, rest = readme.split(START, 1)
        _, after = rest.split(END, 1)
        README.write_text(before + START + "\n" + text + "\n" + END + after)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
