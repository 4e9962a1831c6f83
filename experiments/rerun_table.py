"""Compare fresh runs of the cases (e.g. timing reruns) with the committed results.

    python experiments/rerun_table.py RUNS_DIR [--out FILE]

RUNS_DIR holds <case>/result.json as written by ``proprotor-jax optimize`` (for instance by
``RESULTS=RUNS_DIR bash experiments/run_uvlm_cases.sh``). For every case found there the table
gives the rerun's iterations, model evaluations, optimizer wall time, KKT measures, stopping
message and final design, beside the committed run of experiments/results/<case>/, and the
differences of the two optima (efficiency, rpm, largest scaled design difference).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

COMMITTED = pathlib.Path(__file__).resolve().parent / "results"


def row(case, rerun, committed):
    x_new, x_old = np.asarray(rerun["x"]), np.asarray(committed["x"])
    f_new, f_old = rerun["final"], committed["final"]
    return (f"| {case} | {rerun['success']} | {rerun['iterations']} / {committed['iterations']} | "
            f"{rerun['function_evaluations']} / {committed['function_evaluations']} | "
            f"{rerun['wall_time_s'] / 60:.1f} / {committed['wall_time_s'] / 60:.1f} | "
            f"{rerun['kkt']['stationarity']:.1e} / {rerun['kkt']['feasibility']:.1e} | "
            f"{f_new['efficiency']:.7f} ({f_new['efficiency'] - f_old['efficiency']:+.1e}) | "
            f"{f_new['rpm']:.1f} ({f_new['rpm'] - f_old['rpm']:+.1f}) | "
            f"{np.max(np.abs(x_new - x_old)):.1e} | {rerun['message']} |")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", type=pathlib.Path)
    p.add_argument("--out", type=pathlib.Path, default=None)
    args = p.parse_args(argv)
    lines = ["| case | success | iterations (rerun / committed) | evaluations | optimizer wall time [min] | "
             "stationarity / feasibility (rerun) | efficiency (rerun, minus committed) | rpm | "
             "max scaled x difference | stopping message (rerun) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for path in sorted(args.runs.glob("*/result.json")):
        rerun = json.loads(path.read_text())
        # the folder names the run (e.g. case5_plateau_rule_only); result.json names its case
        case = rerun.get("case", path.parent.name)
        committed = COMMITTED / case / "result.json"
        if not committed.is_file():
            print(f"{path.parent.name}: no committed result of {case} to compare with", file=sys.stderr)
            continue
        lines.append(row(path.parent.name, rerun, json.loads(committed.read_text())))
    text = "\n".join(lines)
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
