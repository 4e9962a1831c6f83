"""Command line: ``proprotor-jax optimize CONFIG --out DIR``, ``proprotor-jax evaluate CONFIG``,
``proprotor-jax figures RESULTS_DIR`` (redraw a finished run's figures) and ``proprotor-jax
sweep SWEEP.toml --out DIR`` (many optimizations on Dask: proprotor_jax.sweeps)."""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

from .resume_guard import record_case_settings


def optimize_to_folder(settings, out, *, x0=None, resume: bool = False, maxiter: int | None = None,
                       progress: bool = True, announce: bool = True):
    """Run one optimization of ``settings`` into folder ``out``, exactly as ``proprotor-jax
    optimize`` does; returns ``(result, record)`` (the OptimizationResult and the dict written
    to result.json).

    The folder receives settings.json (the case settings; compared with a resumed history's,
    ValueError naming the changed keys), history.jsonl (one record per accepted iterate,
    flushed as it goes), result.json (with ``total_wall_time_s``: set-up, optimization and
    report) and the figures design.png and convergence.png.

    Args:
        settings: the CaseSettings of the case (method, maxiter and tolerances come from it).
        out: the results folder (created).
        x0: scaled start point (13,), default the case's initial design; ignored where
            ``resume`` finds records (the run continues from the last one).
        resume: continue from the last record of ``out/history.jsonl`` when there is one (a
            missing history starts afresh).
        maxiter: override of ``settings.maxiter`` (per SLSQP pass).
        progress: one line per iteration on stderr.
        announce: the set-up line (constraints, thrust target, set-up time) on stderr.
    """
    from .io import build_result_record, write_result
    from .optimizers import optimize
    from .optimizers.options import solver_from_method
    from .problem import DesignProblem

    t0 = time.perf_counter()
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    record_case_settings(settings, out / "settings.json", resume)  # before any compilation
    prob = DesignProblem(settings)
    if announce:
        print(f"{settings.name}: model={settings.model}, constraints={list(prob.constraint_names)}, "
              f"thrust target {prob.thrust_target:.6f} N (set-up incl. compilation "
              f"{time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    solver = solver_from_method(settings.method, maxiter=settings.maxiter if maxiter is None else maxiter,
                                stationarity_tol=settings.stationarity_tol,
                                feasibility_tol=settings.feasibility_tol)
    res = optimize(prob, solver, x0=x0, history_path=out / "history.jsonl", resume=resume,
                   progress=progress)
    record = build_result_record(prob, res)
    record["total_wall_time_s"] = time.perf_counter() - t0
    write_result(out / "result.json", record)
    _write_figures(prob, res.x, res.history, record, res.method, out)
    return res, record


def _optimize(args) -> int:
    from .multipoint_run import is_multipoint_config
    from .problem import case_settings

    if args.maxiter is not None and args.maxiter < 1:
        raise ValueError(f"--maxiter must be >= 1, got {args.maxiter}")
    if is_multipoint_config(args.config):
        return _optimize_multipoint(args)
    s = case_settings(args.config, **({"method": args.method} if args.method else {}))
    out = pathlib.Path(args.out)
    res, record = optimize_to_folder(s, out, resume=args.resume, maxiter=args.maxiter,
                                     progress=not args.quiet)
    k = res.kkt
    print(json.dumps({
        "case": s.name, "success": res.success, "result": res.result, "iterations": res.iterations,
        "efficiency": [record["initial"]["efficiency"], record["final"]["efficiency"]],
        "rpm": [record["initial"]["rpm"], record["final"]["rpm"]],
        "stationarity": k["stationarity"], "feasibility": k["feasibility"],
        "active_constraints": res.active_constraints, "wall_time_s": record["total_wall_time_s"],
        "figures": [str(out / "design.png"), str(out / "convergence.png")],
    }, indent=2))
    return 0 if res.success else 1


