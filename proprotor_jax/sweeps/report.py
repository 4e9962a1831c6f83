"""The gathered results of a sweep: one table (CSV and Markdown) and a figure where one fits.

Rows are read from the task folders (task.json, status.json, result.json), so that the table
of a resumed sweep holds the tasks of earlier runs too. Columns: the task, its varied values
and start, status (finished / failed / not run) and error, success (KKT tolerances met),
objective, the thrust target [N] and OASPL limit [dB] (empty without the acoustic
constraint), the final design's efficiency, thrust [N], torque [N m], OASPL [dB] and rpm,
every constraint value, the KKT measures (stationarity, feasibility, complementarity),
iterations, function and gradient evaluations, wall times [s] (the optimizer's; result.json's
total, with the set-up; the task's last attempt, with the figures), and the design: the
scaled x (x0 .. x12) and the physical control points (chord [m], twist [rad]). A multi-point
study's rows hold, instead of the single-point outputs, every operating point's rpm,
collective [deg], thrust [N], power [W], efficiency, figure of merit, tip Mach and OASPL [dB]
("<point>.<output>" columns) and the control points as chord [m] and twist [deg].

Figure ``sweep.png``: with one varied setting and no multi-start, the optimum against the
setting and, where the OASPL is reported, efficiency against OASPL (the Pareto front of a
noise-limit sweep); with starts and nothing varied, the spread of the optima (efficiency per
start, and every optimum's scaled design). A multi-point study: with ``objective.weights``
varied over two terms, the front (one term's quantity against the other's); with starts, the
spread of the weighted objective. Other sweeps get no figure.
"""

from __future__ import annotations

import csv
import json
import pathlib

from .bases import WEIGHTS_KEY
from .tasks import read_status

CSV_FILE = "results.csv"
MARKDOWN_FILE = "results.md"
FIGURE_FILE = "sweep.png"


def task_row(task, folder) -> dict:
    """The table row of one task from its folder (finished, failed or not run)."""
    folder = pathlib.Path(folder)
    status = read_status(folder) or {"status": "not run"}
    row = {"task": task.name, **{k: _cell(v) for k, v in task.varied},
           "start": task.start, "status": status["status"], "error": status.get("error", ""),
           "success": False}
    result = folder / "result.json"
    if status["status"] != "finished" or not result.is_file():
        return row
    r = json.loads(result.read_text())
    if r.get("kind") == "multipoint":
        row.update(multipoint_cells(r, status))
        return row
    final, kkt = r["final"], r["kkt"]
    row.update(success=bool(r["success"]), objective=r["objective"],
               thrust_target=r["thrust_target"], oaspl_limit=r.get("oaspl_limit"),
               efficiency=final["efficiency"], thrust=final["thrust"], torque=final["torque"],
               oaspl=final["oaspl"], rpm=final["rpm"],
               **{f"g[{k}]": v for k, v in r["constraints"].items()},
               **_run_cells(r, kkt, status),
               **{f"chord_cp{i}": v for i, v in enumerate(final["chord_cp"])},
               **{f"twist_cp{i}": v for i, v in enumerate(final["twist_cp"])})
    return row


#: per-point outputs of a multi-point task's row ("<point>.<output>" columns)
POINT_COLUMNS = ("rpm", "collective_deg", "thrust", "power", "efficiency", "figure_of_merit", "tip_mach",
                 "oaspl")


def multipoint_cells(r: dict, status: dict) -> dict:
    """The cells of a multi-point task's row from its result.json ``r``: the outcome, the
    objective, every point's outputs at the optimum, constraints, KKT measures, counts,
    times, the scaled design and the blade's control points."""
    final = r["final"]
    points = {f"{name}.{k}": p.get(k) for name, p in final["points"].items() for k in POINT_COLUMNS}
    return dict(success=bool(r["success"]), objective=r["objective"], **points,
                **{f"g[{k}]": v for k, v in final["constraints"].items()},
                **_run_cells(r, r, status),
                **{f"chord_cp{i}": v for i, v in enumerate(final["chord_cp"])},
                **{f"twist_cp_deg{i}": v for i, v in enumerate(final["twist_cp_deg"])})


def _run_cells(r: dict, kkt: dict, status: dict) -> dict:
    """The cells every finished task has, from its result.json ``r`` (the KKT measures from
    ``kkt``: ``r["kkt"]`` of a single-point case, ``r`` itself for a multi-point study): KKT
    measures, counts, wall times, active constraints and the scaled design."""
    return dict(stationarity=kkt["stationarity"], feasibility=kkt["feasibility"],
                complementarity=kkt.get("complementarity"), iterations=r["iterations"],
                function_evaluations=r["function_evaluations"],
                gradient_evaluations=r["gradient_evaluations"], wall_time_s=r["wall_time_s"],
                total_wall_time_s=r.get("total_wall_time_s"), task_wall_time_s=status.get("wall_time_s"),
                active=" ".join(r["active_constraints"]), **{f"x{i}": v for i, v in enumerate(r["x"])})


