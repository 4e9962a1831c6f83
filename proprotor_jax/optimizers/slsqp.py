"""SciPy SLSQP driven by the problem's exact gradients (one evaluation serves f, g, df, dg)."""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np
from scipy.optimize import minimize

from .common import Progress, kkt_at, make_record
from .result import OptimizationResult
from .ties import (bend_tied_runs, separate_ties, snap_to_bound_plateaus, tie_check_record,
                   tied_points_on_bounds)


def run_slsqp(prob, x0, *, maxiter=300, ftol=1e-12, stationarity_tol=1e-6, feasibility_tol=1e-8,
              history=None, progress=True, iteration_offset=0, t_offset=0.0, incumbent=None,
              evaluations_offset=0, restarts=3, tie_stall_iterations=3, stall_window=8,
              stall_evaluations=None):
    """Minimize with scipy's SLSQP.

    ``restarts``: how many times SLSQP may be started afresh (identity quasi-Newton Hessian)
    from its last accepted iterate, when it stalls on PCHIP's kinks (below) or exits short of
    the KKT tolerances without ties (SLSQP's own test, ftol on the objective change, passes on
    a stalled, flat stretch: the BEMT analogue of case 5 stopped at stationarity 2e-2, and a
    fresh start from the same point converged; test_slsqp_restart).
    ``tie_stall_iterations``: accepted iterates in a row with a run of tied control points off
    the bounds (a plateau: PCHIP's kink) after which SLSQP restarts from the run bent apart
    (:func:`~proprotor_jax.optimizers.ties.bend_tied_runs`); linearized at a plateau, the
    curvature rows let the plateau move only as a whole.
    ``stall_window``: accepted iterates over which the objective moving by at most
    1e-9 (1 + |f|) while stationarity (above its tolerance) does not halve counts as a stall;
    the restart starts from the last iterate with control points just below a plateau on a
    bound moved onto it (:func:`~proprotor_jax.optimizers.ties.snap_to_bound_plateaus`).
    ``stall_evaluations``: off by default (None); an integer restarts after an accepted step
    that cost that many model evaluations or more. Left off because the first steps after a
    fresh start backtrack by design: at 6, case 1 restarted three times in a row (iterations
    44-46) and needed 166 evaluations instead of 103.
    All restarts count against ``restarts``.

    ``history`` is a HistoryWriter (or None); each SLSQP iteration appends a record.
    ``iteration_offset``/``t_offset``/``evaluations_offset`` continue the counts of a resumed
    run (iterations, wall time, model evaluations before this process).
    ``incumbent``: a history record that already met the KKT tolerances (a resumed run that
    was stopped during its tie restart). The resumed pass then plays the part of that restart:
    no further restart is spawned, and the incumbent is returned unless the pass ends feasible,
    converged and better.
    """
    t0 = time.perf_counter() - t_offset
    offset = int(evaluations_offset) - int(prob.num_evaluations)  # counts of this run only
    eq = [i for i, k in enumerate(prob.constraint_kinds) if k == "eq"]
    ineq = [i for i, k in enumerate(prob.constraint_kinds) if k == "ineq"]

    def fun(x):
        return prob.objective_and_constraints(x, gradients=False)[0]

    # scipy's SLSQP calls its callback at the first trial point of each line search, before
    # the line search accepts or rejects it (scipy issue #17648), but asks for gradients only
    # at the iterates it has accepted. So the history's records are made where the gradient
    # is requested (the model's cache still holds that point) and written at the next
    # callback; the trial point the callback sees is checked for the KKT stop only.
    pending = {"record": None}

    def jac(x):
        _, _, df, _ = prob.objective_and_constraints(x, gradients=True)
        pending["record"] = make_record(prob, -1, x, t0, evaluation_offset=offset)
        return df

    def cons(idx, sign):
        return {
            "type": "eq" if sign == 0 else "ineq",
            # scipy's "ineq" means c(x) >= 0; ours means g(x) <= 0
            "fun": lambda x: (1 if sign == 0 else -1) * prob.objective_and_constraints(x)[1][idx],
            "jac": lambda x: (1 if sign == 0 else -1) * prob.objective_and_constraints(x)[3][idx],
        }

    constraints = ([cons(eq, 0)] if eq else []) + ([cons(ineq, 1)] if ineq else [])
    show = Progress(progress, "slsqp")
    count = {"it": iteration_offset, "last_x": None, "restarts_left": int(restarts),
             "last_evaluations": None, "tied_iterates": 0, "window": []}
    groups = prob.control_point_groups() if hasattr(prob, "control_point_groups") else []
    bends = prob.control_point_bends() if hasattr(prob, "control_point_bends") else [1.0] * len(groups)

    def bent_apart(x):
        """x with its tied runs off the bounds bent apart, or None when it has none."""
        return per_group(x, [lambda v, b=b: bend_tied_runs(v, b) for b in bends])

    def snapped(x):
        """x with control points just below a plateau on a bound moved onto it, or None."""
        return per_group(x, [snap_to_bound_plateaus] * len(groups))

    def per_group(x, moves):
        x = np.array(x, dtype=float)
        changed = False
        for idx, move in zip(groups, moves):
            moved = move(x[idx])
            if moved is not None:
                x[idx] = moved
                changed = True
        return x if changed else None

    def no_progress(record):
        window = count["window"]
        window.append((float(record["objective"]), float(record["stationarity"])))
        del window[:-stall_window]
        return no_progress_over(window, stall_window, stationarity_tol)

    if history is not None and history.records:
        count["last_x"] = np.asarray(history.records[-1]["x"], float)

    def write(rec, **extra):
        """Append ``rec`` (label: the next iteration number) unless it repeats the last point."""
        x = np.asarray(rec["x"], float)
        if count["last_x"] is not None and np.array_equal(x, count["last_x"]):
            return False
        if count["last_x"] is not None or iteration_offset:
            count["it"] += 1  # the first record of a fresh run is iteration 0: the start point
        rec = dict(rec, iteration=count["it"], **extra)
        count["last_x"] = x
        if history is not None:
            history.append(rec)
        show(rec)
        return True

    def kkt_stop(x, stat, feas):
        """_KKTPointReached at x if x meets the KKT tolerances and its ties, if any, pass the
        one-sided check; else None."""
        # Stop at the first point that meets the KKT tolerances (as SNOPT stops on its
        # optimality tolerance), unless it has ties the one-sided check cannot settle: SLSQP's
        # own test (ftol on the objective change) otherwise runs on for tens of iterations on
        # the flat optima of the vortex-lattice cases.
        if stat <= stationarity_tol and feas <= feasibility_tol:
            x = np.clip(np.asarray(x, float), lower, upper)
            if not tied_points_on_bounds(prob, x)[0]:
                return _KKTPointReached(x, count["it"], None, None)
            passed, record, k = tie_check_passes(x)  # False for ties off the bounds
            if passed:
                return _KKTPointReached(x, count["it"], record, k)
        return None

    def callback(xk):
        accepted = pending["record"]
        if accepted is not None:
            pending["record"] = None
            write(accepted)
            stop = kkt_stop(accepted["x"], accepted["stationarity"], accepted["feasibility"])
            if stop is not None:
                raise stop
            spent = (None if count["last_evaluations"] is None
                     else accepted["function_evaluations"] - count["last_evaluations"])
            count["last_evaluations"] = accepted["function_evaluations"]
            if (stall_evaluations is not None and spent is not None and spent >= stall_evaluations
                    and count["restarts_left"] > 0):
                raise _Stalled(np.asarray(accepted["x"], float), f"the step to it cost {spent} evaluations")
            bent = bent_apart(accepted["x"])
            count["tied_iterates"] = count["tied_iterates"] + 1 if bent is not None else 0
            if count["tied_iterates"] >= tie_stall_iterations and count["restarts_left"] > 0:
                raise _Stalled(bent, f"{count['tied_iterates']} iterates in a row with tied control "
                                     "points off the bounds: restart with the tie bent apart")
            if no_progress(accepted) and count["restarts_left"] > 0:
                x_acc = np.asarray(accepted["x"], float)
                x_snap = snapped(x_acc)
                raise _Stalled(x_acc if x_snap is None else x_snap,
                               f"no progress over {stall_window} iterates" +
                               ("" if x_snap is None else "; control points just below a plateau on "
                                "a bound moved onto it"))
        # the trial point was just evaluated (cached): its KKT measures cost no model run.
        # Recorded only when the run stops there; otherwise its record is made if and when
        # the line search accepts it.
        trial = make_record(prob, -1, xk, t0, evaluation_offset=offset)
        stop = kkt_stop(xk, trial["stationarity"], trial["feasibility"])
        if stop is not None:
            write(trial, line_search_trial=True)
            stop.iteration = count["it"]
            raise stop

    lower, upper = prob.bounds
    bounds = list(zip(lower, upper))

    def tie_check_passes(x):
        """(passed, record, kkt): the one-sided tie check at a KKT point whose ties lie on
        bounds; (False, None, kkt or None) when it does not apply (no KKT point, or a tie off
        the bounds). ``kkt``: the measures at x, when computed, passed on to _result."""
        tied, on_bounds = tied_points_on_bounds(prob, x)
        if not tied or not on_bounds:
            return False, None, None
        _, _, k = kkt_at(prob, x)
        if k["stationarity"] > stationarity_tol or k["feasibility"] > feasibility_tol:
            return False, None, k
        record = tie_check_record(prob, x, k, stationarity_tol)
        return record["passed"], record, k

    if incumbent is not None:
        x_inc = prob._check_x(incumbent["x"])
        passed, check, k_inc = tie_check_passes(x_inc)
        if passed:
            # the stopped tie restart is not needed: the one-sided check settles the tie
            return _result(prob, x_inc, True, f"kept the KKT point of iteration {incumbent['iteration']} "
                           "from the history: its ties pass the one-sided check", iteration_offset,
                           offset, t0, history, stationarity_tol, feasibility_tol, check, k_inc)

    def restart_from(x, why):
        """Count a fresh start from x (returned clipped to the box) and say why."""
        count["restarts_left"] -= 1
        count["last_evaluations"] = None
        count["tied_iterates"] = 0
        count["window"] = []
        pending["record"] = None
        restarted.append({"iteration": count["it"], "reason": why})
        if progress:
            print(f"[slsqp] restart from iteration {count['it']} (fresh Hessian): {why}", flush=True)
        return np.clip(np.asarray(x, float), lower, upper)

    def converged(x):
        _, _, k = kkt_at(prob, x)
        return k["stationarity"] <= stationarity_tol and k["feasibility"] <= feasibility_tol

    def solve(start):
        """scipy's SLSQP from ``start``, restarted after stalls and unconverged exits while
        ``restarts`` last; (result, early stop or None)."""
        first = count["it"]
        while True:
            try:
                res = minimize(fun, np.asarray(start, float), jac=jac, method="SLSQP", bounds=bounds,
                               constraints=constraints, callback=callback,
                               options={"maxiter": maxiter, "ftol": ftol})
            except _KKTPointReached as stop:
                done = SimpleNamespace(x=stop.x, success=True, nit=stop.iteration - first,
                                       message=f"KKT tolerances met at iteration {stop.iteration}")
                return done, stop
            except _Stalled as stall:
                start = restart_from(stall.x, stall.reason)
                continue
            # SLSQP's final point: converged (no gradient is requested there), out of
            # iterations or stopped by its line search; recorded unless it is the last record
            pending["record"] = None
            x_end = np.clip(res.x, lower, upper)
            write(make_record(prob, -1, x_end, t0, evaluation_offset=offset))
            if (count["restarts_left"] > 0 and int(res.status) != 9  # 9: out of iterations
                    and not tied_points_on_bounds(prob, x_end)[0] and not converged(x_end)):
                # an exit short of the KKT tolerances without ties (ties have their own
                # restart below): SLSQP's own test (ftol) passes on a stalled, flat stretch
                start = restart_from(x_end, f"SLSQP stopped short of the KKT tolerances ({res.message})")
                continue
            res.nit = count["it"] - first
            return res, None

    restarted = []  # {"iteration", "reason"} of each fresh start
    res, stop = solve(x0)
    nit = int(res.nit)
    # PCHIP's limiter is not differentiable where neighbouring control points tie (e.g. two
    # chord points both at the lower bound), and SLSQP can stop there on the derivative of the
    # wrong side. Ties on bounds are settled by the one-sided check (no model run: the
    # model's station derivatives at x chained with the spline's); otherwise restart from the tie pulled apart and keep the restart if it is better.
    checked_x = np.clip(res.x, lower, upper)
    if stop is not None:  # checked in the callback: no ties, or ties that pass
        passed, tie_check, k_checked = True, stop.tie_check, stop.kkt
    else:
        passed, tie_check, k_checked = tie_check_passes(checked_x) if res.success else (False, None, None)
    for _ in range(0 if (incumbent is not None or passed) else 3):
        nudged = _separate_ties(prob, np.clip(res.x, lower, upper))
        if nudged is None:
            break
        retry, _ = solve(nudged)
        nit += int(retry.nit)
        f_old = prob.objective_and_constraints(np.clip(res.x, lower, upper), gradients=False)[0]
        f_new, g_new, _, _ = prob.objective_and_constraints(np.clip(retry.x, lower, upper), gradients=False)
        if not (retry.success and f_new < f_old - 1e-12 and _violation(prob, g_new) <= feasibility_tol):
            break
        res = retry
    x = np.clip(res.x, lower, upper)
    f, _, k = kkt_at(prob, x)
    ok = bool(res.success) and k["stationarity"] <= stationarity_tol and k["feasibility"] <= feasibility_tol
    optimizer_ok, message = bool(res.success), str(res.message)
    if restarted:
        message += (f" (after {len(restarted)} fresh restart{'s' if len(restarted) > 1 else ''}, at iteration"
                    f"{'s' if len(restarted) > 1 else ''} {', '.join(str(r['iteration']) for r in restarted)})")
    if incumbent is not None and not (ok and f < float(incumbent["objective"]) - 1e-12):
        x = prob._check_x(incumbent["x"])
        k = None
        optimizer_ok = True
        message = (f"kept the KKT point of iteration {incumbent['iteration']} from the history: the "
                   f"resumed pass ended {'worse' if res.success else 'unconverged'} ({res.message})")
    if not np.array_equal(x, checked_x):  # a restart or the incumbent replaced the checked point
        _, tie_check, k_checked = tie_check_passes(x)
    if k_checked is not None:  # measured at x itself (by the tie check)
        k = k_checked
    return _result(prob, x, optimizer_ok, message, nit + iteration_offset, offset, t0, history,
                   stationarity_tol, feasibility_tol, tie_check, k)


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