def _optimize_multipoint(args) -> int:
    """``optimize`` of a config with [[operating_point]] tables (proprotor_jax.multipoint_run)."""
    from .multipoint_config import read_multipoint_config
    from .multipoint_run import optimize_multipoint_to_folder

    settings = read_multipoint_config(args.config)
    if args.method:
        settings = settings.replace(method=args.method)
    res, record = optimize_multipoint_to_folder(settings, args.out, resume=args.resume,
                                                maxiter=args.maxiter, progress=not args.quiet)
    print(json.dumps({
        "case": record["case"], "success": res.success, "result": res.result, "iterations": res.iterations,
        "points": {name: {k: p[k] for k in ("rpm", "thrust", "efficiency", "figure_of_merit")}
                   for name, p in record["final"]["points"].items()},
        "stationarity": record["stationarity"], "feasibility": record["feasibility"],
        "active_constraints": res.active_constraints, "wall_time_s": record["total_wall_time_s"],
        "figures": record["figures"],
    }, indent=2))
    return 0 if res.success else 1


def _write_figures(prob, x, history, record, method, out: pathlib.Path):
    from .plotting.design import plot_convergence, plot_design_comparison

    s = prob.settings
    # a warm-started run is compared with its reference design (the problem's "before")
    before, labels, start = record["initial"], ("initial", "optimized"), ""
    x_before = prob.initial_point()
    if prob.reference_point() is not None:
        before, labels, x_before = record["reference"], ("reference", "optimized"), prob.reference_point()
        start = f", started from {pathlib.Path(s.initial_design).parent.name}"
    plot_design_comparison(prob, x_before, x, out / "design.png", labels=labels,
                           title=f"{s.name} ({s.model}, {method}{start}): eta {before['efficiency']:.4f}"
                                 f" -> {record['final']['efficiency']:.4f}")
    plot_convergence(history, prob.thrust_target, out / "convergence.png", title=f"{s.name} convergence",
                     constraint_names=prob.constraint_names, final_x=x)


def _figures(args) -> int:
    """Redraw design.png and convergence.png of a finished run from its result.json and
    history.jsonl (after a change to the figures, without rerunning the optimization)."""
    from .optimizers.history import read_history
    from .problem import DesignProblem

    out = pathlib.Path(args.folder)
    path = out / "result.json"
    if not path.is_file():
        raise ValueError(f"folder: no result.json in {str(out)!r}")
    record = json.loads(path.read_text())
    history = read_history(out / "history.jsonl") if (out / "history.jsonl").is_file() else []
    if record.get("kind") == "multipoint":
        return _multipoint_figures(args, out, record, history)
    prob = DesignProblem.from_config(args.config) if args.config else DesignProblem.from_case(record["case"])
    _write_figures(prob, record["x"], history, record, record["method"], out)
    print(json.dumps({"figures": [str(out / "design.png"), str(out / "convergence.png")]}))
    return 0


def _multipoint_figures(args, out: pathlib.Path, record: dict, history: list) -> int:
    from .multipoint import MultipointProblem
    from .multipoint_run import write_figures

    if not args.config:
        raise ValueError(f"--config: {str(out)!r} holds a multi-point run; give its TOML config")
    paths = write_figures(MultipointProblem.from_config(args.config), record["x"], history, record, out)
    print(json.dumps({"figures": [str(p) for p in paths]}))
    return 0


def _spectrum_figure(prob, x, path) -> str:
    """Pressure spectrum at the case's microphone (steady loads of the case's model)."""
    from . import acoustics
    from .plotting.acoustics import plot_spectrum
    from .problem import case_air, case_rotor

    s = prob.settings
    d = prob.details(x)
    design = prob.design_from_x(x)
    rotor = case_rotor(design, s)
    air = case_air(s)
    hist = acoustics.steady_rotor_noise(rotor, Np=d["Np"], Tp=d["Tp"], omega=float(design.omega), v_inf=s.v_inf,
                                        observer=s.observer, observer_moves_with_rotor=s.observer_moves_with_rotor,
                                        air=air)
    pathlib.Path(path).parent.mkdir(parents=True, exist_ok=True)
    plot_spectrum(hist, path, num_blades=rotor.num_blades,
                  title=f"{s.name}: {float(design.rpm):.0f} rpm, OASPL {float(acoustics.oaspl(hist)):.2f} dB")
    return str(path)