def write_report(spec, tasks, out) -> dict:
    """Write results.csv, results.md and (where one fits) sweep.png into ``out``.

    Returns {"rows": [...], "csv": path, "markdown": path, "figure": path or None}."""
    out = pathlib.Path(out)
    rows = [task_row(t, out / t.name) for t in tasks]
    columns = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    with open(out / CSV_FILE, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns, restval="")
        writer.writeheader()
        writer.writerows(rows)
    (out / MARKDOWN_FILE).write_text(markdown_table(spec, rows))
    figure = plot_sweep(spec, rows, out / FIGURE_FILE)
    return {"rows": rows, "csv": str(out / CSV_FILE), "markdown": str(out / MARKDOWN_FILE),
            "figure": None if figure is None else str(figure)}


def markdown_table(spec, rows) -> str:
    """The sweep's table in Markdown (the design as rpm and the scaled x, 3 decimals; for a
    multi-point study one cell per operating point: rpm, thrust, efficiency or figure of
    merit, OASPL)."""
    varied = [k for k, _ in spec.vary]
    points = _point_names(rows)
    outputs = ([f"{p}: rpm, T [N], eta or FM, OASPL [dB]" for p in points] if spec.base_kind == "multipoint"
               else ["efficiency", "thrust [N]", "OASPL [dB]", "rpm"])
    head = (["task"] + varied + (["start"] if spec.starts is not None else [])
            + ["status", "objective"] + outputs
            + ["constraints", "stationarity / feasibility", "iterations",
               "wall time [s] (optimizer / task)", "design x (scaled)"])
    lines = [f"# sweep {spec.name}", ""]
    if spec.description:
        lines += [spec.description, ""]
    note = (f"Base config: `{spec.base}`. Task folders hold history.jsonl, result.json and "
            "figures; all columns in results.csv.")
    lines += [note, "",
              "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["task"]] + [str(r.get(k, "")) for k in varied]
        cells += [str(r["start"])] if spec.starts is not None else []
        if "objective" not in r:
            status = r["status"] + (f": {r['error']}" if r["error"] else "")
            cells += [status.replace("|", "/").replace("\n", " ")] + [""] * (len(head) - len(cells) - 1)
        else:
            g = ", ".join(f"{k[2:-1]} {v:.1e}" for k, v in r.items() if k.startswith("g["))
            x = " ".join(f"{r[f'x{i}']:.3f}" for i in range(_num_x(r)))
            cells += ["converged" if r["success"] else "finished, not converged", f"{r['objective']:.8f}"]
            cells += ([_point_cell(r, p) for p in points] if spec.base_kind == "multipoint" else
                      [f"{r['efficiency']:.6f}", f"{r['thrust']:.3f}", _fmt(r["oaspl"], ".2f"), f"{r['rpm']:.1f}"])
            cells += [g, f"{r['stationarity']:.1e} / {r['feasibility']:.1e}", str(r["iterations"]),
                      f"{r['wall_time_s']:.1f} / {_fmt(r['task_wall_time_s'], '.1f')}", x]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _point_names(rows) -> list:
    """The operating points of multi-point rows (from their "<point>.rpm" columns), in order."""
    names = []
    for r in rows:
        names += [k[:-len(".rpm")] for k in r if k.endswith(".rpm") and k[:-len(".rpm")] not in names]
    return names


def _point_cell(row, point: str) -> str:
    """rpm, thrust, the efficiency in flight (eta > 0) or else the figure of merit (hover:
    eta = 0), and OASPL of one point."""
    eta = row.get(f"{point}.efficiency")
    merit = f"eta {eta:.5f}" if eta else f"FM {_fmt(row.get(f'{point}.figure_of_merit'), '.5f')}"
    return (f"{row[f'{point}.rpm']:.0f}, {row[f'{point}.thrust']:.2f}, {merit}, "
            f"{_fmt(row.get(f'{point}.oaspl'), '.1f')}")


def plot_sweep(spec, rows, path):
    """The sweep's figure (see the module docstring); returns its path, or None."""
    done = [r for r in rows if "objective" in r]
    if not done:
        return None
    from ..plotting.sweep import plot_multipoint_front, plot_multistart_spread, plot_sweep_front

    one_key = len(spec.vary) == 1 and spec.starts is None
    if spec.base_kind == "multipoint":
        terms = _objective_terms(spec.base)
        if one_key and spec.vary[0][0] == WEIGHTS_KEY and len(terms) == 2:
            return plot_multipoint_front(done, terms, WEIGHTS_KEY, path, title=spec.name)
        if not spec.vary and spec.starts is not None:
            return plot_multistart_spread(done, path, title=spec.name, merit="-objective")
        return None
    if one_key and _numeric(done, spec.vary[0][0]):
        return plot_sweep_front(done, spec.vary[0][0], path, title=spec.name)
    if not spec.vary and spec.starts is not None:
        return plot_multistart_spread(done, path, title=spec.name)
    return None


def _objective_terms(config) -> tuple:
    """((kind, point), ...) of the objective terms of the multi-point config at ``config``."""
    from ..multipoint_config import read_multipoint_config

    return tuple((t.kind, t.point) for t in read_multipoint_config(config).objective.terms)


def _num_x(row) -> int:
    return sum(1 for k in row if k.startswith("x") and k[1:].isdigit())


def _numeric(rows, key) -> bool:
    return all(isinstance(r.get(key), (int, float)) and not isinstance(r.get(key), bool)
               for r in rows)


def _cell(value):
    return " ".join(str(v) for v in value) if isinstance(value, tuple) else value


def _fmt(value, spec) -> str:
    return "" if value is None else format(value, spec)