class _Stalled(Exception):
    """Raised from the SLSQP callback when SLSQP stalls (a step that cost too many model
    evaluations, or a plateau of tied control points that persists): SLSQP is restarted from
    ``x`` with a fresh Hessian."""

    def __init__(self, x, reason):
        super().__init__(f"stalled: {reason}")
        self.x, self.reason = x, reason


class _KKTPointReached(Exception):
    """Raised from the SLSQP callback at an iterate that meets the KKT tolerances (and whose
    ties, if any, pass the one-sided check); carries the point and the check's results."""

    def __init__(self, x, iteration, tie_check, kkt):
        super().__init__(f"KKT tolerances met at iteration {iteration}")
        self.x, self.iteration, self.tie_check, self.kkt = x, iteration, tie_check, kkt


def _result(prob, x, optimizer_ok, message, iterations, offset, t0, history, stationarity_tol,
            feasibility_tol, tie_check, kkt=None):
    """The OptimizationResult at x, with its KKT measures from fresh gradients (``kkt``, when
    already computed at x, else computed here). A tie on the bounds that fails the one-sided
    check makes the result unsuccessful."""
    k = dict(kkt_at(prob, x)[2] if kkt is None else kkt)
    k["tie_check"] = tie_check
    ok = (optimizer_ok and k["stationarity"] <= stationarity_tol and k["feasibility"] <= feasibility_tol
          and (tie_check is None or tie_check["passed"]))
    return OptimizationResult(
        x=x, success=ok, optimizer_success=optimizer_ok, message=message, kkt=k,
        iterations=iterations, function_evaluations=int(prob.num_evaluations) + offset,
        gradient_evaluations=int(prob.num_gradient_evaluations) + offset, wall_time_s=time.perf_counter() - t0,
        history=list(history.records) if history is not None else [], method="slsqp",
        active_constraints=k["active_constraints"])


def _violation(prob, g):
    g = np.asarray(g)
    kinds = np.asarray(prob.constraint_kinds)
    return float(max(np.max(np.abs(g[kinds == "eq"]), initial=0.0), np.max(np.maximum(g[kinds == "ineq"], 0.0), initial=0.0)))


def _separate_ties(prob, x, tol=1e-9, gap=0.01):
    """x with tied neighbouring control points (in the scaled vector) pulled apart, or None.

    Each PCHIP curve is handled by :func:`~proprotor_jax.optimizers.ties.separate_ties` in the
    scaled box [0, 1].
    """
    x = x.copy()
    changed = False
    for idx in prob.control_point_groups():
        moved = separate_ties(x[idx], (0.0, 1.0), tol=tol, gap=gap)
        if moved is not None:
            x[idx] = moved
            changed = True
    return x if changed else None