def _evaluate(args) -> int:
    import numpy as np

    from .problem import DesignProblem

    prob = DesignProblem.from_case(args.config)
    x = prob.initial_point() if args.x is None else np.asarray(json.loads(args.x), dtype=float)
    out = prob.evaluate(x)
    out["case"] = prob.settings.name
    out["model"] = prob.settings.model
    out["thrust_target"] = prob.thrust_target
    if args.figure:
        out["spectrum_figure"] = _spectrum_figure(prob, x, args.figure)
    print(json.dumps(out, indent=2))
    return 0


def _sweep(args) -> int:
    from .sweeps import run_sweep

    if args.workers is not None and args.workers < 0:
        raise ValueError(f"--workers must be >= 0, got {args.workers}")
    outcome = run_sweep(args.sweep, args.out, workers=args.workers, scheduler=args.scheduler,
                        resume=args.resume, on_event=lambda e: print(e, flush=True))
    return 0 if not outcome.failed and len(outcome.converged) == len(outcome.rows) else 1


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="proprotor-jax", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("optimize", help="run a design optimization from a TOML config")
    p.add_argument("config", help="path of a TOML config (e.g. experiments/case1.toml, or a multi-point "
                                  "study such as experiments/multipoint/hover_cruise.toml), or in a "
                                  "source checkout a case name of experiments/ such as case1")
    p.add_argument("--out", required=True, help="output folder: history.jsonl, result.json, figures")
    p.add_argument("--method", choices=("slsqp", "auglag"), default=None, help="override the config's method")
    p.add_argument("--resume", action="store_true", help="continue from the last record of history.jsonl")
    p.add_argument("--quiet", action="store_true", help="no per-iteration progress lines")
    p.add_argument("--maxiter", type=int, default=None,
                   help="override the config's iteration limit (per SLSQP pass; e.g. to close a "
                        "resumed tie restart that keeps the history's KKT point)")
    p.set_defaults(func=_optimize)
    e = sub.add_parser("evaluate", help="analyse the initial design (or --x) of a config, print JSON")
    e.add_argument("config")
    e.add_argument("--x", default=None, help="scaled design vector as a JSON list (default: initial point)")
    e.add_argument("--figure", default=None, help="write the microphone spectrum figure to this PNG")
    e.set_defaults(func=_evaluate)
    f = sub.add_parser("figures", help="redraw the figures of a finished run (result.json + history.jsonl)")
    f.add_argument("folder", help="a results folder such as experiments/results/case1")
    f.add_argument("--config", default=None,
                   help="the run's TOML config (default: the case name of its result.json, looked "
                        "up in a source checkout's experiments/)")
    f.set_defaults(func=_figures)
    w = sub.add_parser("sweep", help="run a sweep of optimizations (Dask distributed; "
                                     "pip install -e '.[distributed]')")
    w.add_argument("sweep", help="a sweep file such as experiments/sweeps/case1_multistart.toml")
    w.add_argument("--out", required=True, help="the sweep's folder: one folder per task, "
                                                "results.csv, results.md, sweep.png")
    engine = w.add_mutually_exclusive_group()
    engine.add_argument("--workers", type=int, default=None,
                        help="worker processes of a LocalCluster (default: one per core; 0: "
                             "the tasks one after another in this process, without Dask)")
    engine.add_argument("--scheduler", default=None,
                        help="address of a running Dask scheduler, e.g. tcp://host:8786")
    w.add_argument("--resume", action="store_true",
                   help="continue the sweep in --out: skip finished tasks, resume the others")
    w.set_defaults(func=_sweep)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as exc:
        print(f"proprotor-jax: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
