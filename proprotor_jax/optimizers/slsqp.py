"""SciPy SLSQP driven by the problem's exact gradients (one evaluation serves f, g, df, dg).

Layout: :class:`_ScipyPass` is one call of ``scipy.optimize.minimize``; it records the
iterates the line search accepted and returns a :class:`PassEnd` (a KKT point, a stall, or
scipy's own exit). :func:`_solve` chains passes through the fresh restarts;
:func:`_solve_with_tie_restarts` adds the restarts from tied control points pulled apart;
:func:`_resume_with_incumbent` is the resumed run of a history that already holds a KKT
point. The restart rules are the small pure functions :func:`stall_restart`,
:func:`restart_after_exit`, :func:`keep_tie_restart` and :func:`no_progress_over`.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Literal

import numpy as np
from scipy.optimize import minimize

from .common import Recorder, kkt_at, max_violation
from .options import SLSQP
from .result import OptimizationResult, result_code
from .resume import Start
from .ties import (
    bend_tied_runs,
    per_group,
    separate_ties,
    snap_to_bound_plateaus,
    tie_check_record,
    tied_points_on_bounds,
)

#: scipy SLSQP's exit status "Iteration limit reached"
ITERATION_LIMIT = 9


def run_slsqp(prob, options: SLSQP, start: Start, *, history=None, progress: bool = True
              ) -> OptimizationResult:
    """Minimize ``prob`` (an OptimizationProblem) with scipy's SLSQP from ``start``.

    ``options``: the :class:`~proprotor_jax.optimizers.options.SLSQP` object (its fields say
    what each restart rule does). ``start``: :class:`~proprotor_jax.optimizers.resume.Start`;
    with an ``incumbent`` (a resumed run that had already met the KKT tolerances and was
    stopped during its tie restart) the resumed pass plays the part of that restart: no
    further tie restart is spawned, and the incumbent is returned unless the pass ends
    feasible, converged and better. ``history``: a HistoryWriter (or None); each accepted
    iterate appends a record. ``progress``: one line per record on stderr.
    """
    run = _Run(prob, options, history, start, progress)
    if start.incumbent is not None:
        return _resume_with_incumbent(run, start.x, start.incumbent)
    return _solve_with_tie_restarts(run, start.x)


# ---- the restart rules ------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class StallWatch:
    """What the stall rules remember between accepted iterates (reset at each restart):
    the last accepted iterate's evaluation count, how many accepted iterates in a row had a
    tied run off the bounds, and (objective, stationarity) of the last accepted iterates."""

    last_evaluations: int | None = None
    tied_iterates: int = 0
    window: tuple = ()


@dataclasses.dataclass(frozen=True)
class Restart:
    """A fresh start from ``x`` (clipped to the box by the driver), and why."""

    x: np.ndarray
    reason: str


def stall_restart(watch: StallWatch, record: dict, bent, snapped, options: SLSQP, can_restart: bool):
    """The stall rules at an accepted iterate: (updated watch, Restart or None).

    ``record``: the iterate's history record; ``bent``/``snapped``: its x with tied runs off
    the bounds bent apart / with points just below a plateau on a bound moved onto it (None
    where nothing moves). In order: a step that cost ``stall_evaluations`` model evaluations
    or more; ``tie_stall_iterations`` tied iterates in a row (restart from ``bent``); no
    progress over ``stall_window`` iterates (restart from ``snapped``, else from x). None
    when ``can_restart`` is False (no restarts left).
    """
    evaluations = record["function_evaluations"]
    spent = None if watch.last_evaluations is None else evaluations - watch.last_evaluations
    window = (watch.window + ((float(record["objective"]), float(record["stationarity"])),))
    watch = StallWatch(evaluations, watch.tied_iterates + 1 if bent is not None else 0,
                       window[-options.stall_window:])
    if not can_restart:
        return watch, None
    x = np.asarray(record["x"], float)
    if options.stall_evaluations is not None and spent is not None and spent >= options.stall_evaluations:
        return watch, Restart(x, f"the step to it cost {spent} evaluations")
    if watch.tied_iterates >= options.tie_stall_iterations:
        return watch, Restart(bent, f"{watch.tied_iterates} iterates in a row with tied control "
                                    "points off the bounds: restart with the tie bent apart")
    if no_progress_over(watch.window, options.stall_window, options.stationarity_tol):
        return watch, Restart(x if snapped is None else snapped,
                              f"no progress over {options.stall_window} iterates" +
                              ("" if snapped is None else "; control points just below a plateau on "
                               "a bound moved onto it"))
    return watch, None


def no_progress_over(window, length, stationarity_tol):
    """True when ``window`` ((objective, stationarity) of the last accepted iterates, oldest
    first) holds ``length`` iterates over which the objective moved by at most 1e-9 (1 + |f|)
    and the stationarity, still above ``stationarity_tol``, never fell to half its first
    value: SLSQP is crawling (a near-kink of PCHIP), not polishing."""
    window = list(window)[-length:]
    if len(window) < length or window[-1][1] <= stationarity_tol:
        return False
    fs = [w[0] for w in window]
    return (max(fs) - min(fs) <= 1e-9 * (1.0 + abs(fs[-1]))
            and min(w[1] for w in window[1:]) >= 0.5 * window[0][1])


def restart_after_exit(status: int, tied: bool, converged: bool) -> bool:
    """Whether scipy's own exit (``status``) at a point warrants a fresh restart: it stopped
    short of the KKT tolerances (``converged`` False; scipy's objective-change test passes on
    a flat, stalled stretch) for a reason other than its iteration limit, at a point without
    tied control points (``tied``: those have the tie restart)."""
    return status != ITERATION_LIMIT and not tied and not converged


def keep_tie_restart(retry_ok: bool, f_new: float, f_old: float, violation: float,
                     feasibility_tol: float) -> bool:
    """Whether a tie restart's end replaces the point it started from: it ended successfully
    (``retry_ok``), lower by more than 1e-12 and within the feasibility tolerance."""
    return retry_ok and f_new < f_old - 1e-12 and violation <= feasibility_tol


# ---- one run: bookkeeping shared by its scipy passes ------------------------------------

@dataclasses.dataclass(frozen=True)
class PassEnd:
    """How a scipy pass (or a chain of them) ended.

    reason: "kkt_point" (an iterate met the KKT tolerances and its ties, if any, passed the
    one-sided check), "stalled" (a stall rule asks for a restart from ``x``) or "scipy_exit"
    (scipy returned). x: the point, clipped to the box. success: scipy's or the KKT stop's
    verdict. message: the stop's description. status: scipy's exit status (None otherwise).
    tie_check, kkt: the KKT stop's one-sided tie check record and KKT measures at x (None
    where not computed).
    """

    reason: Literal["kkt_point", "stalled", "scipy_exit"]
    x: np.ndarray
    success: bool
    message: str
    status: int | None = None
    tie_check: dict | None = None
    kkt: dict | None = None


class _Run:
    """The state of one run_slsqp call that its scipy passes share: the history numbering
    (``iteration``, ``last_x``: a point equal to the last record is not recorded again), the
    stall watch, the restarts left and those taken, and the records and counts."""

    def __init__(self, prob, options: SLSQP, history, start: Start, progress: bool):
        self.prob, self.options, self.history, self.progress = prob, options, history, progress
        t0 = time.perf_counter() - start.wall_time_s
        self.recorder = Recorder(prob, t0, int(start.evaluations) - int(prob.num_evaluations),
                                 "slsqp", progress)
        self.resumed = start.iteration > 0
        self.iteration = start.iteration
        self.last_x = start.last_x
        self.lower, self.upper = prob.bounds
        self.groups = list(prob.control_point_groups())
        self.bends = list(prob.control_point_bends())
        self.watch = StallWatch()
        self.restarts_left = options.restarts
        self.restarted = []  # {"iteration", "reason"} of each fresh start

    def clip(self, x) -> np.ndarray:
        return np.clip(np.asarray(x, float), self.lower, self.upper)

    def write(self, rec, **extra) -> bool:
        """Append ``rec`` (labelled with the next iteration number) unless it repeats the
        last recorded point; the first record of a fresh run is iteration 0, its start."""
        x = np.asarray(rec["x"], float)
        if self.last_x is not None and np.array_equal(x, self.last_x):
            return False
        if self.last_x is not None or self.resumed:
            self.iteration += 1
        rec = dict(rec, iteration=self.iteration, **extra)
        self.last_x = x
        if self.history is not None:
            self.history.append(rec)
        self.recorder.show(rec)
        return True

    def tie_check(self, x):
        """(passed, record, kkt): the one-sided tie check at a KKT point whose ties lie on
        bounds; (False, None, kkt or None) when it does not apply (no KKT point, or a tie off
        the bounds). ``kkt``: the measures at x, when computed."""
        tied, on_bounds = tied_points_on_bounds(self.prob, x)
        if not tied or not on_bounds:
            return False, None, None
        _, _, k = kkt_at(self.prob, x)
        if not self.meets_tolerances(k):
            return False, None, k
        record = tie_check_record(self.prob, x, k, self.options.stationarity_tol)
        return record["passed"], record, k

    def meets_tolerances(self, k) -> bool:
        return (k["stationarity"] <= self.options.stationarity_tol
                and k["feasibility"] <= self.options.feasibility_tol)

    def kkt_stop(self, x, stationarity, feasibility) -> PassEnd | None:
        """A "kkt_point" end at x if x meets the KKT tolerances and its ties, if any, pass the
        one-sided check (as SNOPT stops on its optimality tolerance: SLSQP's own
        objective-change test runs on for many iterations on flat optima); else None."""
        if stationarity > self.options.stationarity_tol or feasibility > self.options.feasibility_tol:
            return None
        x = self.clip(x)
        if not tied_points_on_bounds(self.prob, x)[0]:
            check, k = None, None
        else:
            passed, check, k = self.tie_check(x)  # False for ties off the bounds
            if not passed:
                return None
        return PassEnd("kkt_point", x, True, "", tie_check=check, kkt=k)

    def restart(self, restart: Restart) -> np.ndarray:
        """Count a fresh start (say why on stdout with ``progress``); its start point."""
        self.restarts_left -= 1
        self.watch = StallWatch()
        self.restarted.append({"iteration": self.iteration, "reason": restart.reason})
        if self.progress:
            print(f"[slsqp] restart from iteration {self.iteration} (fresh Hessian): {restart.reason}",
                  flush=True)
        return self.clip(restart.x)

    def converged(self, x) -> bool:
        return self.meets_tolerances(kkt_at(self.prob, x)[2])

    def objective(self, x):
        """(f, max violation) at x, without gradients."""
        f, g, _, _ = self.prob.objective_and_constraints(x, gradients=False)
        return f, max_violation(self.prob.constraint_kinds, g)

    def restart_note(self) -> str:
        n = len(self.restarted)
        if not n:
            return ""
        s = "s" if n > 1 else ""
        return (f" (after {n} fresh restart{s}, at iteration{s} "
                f"{', '.join(str(r['iteration']) for r in self.restarted)})")

    def result(self, x, optimizer_ok: bool, message: str, tie_check, kkt, status) -> OptimizationResult:
        """The OptimizationResult at x, with its KKT measures from fresh gradients (``kkt``,
        when already computed at x, else computed here). A tie on the bounds that fails the
        one-sided check makes the result unsuccessful. ``status``: scipy's exit status of the
        last pass (None: it stopped at a KKT point)."""
        k = dict(kkt_at(self.prob, x)[2] if kkt is None else kkt)
        k["tie_check"] = tie_check
        tie_ok = tie_check is None or tie_check["passed"]
        stationary = k["stationarity"] <= self.options.stationarity_tol
        feasible = k["feasibility"] <= self.options.feasibility_tol
        fev, gev = self.recorder.evaluations()
        code = result_code(optimizer_ok=optimizer_ok, stationary=stationary, feasible=feasible,
                           tie_check_passed=tie_ok, iteration_limit=status == ITERATION_LIMIT)
        return OptimizationResult(
            x=x, success=bool(optimizer_ok and stationary and feasible and tie_ok), result=code,
            optimizer_success=bool(optimizer_ok), message=message, kkt=k, iterations=self.iteration,
            function_evaluations=fev, gradient_evaluations=gev, wall_time_s=self.recorder.elapsed(),
            history=list(self.history.records) if self.history is not None else [], method="slsqp",
            active_constraints=k["active_constraints"], restarts=list(self.restarted))


# ---- one scipy pass ----------------------------------------------------------------------

class _ScipyPass:
    """One call of scipy's SLSQP from a start point; calling it returns a :class:`PassEnd`.

    scipy calls the callback at the first trial point of each line search, before the line
    search accepts or rejects it (scipy issue #17648), but asks for gradients only at the
    iterates it has accepted. So a record is made where the gradient is requested (the
    problem's cache still holds that point) and written at the next callback; the trial
    point the callback sees is checked for the KKT stop only (its measures cost no model run:
    it was just evaluated). A KKT point or a stall ends the pass through scipy's documented
    callback stop (StopIteration); the PassEnd says which.
    """

    def __init__(self, run: _Run):
        self.run = run
        self.pending = None  # the record at the last point where gradients were requested
        self.end = None

    def __call__(self, start) -> PassEnd:
        run = self.run
        res = minimize(self.fun, np.asarray(start, float), jac=self.jac, method="SLSQP",
                       bounds=list(zip(run.lower, run.upper)), constraints=self.constraints(),
                       callback=self.callback,
                       options={"maxiter": run.options.maxiter, "ftol": run.options.ftol})
        if self.end is not None:
            return self.end
        # scipy's final point: converged by its own test (no gradient is requested there), out
        # of iterations or stopped by its line search; recorded unless it is the last record
        x_end = run.clip(res.x)
        run.write(run.recorder.record(x_end))
        return PassEnd("scipy_exit", x_end, bool(res.success), str(res.message), status=int(res.status))

    def fun(self, x):
        return self.run.prob.objective_and_constraints(x, gradients=False)[0]

    def jac(self, x):
        _, _, df, _ = self.run.prob.objective_and_constraints(x, gradients=True)
        self.pending = self.run.recorder.record(x)
        return df

    def constraints(self) -> list:
        """scipy's constraint dicts: the "eq" rows, and the "ineq" rows negated (scipy's
        "ineq" means c(x) >= 0, the problem's g(x) <= 0)."""
        prob = self.run.prob
        out = []
        for kind, sign in (("eq", 1.0), ("ineq", -1.0)):
            idx = [i for i, k in enumerate(prob.constraint_kinds) if k == kind]
            if idx:
                out.append({"type": kind,
                            "fun": lambda x, idx=idx, sign=sign: sign * prob.objective_and_constraints(
                                x, gradients=False)[1][idx],
                            "jac": lambda x, idx=idx, sign=sign: sign * prob.objective_and_constraints(x)[3][idx]})
        return out

    def callback(self, xk):
        self.end = self.accepted() if self.pending is not None else None
        if self.end is None:
            self.end = self.trial(xk)
        if self.end is not None:
            raise StopIteration  # scipy's way to end minimize from a callback

    def accepted(self) -> PassEnd | None:
        """Record the iterate the line search accepted; a PassEnd when it is a KKT point or
        a stall rule asks for a restart, else None."""
        run = self.run
        record, self.pending = self.pending, None
        run.write(record)
        stop = run.kkt_stop(record["x"], record["stationarity"], record["feasibility"])
        if stop is not None:
            return dataclasses.replace(stop, message=f"KKT tolerances met at iteration {run.iteration}")
        x = np.asarray(record["x"], float)
        bent = per_group(x, run.groups, [lambda v, b=b: bend_tied_runs(v, b) for b in run.bends])
        snapped = per_group(x, run.groups, [snap_to_bound_plateaus] * len(run.groups))
        run.watch, restart = stall_restart(run.watch, record, bent, snapped, run.options,
                                           run.restarts_left > 0)
        return None if restart is None else PassEnd("stalled", restart.x, False, restart.reason)

    def trial(self, xk) -> PassEnd | None:
        """A "kkt_point" end at the line search's trial point xk (recorded, marked
        ``line_search_trial``) when it passes the KKT stop; else None (its record is made if
        and when the line search accepts it)."""
        run = self.run
        trial = run.recorder.record(xk)
        stop = run.kkt_stop(xk, trial["stationarity"], trial["feasibility"])
        if stop is None:
            return None
        run.write(trial, line_search_trial=True)
        return dataclasses.replace(stop, message=f"KKT tolerances met at iteration {run.iteration}")


# ---- chains of passes ----------------------------------------------------------------------

def _solve(run: _Run, start) -> PassEnd:
    """scipy passes from ``start``, restarted after stalls and after exits short of the KKT
    tolerances (:func:`restart_after_exit`) while restarts last; the end of the last pass."""
    while True:
        end = _ScipyPass(run)(start)
        if end.reason == "stalled":
            start = run.restart(Restart(end.x, end.message))
            continue
        if (end.reason == "scipy_exit" and run.restarts_left > 0 and restart_after_exit(
                end.status, bool(tied_points_on_bounds(run.prob, end.x)[0]), run.converged(end.x))):
            start = run.restart(Restart(end.x, f"SLSQP stopped short of the KKT tolerances ({end.message})"))
            continue
        return end


def _first_check(run: _Run, end: PassEnd):
    """(passed, tie check record, kkt) at the end of a chain: the KKT stop's (which passed),
    or the tie check at a successful scipy exit."""
    if end.reason == "kkt_point":
        return True, end.tie_check, end.kkt
    return run.tie_check(end.x) if end.success else (False, None, None)


def _solve_with_tie_restarts(run: _Run, x0) -> OptimizationResult:
    """:func:`_solve`, then up to ``tie_restarts`` restarts from its tied control points pulled
    apart while the tie check does not settle the end (PCHIP's limiter is not differentiable
    where neighbouring control points tie, and SLSQP can stop there on the derivative of the
    wrong side); a restart is kept when :func:`keep_tie_restart` says so."""
    end = _solve(run, x0)
    passed, tie_check, k_checked = _first_check(run, end)
    checked_x = end.x
    for _ in range(0 if passed else run.options.tie_restarts):
        nudged = per_group(end.x, run.groups,
                           [lambda v: separate_ties(v, (0.0, 1.0), tol=1e-9, gap=0.01)] * len(run.groups))
        if nudged is None:
            break
        retry = _solve(run, nudged)
        f_old, _ = run.objective(end.x)
        f_new, violation = run.objective(retry.x)
        if not keep_tie_restart(retry.success, f_new, f_old, violation, run.options.feasibility_tol):
            break
        end = retry
    _, _, k = kkt_at(run.prob, end.x)
    if not np.array_equal(end.x, checked_x):  # a tie restart replaced the checked point
        _, tie_check, k_checked = run.tie_check(end.x)
    return run.result(end.x, end.success, end.message + run.restart_note(),
                      tie_check, k if k_checked is None else k_checked, end.status)


def _resume_with_incumbent(run: _Run, x0, incumbent: dict) -> OptimizationResult:
    """The resumed run of a history whose earlier record ``incumbent`` met the KKT tolerances
    (the run was stopped in its tie restart): the incumbent when its ties pass the one-sided
    check; else one chain of passes from ``x0`` (no tie restart), whose end replaces the
    incumbent only when it is converged, feasible and lower by more than 1e-12."""
    x_inc = run.prob.check_x(incumbent["x"])
    kept = f"kept the KKT point of iteration {incumbent['iteration']} from the history"
    passed, check, k_inc = run.tie_check(x_inc)
    if passed:  # the stopped tie restart is not needed: the one-sided check settles the tie
        return run.result(x_inc, True, kept + ": its ties pass the one-sided check", check, k_inc, None)
    end = _solve(run, x0)
    passed, tie_check, k_checked = _first_check(run, end)
    f, _, k = kkt_at(run.prob, end.x)
    if end.success and run.meets_tolerances(k) and f < float(incumbent["objective"]) - 1e-12:
        return run.result(end.x, True, end.message + run.restart_note(),
                          tie_check, k if k_checked is None else k_checked, end.status)
    _, tie_check, k_checked = run.tie_check(x_inc)
    return run.result(x_inc, True, f"{kept}: the resumed pass ended {'worse' if end.success else 'unconverged'} "
                      f"({end.message})", tie_check, k_checked, end.status)
